//! Grouped bars per category with optional horizontal reference lines.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::PlotError;
use super::common::{
    DrawResult, Figure, LABEL_PX, LegendEntry, Swatch, TICK_PX, TITLE_PX, colour, draw_legend,
    finite_extent, fixed, invalid, legend_width, text, text_size, tick_decimals, write_figure,
};

/// Title band, plotting height, outer margin, in pixels.
const TITLE_H: u32 = 46;
const PLOT_H: u32 = 420;
const MARGIN: u32 = 16;
/// Most y ticks asked of plotters.
const Y_TICKS: usize = 8;
/// Narrowest slot per bar, so that hundreds of categories widen the canvas instead of
/// vanishing; the canvas is capped at `MAX_W`.
const MIN_BAR_PX: u32 = 3;
const MIN_W: u32 = 1000;
const MAX_W: u32 = 2400;
/// Fraction of each category's slot left empty on either side of its bars.
const SLOT_PAD: f64 = 0.15;

/// Draws `groups` of bars over `categories` to `stem.svg` and `stem.png` and returns the two
/// paths, e.g. landing error per test swing for the target and the learned controller.
///
/// Each group is `(legend label, one value per category)`, coloured in order from the
/// Okabe–Ito palette; bars rise from zero (downwards for negative values). Each of `refs`
/// is a dashed horizontal line across the chart at its value with its label in the legend,
/// e.g. `("paper: mean 4.8°", 4.8)`. The legend sits right of the plotting area. Category
/// labels go under their bars, turned vertical or thinned out when they do not fit. A
/// non-finite value draws no bar; a non-finite reference draws no line.
///
/// # Errors
/// [`PlotError::InvalidData`] if a group does not have one value per category;
/// [`PlotError::Io`] / [`PlotError::Draw`] if writing fails.
pub fn grouped_bars(
    title: &str,
    y_label: &str,
    categories: &[String],
    groups: &[(String, Vec<f64>)],
    refs: &[(String, f64)],
    stem: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    for (label, values) in groups {
        if values.len() != categories.len() {
            return Err(invalid(
                stem,
                format!(
                    "bar group {label:?} has {} values for {} categories; pass one per category",
                    values.len(),
                    categories.len()
                ),
            ));
        }
    }
    write_figure(&Bars::new(title, y_label, categories, groups, refs), stem)
}

/// How category labels are placed.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Labels {
    /// Horizontal under every `step`-th category.
    Horizontal { step: usize },
    /// Vertical (reading upwards) under every `step`-th category.
    Vertical { step: usize },
}

/// The laid-out chart.
struct Bars<'a> {
    title: &'a str,
    y_label: &'a str,
    categories: &'a [String],
    groups: &'a [(String, Vec<f64>)],
    refs: Vec<(&'a str, f64)>,
    y_range: (f64, f64),
    width: u32,
    /// Room left of the chart for y tick labels and the rotated y description.
    y_label_area: u32,
    legend_w: u32,
    labels: Labels,
    label_band: u32,
}

impl<'a> Bars<'a> {
    fn new(
        title: &'a str,
        y_label: &'a str,
        categories: &'a [String],
        groups: &'a [(String, Vec<f64>)],
        refs: &'a [(String, f64)],
    ) -> Self {
        let refs: Vec<(&str, f64)> = refs
            .iter()
            .filter(|(_, v)| v.is_finite())
            .map(|(l, v)| (l.as_str(), *v))
            .collect();
        let values = groups.iter().flat_map(|(_, v)| v.iter().copied());
        let all = values.chain(refs.iter().map(|r| r.1)).chain([0.0]);
        let (lo, hi) = finite_extent(all).unwrap_or((0.0, 1.0));
        let (lo, hi) = if hi > lo { (lo, hi) } else { (0.0, 1.0) };
        let pad = 0.08 * (hi - lo);
        let y_range = (
            if lo < 0.0 { lo - pad } else { 0.0 },
            if hi > 0.0 { hi + pad } else { 0.0 },
        );

        let names = groups
            .iter()
            .map(|g| g.0.as_str())
            .chain(refs.iter().map(|r| r.0));
        let legend_w = legend_width(names, 110, 320);
        let n = categories.len().max(1) as u32;
        let slot_min = MIN_BAR_PX * groups.len().max(1) as u32 + 4;
        let yd = tick_decimals(y_range, Y_TICKS);
        let widest_tick = [y_range.0, y_range.1].map(|v| text_size(&fixed(v, yd), TICK_PX).0);
        let y_label_area = widest_tick[0].max(widest_tick[1]) + LABEL_PX + 28;
        let fixed_w = MARGIN + y_label_area + legend_w + MARGIN;
        let width = (fixed_w + n * slot_min).clamp(MIN_W, MAX_W);
        let slot_px = f64::from(width - fixed_w) / f64::from(n);

        let widest = categories
            .iter()
            .map(|c| text_size(c, TICK_PX).0)
            .max()
            .unwrap_or(0);
        let every = |need: f64| (need / slot_px).ceil().max(1.0) as usize;
        let (labels, label_band) = if f64::from(widest + 6) <= slot_px {
            (Labels::Horizontal { step: 1 }, TICK_PX + 14)
        } else if widest <= 3 * TICK_PX {
            // Short labels (swing numbers): keep them horizontal and show every k-th.
            (
                Labels::Horizontal {
                    step: every(f64::from(widest + 10)),
                },
                TICK_PX + 14,
            )
        } else {
            (
                Labels::Vertical {
                    step: every(f64::from(TICK_PX + 4)),
                },
                widest + 14,
            )
        };
        Self {
            title,
            y_label,
            categories,
            groups,
            refs,
            y_range,
            width,
            y_label_area,
            legend_w,
            labels,
            label_band,
        }
    }
}

