//! `grp sweep`: train and score every cell of a grid of run-config overrides, in parallel.
//!
//! A sweep is the Cartesian product of [`Axis`] values (`--set KEY=V1,V2,…` or a `--grid`
//! file), each laid over a base [`RunConfig`]. The keys are the dotted keys of `config.toml`
//! (`knee.mu`, `hip.layers`, `scenario.train_swings`, `seed`, …); `a.x+b.x` sets two keys to
//! the same value. The axes are sorted by key, the cells numbered in the order of the product
//! with the last axis changing fastest (`c000`, `c001`, …): the same grid always gives the same
//! cells, whatever the order of the flags. Every key and value is checked, and every cell's
//! configuration validated, before anything runs ([`plan`]).
//!
//! Each cell ([`run_cell`]) does what `grp train` does on its configuration — demonstrations
//! from the training set, the hip and knee learners from the cell's seed — on a rayon pool of
//! its own (one thread in `grp sweep`: one cell per core, each cell sequential), then scores
//! the models in closed loop with `grp eval`'s evaluation ([`crate::jobs::evaluate`]) on the
//! scenario's validation swings (where a choice is made) and test swings (which only score),
//! and measures the module–phase agreement of each model's arg-max layer along the target
//! controller's test swings ([`crate::reproduce::modularity_of`], as `grp reproduce`). A cell is
//! a pure function of its configuration, so the rows (apart from `train_s`) and the models are
//! bit-identical for any thread count, and `grp train --config cells/<cell>/config.toml` writes
//! the cell's `model.json` byte for byte.
//!
//! A learner that diverges is a result: its row has `error` set and no scores ([`Row`]).
//!
//! The **validation score** orders the cells ([`rank`]): cells that failed come last, then
//! more validation touchdowns first, then the smaller mean validation landing error.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use grp_core::{EpisodeMetrics, Grp};
use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, RunConfig};
use crate::jobs::{
    Demonstrations, EvalReport, Joint, StreamError, evaluate_streaming, train_pair, values_along,
};
use crate::model_file::ModelPair;
use crate::output::{OutputError, write_atomic};
use crate::plot::{LineFigure, Panel, PlotError, Series, heatmap, line_figure};
use crate::reproduce::{
    Criteria, ReproduceError, argmax_layers, min_steps, modularity_of, phase_labels,
};

mod grid;
pub use grid::*;
mod summary;
pub use summary::*;
#[cfg(test)]
mod tests;

/// Most cells a sweep may have (a grid of `--set` lists grows as their product; a typo such as
/// `seed=1,2,…` with thousands of values would otherwise run for days).
pub const MAX_CELLS: usize = 10_000;
/// The results file of a sweep directory: one [`Row`] per line.
pub const RESULTS_FILE: &str = "results.jsonl";
/// The base configuration of a sweep directory.
pub const BASE_FILE: &str = "base.toml";
/// The grid of a sweep directory, in the `--grid` format.
pub const GRID_FILE: &str = "grid.toml";
/// The summary of a sweep directory.
pub const SUMMARY_FILE: &str = "summary.md";
/// The cells' directories of a sweep directory.
pub const CELLS_DIR: &str = "cells";
/// Figure stem prefix: the validation score against each swept key (`strip_<key>`).
pub const STRIP_FIGURE: &str = "strip_";
/// Figure stem: the validation score over the first two swept keys.
pub const HEATMAP_FIGURE: &str = "score_heatmap";

/// Why a sweep cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A `--set` argument, a grid file or a grid value is malformed or names an unknown key or
    /// a value of the wrong type.
    #[error("{0}")]
    Grid(String),
    /// A cell's configuration is invalid as a whole (e.g. a swept value out of range).
    #[error("cell {cell} ({overrides}): {source}")]
    Cell {
        /// The cell's id.
        cell: String,
        /// Its overrides, `key = value, …`.
        overrides: String,
        /// What is wrong.
        source: ConfigError,
    },
}

