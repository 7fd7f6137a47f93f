//! Figures for `grp reproduce`: stacked line panels, an annotated heatmap and grouped bars,
//! each written as an SVG and a PNG beside each other.
//!
//! The module knows nothing of the simulator or the learner: callers pass plain slices and
//! strings, with the units already in the labels (`"torque (N·m)"`, `"time (s)"`).
//!
//! - [`line_figure`] stacks one [`Panel`] per row, all sharing the x axis (e.g. target vs
//!   learned torque over time above each layer's π^k over time). Non-finite points break a
//!   line instead of being drawn; an empty series draws nothing.
//! - [`heatmap`] draws a matrix with a diverging colour map centred on 0, the value printed in
//!   each cell and a colour bar (e.g. the weight map of a generator). Non-finite values are an
//!   error: a weight map with a NaN in it is a bug to report, not a picture to draw.
//! - [`grouped_bars`] draws one group of bars per category with optional horizontal reference
//!   lines (e.g. landing error per test swing, target vs learned controller, against the paper's
//!   mean).
//! - [`layer_steps`] draws the layer in charge along a few episodes, one step line each
//!   (`grp fit`'s `layers.svg`).
//!
//! Every figure is rendered completely to temporary files in the destination directory, which
//! are then renamed onto `stem.svg` and `stem.png`, so a reader never sees a half-written figure
//! and a failed figure leaves no file behind. Text is drawn with DejaVu Sans, embedded in the
//! binary (see `crates/grp-jobs/assets/DejaVuSans-LICENSE.txt`), so PNGs render the same on a
//! machine without any fonts installed; SVGs name the generic `sans-serif` family and let the
//! viewer pick the face. Colours are the Okabe–Ito palette, which stays distinguishable under
//! the common colour-vision deficiencies.
//!
//! ```no_run
//! use grp_jobs::plot::{line_figure, LineFigure, Panel, Series};
//! let t: Vec<f64> = (0..100).map(|i| f64::from(i) * 0.01).collect();
//! let fig = LineFigure {
//!     title: "Hip torque, test swing 3".into(),
//!     x_label: "time (s)".into(),
//!     panels: vec![Panel {
//!         title: "hip, 1 layer".into(),
//!         y_label: "torque (N·m)".into(),
//!         series: vec![
//!             Series::new("target", t.clone(), t.iter().map(|s| s.sin()).collect()),
//!             Series::new("learned", t.clone(), t.iter().map(|s| 0.9 * s.sin()).collect())
//!                 .dashed(),
//!         ],
//!         y_range: None,
//!     }],
//! };
//! let written = line_figure(&fig, std::path::Path::new("out/fig4_hip"))?;
//! assert_eq!(written.len(), 2); // out/fig4_hip.svg, out/fig4_hip.png
//! # Ok::<(), grp_jobs::plot::PlotError>(())
//! ```

mod bars;
mod common;
mod heatmap;
mod layers;
mod line;

use std::path::PathBuf;

pub use bars::grouped_bars;
pub use heatmap::heatmap;
pub use layers::{LAYER_EPISODES_SHOWN, layer_steps};
pub use line::line_figure;

/// One line in a [`Panel`]: points `(x[i], y[i])` joined in order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend entry, e.g. `"learned"`.
    pub label: String,
    /// Abscissae, in the unit of the figure's [`LineFigure::x_label`]. Same length as `y`.
    pub x: Vec<f64>,
    /// Ordinates, in the unit of the panel's [`Panel::y_label`]. A non-finite value (or a
    /// non-finite `x`) is left out and breaks the line there.
    pub y: Vec<f64>,
    /// Draw the line dashed (e.g. for the learned curve beside a solid target).
    pub dashed: bool,
}

impl Series {
    /// A solid line.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            dashed: false,
        }
    }

    /// The same line, dashed.
    #[must_use]
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// One row of a [`LineFigure`]: a chart with its own y axis and legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Caption above the chart, e.g. `"knee, 3 layers: responsibilities"`.
    pub title: String,
    /// Y-axis description with its unit, e.g. `"torque (N·m)"`.
    pub y_label: String,
    /// The lines, coloured in order from the Okabe–Ito palette (cycling after eight).
    pub series: Vec<Series>,
    /// Fixed y range `(low, high)`; `None` fits the finite data with a 5 % margin. Parts of
    /// lines outside a fixed range are clipped.
    pub y_range: Option<(f64, f64)>,
}

/// Panels stacked vertically sharing one x axis, with a title on top and each panel's legend
/// to its right (outside the plotting area, so it never hides data).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineFigure {
    /// Figure title.
    pub title: String,
    /// X-axis description with its unit, e.g. `"time (s)"`, shown under the bottom panel.
    pub x_label: String,
    /// The panels, top to bottom. With none, the figure shows its title and "no data".
    pub panels: Vec<Panel>,
}

/// Why a figure could not be written. Every variant names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The data cannot be drawn as asked; nothing was written.
    #[error("figure {path}: {problem}")]
    InvalidData {
        /// The figure's path stem (without `.svg` / `.png`).
        path: PathBuf,
        /// What is wrong and how to fix it.
        problem: String,
    },
    /// Creating, writing or renaming a file failed.
    #[error("cannot write {path}: {source} (does the directory exist and is it writable?)")]
    Io {
        /// The file that could not be written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A finished figure could not be moved onto its path: something other than a regular file
    /// is there, or the move failed (the error says where the figure was kept).
    #[error(transparent)]
    Output(crate::output::OutputError),
    /// The plotting library failed while drawing or encoding.
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The file being drawn.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
}

#[cfg(test)]
mod tests;
