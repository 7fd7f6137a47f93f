//! What the three figure kinds share: the embedded font, the palette, text measurement,
//! the legend column and the atomic SVG + PNG writer.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};

use super::PlotError;
use crate::output::{OutputError, StagedFile};

/// DejaVu Sans 2.37 (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`).
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The family name under which the embedded font is registered; SVGs carry it as
/// `font-family`, which every viewer resolves to some sans-serif face.
pub(super) const FAMILY: &str = "sans-serif";

/// Font sizes in pixels.
pub(super) const TITLE_PX: u32 = 22;
pub(super) const CAPTION_PX: u32 = 17;
pub(super) const LABEL_PX: u32 = 15;
pub(super) const TICK_PX: u32 = 13;
pub(super) const LEGEND_PX: u32 = 14;

/// Okabe & Ito (2008), "Color Universal Design": blue, vermillion, bluish green, orange,
/// reddish purple, sky blue, black, yellow. Yellow is last: it is faint on white.
pub(super) const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0x00, 0x00, 0x00),
    RGBColor(0xF0, 0xE4, 0x42),
];

/// The `i`-th palette colour, cycling.
pub(super) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Registers the embedded font once per process; `false` if it could not be parsed
/// (which would mean the asset is corrupt).
fn font_ready() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT_BYTES).is_ok())
}

/// Plotters draws a font of size `s` with an em of `s / 1.24` pixels (and writes that as the
/// SVG `font-size`); sizes here are ems in pixels, so they are scaled up by this much.
const PLOTTERS_EM: f64 = 1.24;

/// The embedded font with an em of `px` pixels.
fn font(px: u32) -> FontDesc<'static> {
    (FAMILY, f64::from(px) * PLOTTERS_EM).into_font()
}

/// Text style with an em of `px` pixels in the embedded font, black.
pub(super) fn text(px: u32) -> TextStyle<'static> {
    TextStyle::from(font(px)).color(&BLACK)
}

/// Width and height of `s` in pixels at an em of `px`, from the embedded font's metrics.
pub(super) fn text_size(s: &str, px: u32) -> (u32, u32) {
    font(px)
        .box_size(s)
        .unwrap_or((s.chars().count() as u32 * px / 2, px))
}

/// `"stem" + ext`, keeping any dots already in the stem (`fig4.hip` → `fig4.hip.svg`).
pub(super) fn with_suffix(stem: &Path, ext: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(ext);
    PathBuf::from(s)
}

/// An [`PlotError::InvalidData`] for the figure at `stem`.
pub(super) fn invalid(stem: &Path, problem: impl Into<String>) -> PlotError {
    PlotError::InvalidData {
        path: stem.to_path_buf(),
        problem: problem.into(),
    }
}

/// A figure that can draw itself on any plotters backend, so that one description yields
/// both the SVG and the PNG.
pub(super) trait Figure {
    /// Canvas size in pixels (width, height).
    fn size(&self) -> (u32, u32);
    /// Draws everything on `root`, which is already filled white.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// What drawing on backend `DB` returns.
pub(super) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Renders `fig` to `stem.svg` and `stem.png`, each through a [`StagedFile`] moved into place
/// (replacing a regular file of the same name, nothing else) once both are complete.
pub(super) fn write_figure(fig: &impl Figure, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let svg_path = with_suffix(stem, ".svg");
    let png_path = with_suffix(stem, ".png");
    if stem.file_name().is_none() {
        return Err(invalid(
            stem,
            "the figure path has no file name; pass e.g. `out/fig4`",
        ));
    }
    if !font_ready() {
        return Err(PlotError::Draw {
            path: png_path,
            message: "the embedded DejaVu Sans font could not be parsed".into(),
        });
    }
    let size = fig.size();
    let draw_err = |path: &Path, e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(&svg_path, &e))?;
        fig.draw(&root).map_err(|e| draw_err(&svg_path, &e))?;
        root.present().map_err(|e| draw_err(&svg_path, &e))?;
    }
    let svg_tmp = StagedFile::keeping_extension(&svg_path, true);
    std::fs::write(svg_tmp.path(), svg.as_bytes()).map_err(|source| PlotError::Io {
        path: svg_path.clone(),
        source,
    })?;

    let png_tmp = StagedFile::keeping_extension(&png_path, true);
    {
        let root = BitMapBackend::new(png_tmp.path(), size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(&png_path, &e))?;
        fig.draw(&root).map_err(|e| draw_err(&png_path, &e))?;
        root.present().map_err(|e| draw_err(&png_path, &e))?;
    }
    if !png_tmp.path().exists() {
        return Err(PlotError::Draw {
            path: png_path,
            message: "the PNG encoder wrote nothing".into(),
        });
    }

    svg_tmp.persist().map_err(plot_err)?;
    png_tmp.persist().map_err(plot_err)?;
    Ok(vec![svg_path, png_path])
}

