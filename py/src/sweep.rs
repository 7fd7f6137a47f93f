//! `grp sweep` from Python: the plan and the cells of `grp_jobs::sweep`, so that
//! `grp_model.sweep` (local or Ray backend) and `grp_model.tune` give the CLI's rows.

use std::ops::ControlFlow;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use grp_core::EpisodeMetrics;
use grp_jobs::config::RunConfig;
use grp_jobs::jobs::Joint;
use grp_jobs::sweep::{self, Plan, Row};
use pyo3::prelude::*;
use pyo3::types::PyBool;

use crate::config::parse;
use crate::errors::{arg_count, no_panic, raise, ser_to_py};

/// Most threads a local sweep may be given (far more than any machine's cores).
const MAX_THREADS: u64 = 4096;
use crate::jobs::progress_flow;

/// The plan of a grid (JSON object of lists) over a base run config (JSON; None: defaults)
/// with `episodes` laid over the base.
fn make_plan(
    py: Python<'_>,
    grid_json: &str,
    base_json: Option<&str>,
    episodes: Option<usize>,
) -> PyResult<Plan> {
    let grid: serde_json::Value = serde_json::from_str(grid_json)
        .map_err(|e| raise(py, "ConfigError", format!("grid: not JSON: {e}")))?;
    let mut base = match base_json {
        None => RunConfig::default(),
        Some(text) => {
            let v: serde_json::Value = serde_json::from_str(text)
                .map_err(|e| raise(py, "ConfigError", format!("base: not JSON: {e}")))?;
            parse(py, "RunConfig", &v)?
        }
    };
    if let Some(n) = episodes {
        base.hip.episodes = n;
        base.knee.episodes = n;
    }
    base.validate()
        .map_err(|e| raise(py, "ConfigError", format!("base configuration: {e}")))?;
    let axes = sweep::axes_from_json(&grid).map_err(|e| raise(py, "ConfigError", e.to_string()))?;
    let plan = sweep::plan(&base, axes).map_err(|e| raise(py, "ConfigError", e.to_string()))?;
    // What the CLI says on stderr (cells segmented joint by joint) is a UserWarning here.
    for note in &plan.notes {
        let text = std::ffi::CString::new(note.as_str()).unwrap_or_default();
        let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
        PyErr::warn(py, &category, &text, 2)?;
    }
    Ok(plan)
}

fn rows_to_py<'py>(py: Python<'py>, rows: &[Row]) -> PyResult<Bound<'py, PyAny>> {
    ser_to_py(py, &rows)
}

/// The cells of a grid: a list of `{"cell": id, "overrides": {key: value}}`, in order.
/// Validates everything first (`ConfigError` naming the key).
#[pyfunction]
#[pyo3(signature = (grid_json, base_json=None, episodes=None))]
pub fn sweep_plan<'py>(
    py: Python<'py>,
    grid_json: &str,
    base_json: Option<&str>,
    episodes: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let plan = make_plan(py, grid_json, base_json, episodes)?;
    let cells: Vec<serde_json::Value> = plan
        .cells
        .iter()
        .map(|c| {
            serde_json::json!({
                "cell": c.id,
                "overrides": c.overrides.iter().map(|(k, v)| {
                    (k.clone(), serde_json::to_value(v).unwrap_or(serde_json::Value::Null))
                }).collect::<serde_json::Map<_, _>>(),
                "config_toml": c.config.to_toml(),
            })
        })
        .collect();
    ser_to_py(py, &cells)
}

