//! Stacked line panels sharing an x axis.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::common::{
    CAPTION_PX, DrawResult, Figure, LABEL_PX, LegendEntry, Swatch, TICK_PX, TITLE_PX, colour,
    draw_legend, finite_extent, fixed, invalid, legend_width, pad_range, text, text_size,
    tick_decimals, write_figure,
};
use super::{LineFigure, Panel, PlotError};

/// Canvas width, title band, and per-panel height in pixels. The bottom panel is taller by
/// `X_DESC_H` to hold the x-axis description.
const WIDTH: u32 = 1000;
const TITLE_H: u32 = 46;
const PANEL_H: u32 = 250;
const X_DESC_H: u32 = 26;
/// Tick counts asked of plotters (upper bounds).
const X_TICKS: usize = 10;
const Y_TICKS: usize = 6;

/// Draws `fig` to `stem.svg` and `stem.png` (1000 px wide, 250 px per panel) and returns the
/// two paths.
///
/// All panels share the x range of all finite points of all panels. Each panel's y range is
/// its [`Panel::y_range`] or fits its finite points. Non-finite points are skipped and break
/// the line; a single point between breaks is drawn as a dot; empty series draw nothing.
///
/// # Errors
/// [`PlotError::InvalidData`] if a series' `x` and `y` differ in length or a `y_range` is not
/// an increasing finite pair; [`PlotError::Io`] / [`PlotError::Draw`] if writing fails.
pub fn line_figure(fig: &LineFigure, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    for (p, panel) in fig.panels.iter().enumerate() {
        for s in &panel.series {
            if s.x.len() != s.y.len() {
                return Err(invalid(
                    stem,
                    format!(
                        "panel {p} ({:?}), series {:?}: {} x values but {} y values; \
                         pass one x per y",
                        panel.title,
                        s.label,
                        s.x.len(),
                        s.y.len()
                    ),
                ));
            }
        }
        if let Some((lo, hi)) = panel.y_range
            && !(lo.is_finite() && hi.is_finite() && lo < hi)
        {
            return Err(invalid(
                stem,
                format!(
                    "panel {p} ({:?}): y_range ({lo}, {hi}) must be finite with low < high; \
                     use None to fit the data",
                    panel.title
                ),
            ));
        }
    }
    write_figure(&Lines::new(fig), stem)
}

/// The laid-out figure.
struct Lines<'a> {
    fig: &'a LineFigure,
    x_range: (f64, f64),
    /// Per panel: the y range drawn, and whether the panel has any finite point.
    y_ranges: Vec<((f64, f64), bool)>,
    /// Room left of every chart for y tick labels and the rotated y description; the same
    /// for all panels so that their x axes line up.
    y_label_area: u32,
    legend_w: u32,
}

impl<'a> Lines<'a> {
    fn new(fig: &'a LineFigure) -> Self {
        let pts = fig
            .panels
            .iter()
            .flat_map(|p| &p.series)
            .flat_map(|s| s.x.iter().zip(&s.y));
        let xs = pts
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, _)| *x);
        let x_range = match finite_extent(xs) {
            Some((lo, hi)) if hi > lo => (lo, hi),
            Some(r) => pad_range(r, 0.0),
            None => (0.0, 1.0),
        };
        let y_ranges: Vec<((f64, f64), bool)> = fig
            .panels
            .iter()
            .map(|panel| {
                let ys = panel.series.iter().flat_map(|s| {
                    s.x.iter()
                        .zip(&s.y)
                        .filter(|(x, _)| x.is_finite())
                        .map(|(_, y)| *y)
                });
                let data = finite_extent(ys);
                let range = match panel.y_range {
                    Some(r) => r,
                    None => data.map_or((0.0, 1.0), |r| pad_range(r, 0.05)),
                };
                (range, data.is_some())
            })
            .collect();
        let widest_tick = y_ranges
            .iter()
            .flat_map(|&(r, _)| {
                let d = tick_decimals(r, Y_TICKS);
                [r.0, r.1].map(|v| text_size(&fixed(v, d), TICK_PX).0)
            })
            .max()
            .unwrap_or(0);
        let y_label_area = widest_tick + LABEL_PX + 28;
        let labels = fig
            .panels
            .iter()
            .flat_map(|p| &p.series)
            .map(|s| s.label.as_str());
        Self {
            fig,
            x_range,
            y_ranges,
            y_label_area,
            legend_w: legend_width(labels, 110, 320),
        }
    }
}

