//! An annotated matrix with a diverging colour map centred on zero.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::PlotError;
use super::common::{
    DrawResult, Figure, LABEL_PX, TICK_PX, TITLE_PX, invalid, text, text_size, value_label,
    write_figure,
};

/// Outer margin, title band, gap between grid and colour bar, colour-bar width, in pixels.
const MARGIN: u32 = 20;
const TITLE_H: u32 = 50;
const BAR_GAP: u32 = 28;
const BAR_W: u32 = 22;
/// Cell annotations' font size in pixels.
const CELL_PX: u32 = 14;

/// ColorBrewer RdBu (5 classes, marked colour-blind safe): blue for negative, near-white for
/// zero, red for positive, at t = -1, -0.5, 0, 0.5, 1.
const STOPS: [(u8, u8, u8); 5] = [
    (0x21, 0x66, 0xAC),
    (0x67, 0xA9, 0xCF),
    (0xF7, 0xF7, 0xF7),
    (0xEF, 0x8A, 0x62),
    (0xB2, 0x18, 0x2B),
];

/// The colour of `t` ∈ [-1, 1] (clamped), linear between the stops.
fn diverging(t: f64) -> RGBColor {
    let u = (t.clamp(-1.0, 1.0) + 1.0) * 2.0; // 0..=4
    let i = (u.floor() as usize).min(3);
    let f = u - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Draws a `row_labels.len()` × `col_labels.len()` matrix (`values` row-major) to `stem.svg`
/// and `stem.png` and returns the two paths.
///
/// Colours run from blue (−m) through near-white (0) to red (+m), m = max |value| (1 if all
/// are zero), so the sign reads at a glance and equal magnitudes get equal strength. Each cell
/// carries its value (three significant digits of m) when it fits; a colour bar on the right
/// shows the scale. Row labels sit left of the grid, column labels under it (turned vertical
/// when too wide for a cell).
///
/// # Errors
/// [`PlotError::InvalidData`], before any file is written, if there are no rows or columns,
/// `values.len()` is not rows × columns, or a value is not finite; [`PlotError::Io`] /
/// [`PlotError::Draw`] if writing fails.
pub fn heatmap(
    title: &str,
    row_labels: &[&str],
    col_labels: &[&str],
    values: &[f64],
    stem: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    let (rows, cols) = (row_labels.len(), col_labels.len());
    if rows == 0 || cols == 0 {
        return Err(invalid(
            stem,
            format!(
                "heatmap {title:?} has {rows} row and {cols} column labels; it needs at least one of each"
            ),
        ));
    }
    if values.len() != rows * cols {
        return Err(invalid(
            stem,
            format!(
                "heatmap {title:?}: {} values for {rows} rows × {cols} columns = {}; \
                 pass the matrix row-major with one label per row and column",
                values.len(),
                rows * cols
            ),
        ));
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        let (r, c) = (k / cols, k % cols);
        return Err(invalid(
            stem,
            format!(
                "heatmap {title:?}: value at row {r} ({:?}), column {c} ({:?}) is {}; \
                 a heatmap needs finite values (did the training diverge?)",
                row_labels[r], col_labels[c], values[k]
            ),
        ));
    }
    let scale = values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let scale = if scale > 0.0 { scale } else { 1.0 };
    let map = Heatmap::new(title, row_labels, col_labels, values, scale);
    write_figure(&map, stem)
}

/// The laid-out heatmap.
struct Heatmap<'a> {
    title: &'a str,
    rows: &'a [&'a str],
    cols: &'a [&'a str],
    values: &'a [f64],
    scale: f64,
    cell: u32,
    row_label_w: u32,
    col_band_h: u32,
    cols_vertical: bool,
    annotate: bool,
    ticks: Vec<(f64, String)>,
    tick_w: u32,
}

impl<'a> Heatmap<'a> {
    fn new(
        title: &'a str,
        rows: &'a [&'a str],
        cols: &'a [&'a str],
        values: &'a [f64],
        scale: f64,
    ) -> Self {
        let cell = (640 / rows.len().max(cols.len()) as u32).clamp(28, 80);
        let row_label_w = rows
            .iter()
            .map(|l| text_size(l, LABEL_PX).0)
            .max()
            .unwrap_or(0)
            + 12;
        let col_w = cols
            .iter()
            .map(|l| text_size(l, LABEL_PX).0)
            .max()
            .unwrap_or(0);
        let cols_vertical = col_w + 6 > cell;
        let col_band_h = if cols_vertical {
            col_w + 14
        } else {
            LABEL_PX + 16
        };
        let annotate = values
            .iter()
            .all(|&v| text_size(&value_label(v, scale), CELL_PX).0 + 4 <= cell)
            && CELL_PX + 4 <= cell;
        let ticks: Vec<(f64, String)> = [-1.0, -0.5, 0.0, 0.5, 1.0]
            .iter()
            .map(|&t| (t, value_label(t * scale, scale)))
            .collect();
        let tick_w = ticks
            .iter()
            .map(|(_, s)| text_size(s, TICK_PX).0)
            .max()
            .unwrap_or(0)
            + 10;
        Self {
            title,
            rows,
            cols,
            values,
            scale,
            cell,
            row_label_w,
            col_band_h,
            cols_vertical,
            annotate,
            ticks,
            tick_w,
        }
    }

    /// Top-left pixel of the grid.
    fn origin(&self) -> (i32, i32) {
        ((MARGIN + self.row_label_w) as i32, TITLE_H as i32)
    }
}