impl Figure for Bars<'_> {
    fn size(&self) -> (u32, u32) {
        (self.width, TITLE_H + PLOT_H + self.label_band + MARGIN)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (w, h) = self.size();
        let chart_w = w - self.legend_w;
        root.draw_text(
            self.title,
            &text(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Center)),
            ((chart_w + self.y_label_area) as i32 / 2, TITLE_H as i32 / 2),
        )?;
        let area = root.clone().shrink((0, TITLE_H), (chart_w, h - TITLE_H));
        let n = self.categories.len().max(1);
        let (y0, y1) = self.y_range;
        let yd = tick_decimals(self.y_range, Y_TICKS);
        let y_fmt = move |v: &f64| fixed(*v, yd);
        let mut chart = ChartBuilder::on(&area)
            .margin_left(MARGIN)
            .margin_right(12)
            .margin_bottom(MARGIN)
            .x_label_area_size(self.label_band)
            .y_label_area_size(self.y_label_area)
            .build_cartesian_2d(0.0..n as f64, y0..y1)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_label_formatter(&|_| String::new())
            .y_labels(Y_TICKS)
            .y_label_formatter(&y_fmt)
            .max_light_lines(1)
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .y_desc(self.y_label)
            .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
            .light_line_style(RGBColor(238, 238, 238).stroke_width(1))
            .draw()?;

        let g = self.groups.len().max(1) as f64;
        let bar_w = (1.0 - 2.0 * SLOT_PAD) / g;
        for (gi, (_, values)) in self.groups.iter().enumerate() {
            let fill = colour(gi).filled();
            let bars = values
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(i, &v)| {
                    let xa = i as f64 + SLOT_PAD + gi as f64 * bar_w;
                    Rectangle::new([(xa + 0.04 * bar_w, 0.0), (xa + 0.96 * bar_w, v)], fill)
                });
            chart.draw_series(bars)?;
        }
        if y0 < 0.0 {
            chart.draw_series(LineSeries::new(
                [(0.0, 0.0), (n as f64, 0.0)],
                BLACK.stroke_width(1),
            ))?;
        }
        let first_ref = self.groups.len();
        for (j, (_, v)) in self.refs.iter().enumerate() {
            let style = colour(first_ref + j).stroke_width(2);
            chart.draw_series(DashedLineSeries::new(
                [(0.0, *v), (n as f64, *v)],
                10,
                6,
                style,
            ))?;
        }

        let (_, py) = chart.plotting_area().get_pixel_range();
        let (step, vertical) = match self.labels {
            Labels::Horizontal { step } => (step, false),
            Labels::Vertical { step } => (step, true),
        };
        for (i, label) in self.categories.iter().enumerate().step_by(step) {
            let (x, _) = chart.backend_coord(&(i as f64 + 0.5, y0));
            let y = py.end + 6;
            if vertical {
                let style = text(TICK_PX)
                    .transform(FontTransform::Rotate270)
                    .pos(Pos::new(HPos::Right, VPos::Center));
                root.draw_text(label, &style, (x, y))?;
            } else {
                root.draw_text(
                    label,
                    &text(TICK_PX).pos(Pos::new(HPos::Center, VPos::Top)),
                    (x, y),
                )?;
            }
            root.draw(&PathElement::new(
                vec![(x, py.end), (x, py.end + 4)],
                BLACK.stroke_width(1),
            ))?;
        }
        if self.categories.is_empty() {
            let (px, _) = chart.plotting_area().get_pixel_range();
            root.draw_text(
                "no data",
                &text(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Center)),
                ((px.start + px.end) / 2, (py.start + py.end) / 2),
            )?;
        }

        let mut legend: Vec<LegendEntry<'_>> = self
            .groups
            .iter()
            .enumerate()
            .map(|(gi, (label, _))| LegendEntry {
                label,
                colour: colour(gi),
                kind: Swatch::Box,
            })
            .collect();
        legend.extend(
            self.refs
                .iter()
                .enumerate()
                .map(|(j, (label, _))| LegendEntry {
                    label,
                    colour: colour(first_ref + j),
                    kind: Swatch::Line { dashed: true },
                }),
        );
        let (px, _) = chart.plotting_area().get_pixel_range();
        draw_legend(root, (px.end + 4, py.start), py.end - py.start, &legend)
    }
}
