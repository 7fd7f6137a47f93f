//! Which layer is in charge along a few episodes: one step line per episode, stacked.

use std::path::{Path, PathBuf};

use super::{LineFigure, Panel, PlotError, Series, line_figure};

/// Episodes drawn at most: the figure stays readable; the report holds them all.
pub const LAYER_EPISODES_SHOWN: usize = 6;

/// Draws, for each of the first [`LAYER_EPISODES_SHOWN`] episodes of `episodes` (the layer in
/// charge at each row, as `grp fit` reports it), a step line of the layer against the row, one
/// panel per episode, to `stem.svg` and `stem.png`, and returns the two paths. An empty list
/// draws the title and "no data".
pub fn layer_steps(
    title: &str,
    episodes: &[Vec<usize>],
    stem: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    let top = episodes.iter().flatten().copied().max().unwrap_or(0) as f64;
    let panels = episodes
        .iter()
        .take(LAYER_EPISODES_SHOWN)
        .enumerate()
        .map(|(e, layers)| {
            // Row t is held over [t, t + 1): two points per row draw the steps.
            let x = (0..layers.len())
                .flat_map(|t| [t as f64, t as f64 + 1.0])
                .collect();
            let y = layers.iter().flat_map(|&l| [l as f64; 2]).collect();
            Panel {
                title: format!("episode {e}"),
                y_label: "layer".into(),
                series: vec![Series::new("in charge", x, y)],
                y_range: Some((-0.5, top + 0.5)),
            }
        })
        .collect();
    let fig = LineFigure {
        title: title.into(),
        x_label: "row".into(),
        panels,
    };
    line_figure(&fig, stem)
}