/// One cell of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Position in the plan.
    pub index: usize,
    /// `c000`, `c001`, … (zero-padded to the number of cells).
    pub id: String,
    /// The value of each axis, in axis order.
    pub overrides: Vec<(String, toml::Value)>,
    /// The base configuration with the overrides applied (validated by [`plan`]).
    pub config: RunConfig,
}

impl Cell {
    /// `key = value, …`.
    pub fn label(&self) -> String {
        label(&self.overrides)
    }
}

fn label(overrides: &[(String, toml::Value)]) -> String {
    overrides
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A validated sweep: its base, its axes (sorted by key) and its cells.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The configuration the overrides are laid over.
    pub base: RunConfig,
    /// The axes, sorted by key.
    pub axes: Vec<Axis>,
    /// Every cell, in order.
    pub cells: Vec<Cell>,
    /// What the plan changed besides the overrides, to say on stderr: cells whose `hip.layers`
    /// or `knee.layers` override made the joints differ in layers are segmented joint by joint
    /// ([`RunConfig::set_layers`]).
    pub notes: Vec<String>,
}

fn set_path(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().unwrap_or_default();
    let mut t = table;
    for p in parts {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is a value, not a table"))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// Checks one key = value on its own: the key exists in `config.toml` and the value has its
/// type (the message of the TOML parser, without a position in a file the user never wrote).
fn check_override(path: &str, value: &toml::Value) -> Result<(), String> {
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err("is not a dotted key (e.g. knee.mu)".to_string());
    }
    let mut t = toml::Table::new();
    set_path(&mut t, path, value.clone())?;
    let text = toml::to_string(&t).map_err(|e| e.to_string())?;
    toml::from_str::<RunConfig>(&text)
        .map(|_| ())
        .map_err(|e| e.message().trim().replace('\n', "; "))
}

/// Validates a grid against a base configuration and lists its cells: every key must be a key
/// of `config.toml` and every value of its type ([`SweepError::Grid`], naming the key), no key
/// may be swept twice, and every cell's configuration must validate with at least one
/// validation swing ([`SweepError::Cell`]). Nothing runs.
pub fn plan(base: &RunConfig, axes: Vec<Axis>) -> Result<Plan, SweepError> {
    let mut axes = axes;
    if axes.is_empty() {
        return Err(grid_err(
            "nothing to sweep: give at least one --set KEY=V1,V2,… or a --grid FILE.toml",
        ));
    }
    axes.sort_by(|a, b| a.key.cmp(&b.key));
    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    for a in &axes {
        if a.values.is_empty() {
            return Err(grid_err(format!(
                "key `{}` has no values; give at least one",
                a.key
            )));
        }
        // The same value twice is the same cell twice: a typo, never a second sample.
        for (j, v) in a.values.iter().enumerate() {
            if let Some(i) = a.values[..j].iter().position(|w| w == v) {
                return Err(grid_err(format!(
                    "key `{}` lists {v} twice (values {} and {}), which would run the same cell \
                     twice; give each value once",
                    a.key,
                    i + 1,
                    j + 1
                )));
            }
        }
        for p in a.paths() {
            if let Some(other) = seen.insert(p.to_string(), a.key.clone()) {
                return Err(grid_err(format!(
                    "key `{p}` is swept twice (in `{other}` and `{}`); give each key once",
                    a.key
                )));
            }
            for v in &a.values {
                check_override(p, v).map_err(|why| grid_err(format!("key `{p}` = {v}: {why}")))?;
            }
        }
    }
    let n = axes
        .iter()
        .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
        .filter(|&n| n <= MAX_CELLS)
        .ok_or_else(|| {
            grid_err(format!(
                "the grid has {} cells, more than {MAX_CELLS}; sweep fewer values",
                axes.iter()
                    .map(|a| a.values.len().to_string())
                    .collect::<Vec<_>>()
                    .join(" × ")
            ))
        })?;
    let width = n.saturating_sub(1).to_string().len().max(3);
    let base_table = toml::Table::try_from(base).expect("a RunConfig serialises to TOML");
    let mut cells = Vec::with_capacity(n);
    let mut apart = Vec::new();
    for index in 0..n {
        // Odometer order: the last axis changes fastest.
        let mut rest = index;
        let mut picks = vec![0; axes.len()];
        for (i, a) in axes.iter().enumerate().rev() {
            picks[i] = rest % a.values.len();
            rest /= a.values.len();
        }
        let overrides: Vec<(String, toml::Value)> = axes
            .iter()
            .zip(&picks)
            .map(|(a, &i)| (a.key.clone(), a.values[i].clone()))
            .collect();
        let id = format!("c{index:0width$}");
        let cell_err = |source: ConfigError| SweepError::Cell {
            cell: id.clone(),
            overrides: label(&overrides),
            source,
        };
        let mut table = base_table.clone();
        for (key, v) in &overrides {
            for p in key.split('+').map(str::trim) {
                set_path(&mut table, p, v.clone())
                    .map_err(|e| cell_err(ConfigError::Parse(format!("`{p}`: {e}"))))?;
            }
        }
        let mut config: RunConfig = table
            .try_into()
            .map_err(|e: toml::de::Error| cell_err(ConfigError::Parse(e.message().to_string())))?;
        // `--set knee.layers=3,5` alone means a knee of 3 and of 5 layers: as `grp train
        // --knee-layers`, each joint is then segmented on its own (unless the grid says).
        let paths: Vec<&str> = overrides
            .iter()
            .flat_map(|(k, _)| k.split('+').map(str::trim))
            .collect();
        if paths
            .iter()
            .any(|p| matches!(*p, "hip.layers" | "knee.layers"))
            && !paths.contains(&"shared_segments")
            && config
                .set_layers(Some(config.hip.layers), Some(config.knee.layers), "")
                .is_some()
        {
            apart.push(id.clone());
        }
        config.validate().map_err(cell_err)?;
        if config.scenario.validation_swings == 0 {
            return Err(cell_err(ConfigError::Run {
                field: "scenario.validation_swings".into(),
                value: "0".into(),
                reason: "a sweep scores its cells on the validation swings: set at least 1 \
                         (default 20)"
                    .into(),
            }));
        }
        cells.push(Cell {
            index,
            id,
            overrides,
            config,
        });
    }
    let notes = if apart.is_empty() {
        Vec::new()
    } else {
        vec![format!(
            "{} of the {n} cells ({}) give the hip and the knee different layers, which one \
             segmentation of both cannot: each joint is segmented on its own there \
             (shared_segments = false in the cell's config.toml, so no switch choice); sweep \
             `hip.layers+knee.layers` for both joints' layers with one segmentation",
            apart.len(),
            apart.join(", ")
        )]
    };
    Ok(Plan {
        base: base.clone(),
        axes,
        cells,
        notes,
    })
}

/// Landing and imitation of the learned controller on one set of swings (a row's
/// `validation` and `test`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SetScore {
    /// Mean landing error |α_end − α_tgt| over the touchdowns, degrees (null without any).
    pub mean_deg: Option<f64>,
    /// Max landing error over the touchdowns, degrees (null without any).
    pub max_deg: Option<f64>,
    /// Swings that ended in touchdown.
    pub touchdowns: usize,
    /// Mean imitation gap |α_end(learned) − α_end(target)| over the swings where both
    /// touched down, degrees (null without any).
    pub imitation_gap_deg: Option<f64>,
}