impl Figure for Heatmap<'_> {
    fn size(&self) -> (u32, u32) {
        let grid_w = self.cols.len() as u32 * self.cell;
        let grid_h = self.rows.len() as u32 * self.cell;
        let w = MARGIN + self.row_label_w + grid_w + BAR_GAP + BAR_W + 6 + self.tick_w + MARGIN;
        let w = w.max(text_size(self.title, TITLE_PX).0 + 2 * MARGIN);
        (w, TITLE_H + grid_h + self.col_band_h + MARGIN)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (w, _) = self.size();
        let c = self.cell as i32;
        let (gx, gy) = self.origin();
        let (nr, nc) = (self.rows.len() as i32, self.cols.len() as i32);
        let centre = Pos::new(HPos::Center, VPos::Center);

        root.draw_text(
            self.title,
            &text(TITLE_PX).pos(centre),
            (w as i32 / 2, TITLE_H as i32 / 2),
        )?;

        let border = RGBColor(255, 255, 255).stroke_width(1);
        for r in 0..nr {
            for k in 0..nc {
                let v = self.values[(r * nc + k) as usize];
                let t = v / self.scale;
                let (x, y) = (gx + k * c, gy + r * c);
                root.draw(&Rectangle::new(
                    [(x, y), (x + c, y + c)],
                    diverging(t).filled(),
                ))?;
                root.draw(&Rectangle::new([(x, y), (x + c, y + c)], border))?;
                if self.annotate {
                    let ink = if t.abs() > 0.55 { WHITE } else { BLACK };
                    root.draw_text(
                        &value_label(v, self.scale),
                        &text(CELL_PX).color(&ink).pos(centre),
                        (x + c / 2, y + c / 2),
                    )?;
                }
            }
        }

        let right_mid = Pos::new(HPos::Right, VPos::Center);
        for (r, label) in self.rows.iter().enumerate() {
            let y = gy + r as i32 * c + c / 2;
            root.draw_text(label, &text(LABEL_PX).pos(right_mid), (gx - 8, y))?;
        }
        let below = gy + nr * c + 8;
        for (k, label) in self.cols.iter().enumerate() {
            let x = gx + k as i32 * c + c / 2;
            if self.cols_vertical {
                // Rotated a quarter-turn anticlockwise: reads upwards, ending at the grid.
                let style = text(LABEL_PX)
                    .transform(FontTransform::Rotate270)
                    .pos(right_mid);
                root.draw_text(label, &style, (x, below))?;
            } else {
                root.draw_text(
                    label,
                    &text(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Top)),
                    (x, below),
                )?;
            }
        }

        // Colour bar: +scale at the top, -scale at the bottom, as tall as the grid.
        let bx = gx + nc * c + BAR_GAP as i32;
        let bh = nr * c;
        let steps = bh.max(1);
        for i in 0..steps {
            let t = 1.0 - 2.0 * (f64::from(i) + 0.5) / f64::from(steps);
            root.draw(&Rectangle::new(
                [(bx, gy + i), (bx + BAR_W as i32, gy + i + 1)],
                diverging(t).filled(),
            ))?;
        }
        root.draw(&Rectangle::new(
            [(bx, gy), (bx + BAR_W as i32, gy + bh)],
            BLACK.stroke_width(1),
        ))?;
        let left_mid = Pos::new(HPos::Left, VPos::Center);
        for (t, label) in &self.ticks {
            let y = gy + ((1.0 - t) / 2.0 * f64::from(bh)).round() as i32;
            let x = bx + BAR_W as i32;
            root.draw(&PathElement::new(
                vec![(x, y), (x + 5, y)],
                BLACK.stroke_width(1),
            ))?;
            root.draw_text(label, &text(TICK_PX).pos(left_mid), (x + 8, y))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::diverging;
    use plotters::style::RGBColor;

    #[test]
    fn colour_map_is_centred_and_ends_at_the_stops() {
        assert_eq!(diverging(0.0), RGBColor(0xF7, 0xF7, 0xF7));
        assert_eq!(diverging(-1.0), RGBColor(0x21, 0x66, 0xAC));
        assert_eq!(diverging(1.0), RGBColor(0xB2, 0x18, 0x2B));
        assert_eq!(diverging(7.0), diverging(1.0));
    }
}