/// Every cell of a grid on `threads` workers (None: all cores), as `grp sweep`: the rows of
/// results.jsonl in cell order. The GIL is released; Ctrl-C starts no new cell, stops the
/// running ones at the end of their current episode and raises the KeyboardInterrupt within
/// about a second, with the rows of the cells that had finished as its `rows` attribute.
#[pyfunction]
#[pyo3(signature = (grid_json, base_json=None, episodes=None, threads=None))]
pub fn sweep_local<'py>(
    py: Python<'py>,
    grid_json: &str,
    base_json: Option<&str>,
    episodes: Option<usize>,
    threads: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    // As `grp sweep --threads`: at least 1 (None: all cores); a ConfigError, not an
    // OverflowError, for a negative number.
    let threads = match threads.filter(|t| !t.is_none()) {
        Some(t) => arg_count(t, "threads", 1, MAX_THREADS)?,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let plan = make_plan(py, grid_json, base_json, episodes)?;
    let todo: Vec<usize> = (0..plan.cells.len()).collect();
    let rows: Mutex<Vec<Option<Row>>> = Mutex::new(vec![None; plan.cells.len()]);
    let interrupted = AtomicBool::new(false);
    let stop = || interrupted.load(Ordering::SeqCst);
    // On Ctrl-C the running cells stop at the end of their learners' current episode.
    let observer = |_: Joint, _: &EpisodeMetrics| {
        if interrupted.load(Ordering::SeqCst) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let on_done = |cell: &sweep::Cell, r: sweep::CellResult| {
        if let Ok(mut v) = rows.lock() {
            v[cell.index] = Some(r.row);
        }
    };
    let mut signal: Option<PyErr> = None;
    no_panic(py, "sweep", || {
        let ran = std::thread::scope(|s| {
            let worker = s.spawn(|| {
                sweep::run_cells_observed(
                    &plan,
                    &todo,
                    threads,
                    &stop,
                    &observer,
                    &|_| {},
                    &on_done,
                )
            });
            // Python runs signal handlers on its main thread only (this one, not the cells'
            // workers): polled while the cells run.
            while !worker.is_finished() {
                py.detach(|| std::thread::sleep(Duration::from_millis(50)));
                if let Err(e) = py.check_signals() {
                    interrupted.store(true, Ordering::SeqCst);
                    signal.get_or_insert(e);
                }
            }
            worker
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p))
        });
        ran.map_err(|e| raise(py, "GrpError", format!("cannot start the threads: {e}")))
    })?;
    let rows: Vec<Row> = rows
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect();
    if let Some(e) = signal {
        // The finished cells are kept with the exception; those stopped by it are not rows.
        let done: Vec<Row> = rows
            .into_iter()
            .filter(|r| {
                !r.error
                    .as_deref()
                    .is_some_and(|e| e.starts_with("stopped early"))
            })
            .collect();
        e.value(py).setattr("rows", rows_to_py(py, &done)?)?;
        return Err(e);
    }
    rows_to_py(py, &rows)
}

/// Cell `index` of a grid, trained and scored on a pool of `threads` threads: its row of
/// results.jsonl as JSON text. `progress(joint, metrics)` is called after every episode of each
/// learner (from the training threads, with the GIL); returning False stops training (the row's
/// `error` says so). A learner that diverges gives a row with `error` set, not an exception.
#[pyfunction]
#[pyo3(signature = (grid_json, base_json, episodes, index, progress=None, threads=1))]
pub fn sweep_cell(
    py: Python<'_>,
    grid_json: &str,
    base_json: Option<&str>,
    episodes: Option<usize>,
    index: usize,
    progress: Option<Py<PyAny>>,
    threads: usize,
) -> PyResult<String> {
    let plan = make_plan(py, grid_json, base_json, episodes)?;
    let Some(cell) = plan.cells.get(index) else {
        return Err(raise(
            py,
            "ConfigError",
            format!(
                "cell index {index} out of range: the grid has {} cells",
                plan.cells.len()
            ),
        ));
    };
    let progress = progress.filter(|p| !p.is_none(py));
    let failure: Mutex<Option<PyErr>> = Mutex::new(None);
    let stop = AtomicBool::new(false);
    let observer = |joint: Joint, m: &EpisodeMetrics| -> ControlFlow<()> {
        if stop.load(Ordering::SeqCst) {
            return ControlFlow::Break(());
        }
        let Some(cb) = &progress else {
            return ControlFlow::Continue(());
        };
        let flow = Python::attach(|py| -> PyResult<bool> {
            let d = ser_to_py(py, m)?;
            let ret = cb.bind(py).call1((joint.name(), d))?;
            Ok(!ret.is(&*PyBool::new(py, false)))
        });
        progress_flow(flow, &stop, &failure)
    };
    let result = no_panic(py, "sweep cell", || {
        Ok(py.detach(|| sweep::run_cell(cell, threads.max(1), &observer)))
    })?;
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    Ok(result.row.to_line())
}