impl SetScore {
    /// The learned controller's numbers of an evaluation report.
    pub fn of(r: &EvalReport) -> Self {
        SetScore {
            mean_deg: r.learned.mean_deg,
            max_deg: r.learned.max_deg,
            touchdowns: r.learned.touchdowns,
            imitation_gap_deg: r.imitation.mean_gap_deg,
        }
    }
}

/// The models' fit (a row's `fit`): the torque fit over the training swings, as `train.json`
/// (`hip.fit.rmse`, `knee.fit.rmse`), and the module–phase agreement of each model's arg-max
/// layer with the target controller's phase along the test swings (open loop), as
/// `grp reproduce`'s `modularity`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// Hip torque RMSE over the training swings (predicted responsibilities), N·m.
    pub hip_rmse_nm: f64,
    /// Knee torque RMSE over the training swings, N·m.
    pub knee_rmse_nm: f64,
    /// NMI of the hip's arg-max layer with the phase, test swings.
    pub hip_nmi: f64,
    /// ARI of the hip's arg-max layer with the phase, test swings.
    pub hip_ari: f64,
    /// NMI of the knee's arg-max layer with the phase, test swings.
    pub knee_nmi: f64,
    /// ARI of the knee's arg-max layer with the phase, test swings.
    pub knee_ari: f64,
}