/// A failed move into place as a [`PlotError`]: an I/O error as [`PlotError::Io`], a target
/// that is not a regular file (or a kept result) as [`PlotError::Output`].
fn plot_err(e: OutputError) -> PlotError {
    match e {
        OutputError::Io { path, source } => PlotError::Io { path, source },
        other => PlotError::Output(other),
    }
}

/// A legend entry: a line swatch (solid or dashed) or a filled box, and its label.
pub(super) struct LegendEntry<'a> {
    pub label: &'a str,
    pub colour: RGBColor,
    pub kind: Swatch,
}

/// How a legend entry's swatch is drawn.
#[derive(Clone, Copy)]
pub(super) enum Swatch {
    Line { dashed: bool },
    Box,
}

/// Swatch width, gap to the label, and padding, in pixels.
const SWATCH_W: i32 = 30;
const SWATCH_GAP: i32 = 8;
const LEGEND_PAD: i32 = 10;

/// The width a legend column needs for these labels, clamped to `[min, max]` pixels.
pub(super) fn legend_width<'a>(labels: impl Iterator<Item = &'a str>, min: u32, max: u32) -> u32 {
    let widest = labels.map(|l| text_size(l, LEGEND_PX).0).max().unwrap_or(0);
    (widest + (SWATCH_W + SWATCH_GAP + 2 * LEGEND_PAD) as u32).clamp(min, max)
}

/// Draws `entries` top-down from `(x, y)` (absolute pixels, top-left), one per line, keeping
/// to at most `max_h` pixels of height by tightening the line spacing.
pub(super) fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    max_h: i32,
    entries: &[LegendEntry<'_>],
) -> DrawResult<DB> {
    if entries.is_empty() {
        return Ok(());
    }
    let n = entries.len() as i32;
    let step = (LEGEND_PX as i32 + 8).min((max_h / n).max(LEGEND_PX as i32 - 2));
    let style = text(LEGEND_PX).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, e) in entries.iter().enumerate() {
        let cy = y + step / 2 + i as i32 * step;
        let x0 = x + LEGEND_PAD;
        match e.kind {
            Swatch::Line { dashed: false } => {
                root.draw(&PathElement::new(
                    vec![(x0, cy), (x0 + SWATCH_W, cy)],
                    e.colour.stroke_width(3),
                ))?;
            }
            Swatch::Line { dashed: true } => {
                for k in 0..3 {
                    let a = x0 + k * 12;
                    root.draw(&PathElement::new(
                        vec![(a, cy), (a + 7, cy)],
                        e.colour.stroke_width(3),
                    ))?;
                }
            }
            Swatch::Box => {
                root.draw(&Rectangle::new(
                    [(x0 + 6, cy - 7), (x0 + SWATCH_W - 6, cy + 7)],
                    e.colour.filled(),
                ))?;
            }
        }
        root.draw(&Text::new(
            e.label.to_string(),
            (x0 + SWATCH_W + SWATCH_GAP, cy),
            style.clone(),
        ))?;
    }
    Ok(())
}

/// `(lo, hi)` of the values, ignoring non-finite ones; `None` if there are none.
pub(super) fn finite_extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widens `(lo, hi)` by `frac` of its span on each side; a zero span becomes a unit-ish one
/// around the value so that a constant line is drawn mid-height.
pub(super) fn pad_range((lo, hi): (f64, f64), frac: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 && span.is_finite() {
        (lo - frac * span, hi + frac * span)
    } else {
        let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - half, hi + half)
    }
}

/// Decimals that tick labels of the axis `(lo, hi)` need, for at most `max_points` ticks.
///
/// Plotters puts f64 ticks at multiples of the finest step of the form {1, 2, 5} × 10^k that
/// yields no more than `max_points` of them inside the range; this finds that step the same
/// way and returns the decimals it needs, so that every label of an axis has as many (plotters'
/// own labels drop trailing zeros: `0.0, 0.05, 0.1`).
pub(super) fn tick_decimals((lo, hi): (f64, f64), max_points: usize) -> usize {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return 2;
    }
    let top = span.log10().floor() as i32 + 1;
    let mut best = 10f64.powi(top);
    'search: for e in (top - 8..top).rev() {
        for m in [5.0, 2.0, 1.0] {
            let step = m * 10f64.powi(e);
            let count = (hi / step).floor() - (lo / step).ceil() + 1.0;
            if count > max_points as f64 {
                break 'search;
            }
            best = step;
        }
    }
    (-(best.log10() + 1e-9).floor()).max(0.0) as usize
}

/// `v` with `decimals` decimals, without a minus sign on zero.
pub(super) fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// Cell-annotation format for a value on a scale whose largest magnitude is `scale`:
/// three significant digits of the scale, scientific outside `[1e-3, 1e5)`.
pub(super) fn value_label(v: f64, scale: f64) -> String {
    if scale >= 1e5 || (scale > 0.0 && scale < 1e-3) {
        return format!("{v:.1e}");
    }
    let decimals = if scale > 0.0 {
        (2.0 - scale.log10().floor()).clamp(0.0, 5.0) as usize
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}