/// Finite points of a series, split where a non-finite one was.
fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for (&x, &y) in x.iter().zip(y) {
        if x.is_finite() && y.is_finite() {
            if let Some(r) = runs.last_mut() {
                r.push((x, y));
            }
        } else if runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

/// Clips a polyline to the box `[x0, x1] × [y0, y1]` (Liang–Barsky per segment), returning
/// the visible pieces. Plotters does not clip paths to the plotting area itself.
fn clip(run: &[(f64, f64)], (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let inside = |(x, y): (f64, f64)| x >= x0 && x <= x1 && y >= y0 && y <= y1;
    if run.len() == 1 {
        return if inside(run[0]) {
            vec![run.to_vec()]
        } else {
            Vec::new()
        };
    }
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for w in run.windows(2) {
        let ((ax, ay), (bx, by)) = (w[0], w[1]);
        let (dx, dy) = (bx - ax, by - ay);
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        let mut visible = true;
        for (p, q) in [(-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)] {
            if p == 0.0 {
                if q < 0.0 {
                    visible = false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        if !visible || t0 > t1 {
            open = false;
            continue;
        }
        let a = (ax + t0 * dx, ay + t0 * dy);
        let b = (ax + t1 * dx, ay + t1 * dy);
        if open && t0 == 0.0 {
            if let Some(piece) = out.last_mut() {
                piece.push(b);
            }
        } else {
            out.push(vec![a, b]);
        }
        // The next segment continues this piece only if this one reached its end point.
        open = t1 == 1.0;
    }
    out
}

impl Figure for Lines<'_> {
    fn size(&self) -> (u32, u32) {
        let n = self.fig.panels.len().max(1) as u32;
        (WIDTH, TITLE_H + n * PANEL_H + X_DESC_H)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (w, h) = self.size();
        let chart_w = w - self.legend_w;
        root.draw_text(
            &self.fig.title,
            &text(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Center)),
            ((chart_w + self.y_label_area) as i32 / 2, TITLE_H as i32 / 2),
        )?;
        if self.fig.panels.is_empty() {
            root.draw_text(
                "no data",
                &text(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Center)),
                (w as i32 / 2, h as i32 / 2),
            )?;
            return Ok(());
        }
        let last = self.fig.panels.len() - 1;
        for (i, panel) in self.fig.panels.iter().enumerate() {
            let top = TITLE_H + i as u32 * PANEL_H;
            let height = PANEL_H + if i == last { X_DESC_H } else { 0 };
            let area = root.clone().shrink((0, top), (chart_w, height));
            self.draw_panel(root, &area, panel, self.y_ranges[i], i == last)?;
        }
        Ok(())
    }
}

impl Lines<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        area: &DrawingArea<DB, Shift>,
        panel: &Panel,
        ((y0, y1), has_data): ((f64, f64), bool),
        bottom: bool,
    ) -> DrawResult<DB> {
        let (x0, x1) = self.x_range;
        let xd = tick_decimals(self.x_range, X_TICKS);
        let yd = tick_decimals((y0, y1), Y_TICKS);
        let x_fmt = move |v: &f64| fixed(*v, xd);
        let y_fmt = move |v: &f64| fixed(*v, yd);

        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, text(CAPTION_PX))
            .margin_top(4)
            .margin_right(18)
            .margin_left(6)
            .x_label_area_size(if bottom { 30 + X_DESC_H } else { 30 })
            .y_label_area_size(self.y_label_area)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let mut mesh = chart.configure_mesh();
        mesh.x_labels(X_TICKS)
            .y_labels(Y_TICKS)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .max_light_lines(1)
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .y_desc(&panel.y_label)
            .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
            .light_line_style(RGBColor(238, 238, 238).stroke_width(1));
        if bottom {
            mesh.x_desc(&self.fig.x_label);
        }
        mesh.draw()?;

        let mut legend = Vec::new();
        for (k, s) in panel.series.iter().enumerate() {
            let c = colour(k);
            let style = c.stroke_width(2);
            for run in finite_runs(&s.x, &s.y) {
                for piece in clip(&run, (x0, x1), (y0, y1)) {
                    if piece.len() == 1 {
                        chart.draw_series(std::iter::once(Circle::new(piece[0], 3, c.filled())))?;
                    } else if s.dashed {
                        chart.draw_series(DashedLineSeries::new(piece, 9, 6, style))?;
                    } else {
                        chart.draw_series(LineSeries::new(piece, style))?;
                    }
                }
            }
            legend.push(LegendEntry {
                label: &s.label,
                colour: c,
                kind: Swatch::Line { dashed: s.dashed },
            });
        }

        let (px, py) = chart.plotting_area().get_pixel_range();
        if !has_data {
            root.draw_text(
                "no data",
                &text(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Center)),
                ((px.start + px.end) / 2, (py.start + py.end) / 2),
            )?;
        }
        draw_legend(root, (px.end + 4, py.start), py.end - py.start, &legend)
    }
}

#[cfg(test)]
mod tests {
    use super::{clip, finite_runs};

    #[test]
    fn non_finite_points_split_runs() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [0.0, 1.0, f64::NAN, 3.0, f64::INFINITY, 5.0];
        let runs = finite_runs(&x, &y);
        assert_eq!(
            runs,
            vec![
                vec![(0.0, 0.0), (1.0, 1.0)],
                vec![(3.0, 3.0)],
                vec![(5.0, 5.0)]
            ]
        );
        assert!(finite_runs(&[], &[]).is_empty());
        assert!(finite_runs(&[f64::NAN], &[1.0]).is_empty());
    }

    #[test]
    fn clipping_cuts_excursions_out_of_the_box() {
        // Up through the top edge and back: two visible pieces meeting the edge at y = 1.
        let run = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)];
        let pieces = clip(&run, (0.0, 2.0), (-1.0, 1.0));
        assert_eq!(
            pieces,
            vec![vec![(0.0, 0.0), (0.5, 1.0)], vec![(1.5, 1.0), (2.0, 0.0)]]
        );
        // Entirely inside: unchanged, one piece.
        let run = [(0.0, 0.0), (1.0, 0.5), (2.0, 0.0)];
        assert_eq!(clip(&run, (0.0, 2.0), (-1.0, 1.0)), vec![run.to_vec()]);
        // Entirely outside: nothing.
        assert!(clip(&[(0.0, 5.0), (1.0, 6.0)], (0.0, 2.0), (-1.0, 1.0)).is_empty());
    }
}