/// One line of `results.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The cell's id (`c000`, …; its directory under `cells/`).
    pub cell: String,
    /// The swept keys and the cell's values.
    pub overrides: serde_json::Map<String, serde_json::Value>,
    /// [`ModelPair::content_hash`] of the cell's models (null when training failed).
    pub model_hash: Option<String>,
    /// Closed loop on the scenario's validation swings (null when the cell failed).
    pub validation: Option<SetScore>,
    /// Closed loop on the scenario's test swings (null when the cell failed).
    pub test: Option<SetScore>,
    /// The models' fit (null when the cell failed).
    pub fit: Option<Fit>,
    /// Wall time of the demonstrations and the training, s (the one field that depends on the
    /// machine).
    pub train_s: f64,
    /// Why the cell failed (a diverged learner, a failed simulation), or null.
    pub error: Option<String>,
}

impl Row {
    /// The row as one line of JSON (no newline).
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).expect("a row serialises")
    }
}

/// A finished cell: its row and, when training succeeded, its models.
#[derive(Clone, Debug)]
pub struct CellResult {
    /// The row of `results.jsonl`.
    pub row: Row,
    /// The trained models (what `grp train` writes to model.json).
    pub models: Option<ModelPair>,
}

/// An observer that never stops training.
pub fn never_stop(_: Joint, _: &EpisodeMetrics) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// Trains and scores one cell on a rayon pool of `threads` threads of its own (1: sequential;
/// the result does not depend on it). `observer` follows both learners' episodes and may stop
/// them (the row then says so in `error`). Failures of the cell are in the row, never an `Err`.
pub fn run_cell(
    cell: &Cell,
    threads: usize,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> CellResult {
    let started = Instant::now();
    let mut row = Row {
        cell: cell.id.clone(),
        overrides: cell
            .overrides
            .iter()
            .map(|(k, v)| (k.clone(), toml_to_json(v)))
            .collect(),
        model_hash: None,
        validation: None,
        test: None,
        fit: None,
        train_s: 0.0,
        error: None,
    };
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            row.error = Some(format!("cannot start the cell's threads: {e}"));
            return CellResult { row, models: None };
        }
    };
    pool.install(|| {
        let models = score_into(cell, observer, started, &mut row);
        CellResult { row, models }
    })
}

/// The work of [`run_cell`]: fills `row` and returns the models when they were trained.
fn score_into(
    cell: &Cell,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
    started: Instant,
    row: &mut Row,
) -> Option<ModelPair> {
    let run = match cell.config.validate() {
        Ok(r) => r,
        Err(e) => {
            row.error = Some(format!("invalid configuration: {e}"));
            return None;
        }
    };
    let sc = &run.scenario;
    let trained = Demonstrations::for_run(&run).and_then(|demos| {
        let t = train_pair(&run, &demos, observer)?;
        Ok((demos, t))
    });
    row.train_s = started.elapsed().as_secs_f64();
    let (demos, trained) = match trained {
        Ok(t) => t,
        Err(e) => {
            row.error = Some(e.to_string());
            return None;
        }
    };
    let models = trained.models.clone();
    row.model_hash = Some(models.content_hash());
    if trained.stopped_early {
        row.error = Some(format!(
            "stopped early (hip after {} of {} episodes, knee after {} of {})",
            trained.hip_history.len(),
            run.hip.config().episodes,
            trained.knee_history.len(),
            run.knee.config().episodes
        ));
        return Some(models);
    }
    let scored = (|| -> Result<(SetScore, SetScore, Fit), String> {
        let report = trained
            .report(&demos, false)
            .map_err(|e| format!("fit: {e}"))?;
        // Streamed (as `grp eval`): what is kept of a swing is its summary and, for the test
        // swings, the target's phase and each model's arg-max layer at each step — not the
        // swings, whose records made a cell's memory grow with its swings (2.7 GB at 2000 +
        // 2000). The reports are bit-identical to the unstreamed evaluation's.
        let val = evaluate_streaming(
            sc,
            &models.hip,
            &models.knee,
            &crate::policy::Guard::default(),
            &sc.validation_set(),
            false,
            |_, _| Ok::<(), String>(()),
            |_, _, ()| Ok(()),
        )
        .map_err(|e| format!("validation: {e}"))?;
        type Labels = (Vec<usize>, Vec<usize>, Vec<usize>);
        let (mut phases, mut hip_labels, mut knee_labels) = (Vec::new(), Vec::new(), Vec::new());
        let test = evaluate_streaming(
            sc,
            &models.hip,
            &models.knee,
            &crate::policy::Guard::default(),
            &sc.test_set(),
            false,
            |i, swing| -> Result<Labels, String> {
                let target = &swing.target;
                let phase = phase_labels(std::slice::from_ref(target))
                    .map_err(|e| match e {
                        ReproduceError::Phase { step, phase, .. } => ReproduceError::Phase {
                            swing: i,
                            step,
                            phase,
                        },
                        e => e,
                    })
                    .map_err(|e| e.to_string())?
                    .pop()
                    .unwrap_or_default();
                let along = |joint: &str, m: &Grp| {
                    values_along(m, target)
                        .map(|v| argmax_layers(&v))
                        .map_err(|e| format!("{joint} model along a test swing: {e}"))
                };
                Ok((
                    phase,
                    along("hip", &models.hip)?,
                    along("knee", &models.knee)?,
                ))
            },
            |_, _, (p, h, k)| {
                phases.push(p);
                hip_labels.push(h);
                knee_labels.push(k);
                Ok(())
            },
        )
        .map_err(|e| match e {
            StreamError::Job(e) => format!("test: {e}"),
            StreamError::Sink(e) => e,
        })?;
        let min = min_steps(Criteria::default().active_min_ms, sc.dt_s());
        let agreement =
            |joint: &str, labels: &[Vec<usize>], m: &Grp| -> Result<(f64, f64), String> {
                let md = modularity_of(labels, m.layers(), &phases, min)
                    .map_err(|e| format!("{joint} module–phase agreement: {e}"))?;
                Ok((md.nmi, md.ari))
            };
        let (hip_nmi, hip_ari) = agreement("hip", &hip_labels, &models.hip)?;
        let (knee_nmi, knee_ari) = agreement("knee", &knee_labels, &models.knee)?;
        Ok((
            SetScore::of(&val),
            SetScore::of(&test),
            Fit {
                hip_rmse_nm: report.hip.fit.rmse,
                knee_rmse_nm: report.knee.fit.rmse,
                hip_nmi,
                hip_ari,
                knee_nmi,
                knee_ari,
            },
        ))
    })();
    match scored {
        Ok((v, t, f)) => {
            row.validation = Some(v);
            row.test = Some(t);
            row.fit = Some(f);
        }
        Err(e) => row.error = Some(e),
    }
    Some(models)
}

/// Runs the cells `todo` (indices into `plan.cells`) on `threads` workers of a rayon pool, one
/// cell per worker at a time, each cell sequential ([`run_cell`] with one thread), starting
/// them in order. Before a cell starts, `stop()` is asked: once it says true no further cell
/// starts and the running ones finish. `on_start` and `on_done` are called from the workers
/// (`on_done` as each cell finishes, in finishing order). Returns the number of cells run.
pub fn run_cells(
    plan: &Plan,
    todo: &[usize],
    threads: usize,
    stop: &(dyn Fn() -> bool + Sync),
    on_start: &(dyn Fn(&Cell) + Sync),
    on_done: &(dyn Fn(&Cell, CellResult) + Sync),
) -> Result<usize, rayon::ThreadPoolBuildError> {
    run_cells_observed(plan, todo, threads, stop, &never_stop, on_start, on_done)
}

/// [`run_cells`] with `observer` following the learners of every running cell ([`run_cell`]):
/// it may stop them, and the cell's row then says it stopped early (Python's Ctrl-C, which
/// should not wait for the running cells' last episodes).
pub fn run_cells_observed(
    plan: &Plan,
    todo: &[usize],
    threads: usize,
    stop: &(dyn Fn() -> bool + Sync),
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
    on_start: &(dyn Fn(&Cell) + Sync),
    on_done: &(dyn Fn(&Cell, CellResult) + Sync),
) -> Result<usize, rayon::ThreadPoolBuildError> {
    let workers = threads.max(1).min(todo.len().max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(workers)
        .build()?;
    let next = AtomicUsize::new(0);
    let ran = AtomicUsize::new(0);
    pool.broadcast(|_| {
        loop {
            if stop() {
                return;
            }
            let k = next.fetch_add(1, Ordering::SeqCst);
            let Some(&i) = todo.get(k) else { return };
            let cell = &plan.cells[i];
            on_start(cell);
            let result = run_cell(cell, 1, observer);
            ran.fetch_add(1, Ordering::SeqCst);
            on_done(cell, result);
        }
    });
    Ok(ran.into_inner())
}

/// The order of the validation score (see the module doc): failed cells last, then more
/// validation touchdowns, then the smaller mean validation landing error, then the cell id.
pub fn rank(rows: &[Row]) -> Vec<&Row> {
    let mut v: Vec<&Row> = rows.iter().collect();
    v.sort_by(|a, b| {
        let key = |r: &Row| {
            let val = r.validation.as_ref().filter(|_| r.error.is_none());
            (
                val.is_none(),
                std::cmp::Reverse(val.map_or(0, |s| s.touchdowns)),
                val.and_then(|s| s.mean_deg).unwrap_or(f64::INFINITY),
            )
        };
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0)
            .then(ka.1.cmp(&kb.1))
            .then(ka.2.total_cmp(&kb.2))
            .then(a.cell.cmp(&b.cell))
    });
    v
}

/// Writes a finished cell into `cells_dir/<id>/` (`config.toml`, and `model.json` when it was
/// trained) through a [`StagingDir`](crate::output::StagingDir) moved into place (replacing an
/// older directory of the same cell, as `--resume` may find), so a cell directory is always
/// complete.
pub fn write_cell(cells_dir: &Path, cell: &Cell, result: &CellResult) -> Result<(), OutputError> {
    let staging = crate::output::StagingDir::new(&cells_dir.join(&cell.id), true)?;
    write_atomic(
        &staging.path("config.toml"),
        cell.config.to_toml().as_bytes(),
    )?;
    if let Some(m) = &result.models {
        write_atomic(&staging.path("model.json"), m.to_json().as_bytes())?;
    }
    staging.commit().map(drop)
}

/// Reads the rows of a `results.jsonl` (each line kept as written, with its parsed row).
/// `what` names the file in errors.
pub fn read_results(text: &str, what: &str) -> Result<Vec<(String, Row)>, String> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str::<Row>(l)
                .map(|r| (l.to_string(), r))
                .map_err(|e| format!("{what} line {}: {e}", i + 1))
        })
        .collect()
}
