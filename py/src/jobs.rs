//! `grp train` and `grp eval` from Python: the same jobs of `grp_jobs::jobs`.

use std::ops::ControlFlow;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use grp_core::{EpisodeMetrics, StageStep};
use grp_jobs::config::{MAX_SWITCH_ANGLES, RunConfig, SwitchChoice};
use grp_jobs::jobs::{
    Demonstrations, Joint, StreamError, TrainEvent, choose_switches as choose_job,
    evaluate_streaming, train_pair_observed,
};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};
use swingleg_sim::sample_initial_conditions;

use crate::config::parse;
use crate::errors::{arg_count, arg_u64, grp_err, job_err, no_panic, raise, ser_to_py, sim_err};
use crate::pair::Model;

/// Trains a run (its config as JSON) as `grp train` does: demonstrations from the training
/// set, then the hip and knee learners in parallel. Returns a dict with `model` (a `Model`),
/// `report` (the content of train.json) and `config` (the resolved run config as JSON).
/// `progress(joint, metrics)` after every episode; `stages(joint, stage, event, value)` for the
/// merge, split, calibration and switch choice (`joint` None for both; `event` `"started"`
/// with the work ahead or None, `"advanced"` with the units done, `"finished"` with what
/// changed).
///
/// `hip_layers` / `knee_layers` set the layers as `grp train`'s flags do
/// (`RunConfig::set_layers`, named `layers_given` in its note, which is a `UserWarning` here).
#[pyfunction]
#[pyo3(signature = (run_json, progress=None, stages=None, *, hip_layers=None, knee_layers=None, layers_given=""))]
pub fn train_run<'py>(
    py: Python<'py>,
    run_json: &str,
    progress: Option<Py<PyAny>>,
    stages: Option<Py<PyAny>>,
    hip_layers: Option<usize>,
    knee_layers: Option<usize>,
    layers_given: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let v: serde_json::Value = serde_json::from_str(run_json)
        .map_err(|e| raise(py, "ConfigError", format!("RunConfig: not JSON: {e}")))?;
    let mut cfg: RunConfig = parse(py, "RunConfig", &v)?;
    if let Some(note) = cfg.set_layers(hip_layers, knee_layers, layers_given) {
        let text = std::ffi::CString::new(note).unwrap_or_default();
        let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
        PyErr::warn(py, &category, &text, 2)?;
    }
    let run = cfg
        .validate()
        .map_err(|e| raise(py, "ConfigError", format!("invalid configuration: {e}")))?;
    let progress = progress.filter(|p| !p.is_none(py));
    let failure: Mutex<Option<PyErr>> = Mutex::new(None);
    let stop = AtomicBool::new(false);
    let observer = |joint: Joint, m: &EpisodeMetrics| -> ControlFlow<()> {
        if stop.load(Ordering::SeqCst) {
            return ControlFlow::Break(());
        }
        let flow = Python::attach(|py| -> PyResult<bool> {
            // Ctrl-C in Python stops training (KeyboardInterrupt is raised afterwards).
            py.check_signals()?;
            match &progress {
                None => Ok(true),
                Some(cb) => {
                    let d = ser_to_py(py, m)?;
                    let ret = cb.bind(py).call1((joint.name(), d))?;
                    Ok(!ret.is(&*PyBool::new(py, false)))
                }
            }
        });
        progress_flow(flow, &stop, &failure)
    };
    let stages = stages.filter(|p| !p.is_none(py));
    let stage = |e: TrainEvent| {
        let Some(cb) = &stages else { return };
        if stop.load(Ordering::SeqCst) {
            return;
        }
        let (event, value) = match e.step {
            StageStep::Started { work } => ("started", work),
            StageStep::Advanced { by } => ("advanced", Some(by)),
            StageStep::Finished { changed } => ("finished", Some(changed as u64)),
        };
        let answer = Python::attach(|py| {
            cb.bind(py)
                .call1((e.joint.map(Joint::name), e.stage.name(), event, value))
                .map(|_| true)
        });
        // An exception stops training like one of `progress`.
        let _ = progress_flow(answer, &stop, &failure);
    };
    let result = no_panic(py, "train", || {
        Ok(py.detach(|| {
            let demos = Demonstrations::for_run(&run)?;
            let trained = train_pair_observed(&run, &demos, &observer, &stage)?;
            let report = trained.report(&demos, trained.stopped_early);
            Ok::<_, grp_jobs::jobs::JobError>((trained, report))
        }))
    })?;
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let (trained, report) = result.map_err(|e| job_err(py, &e))?;
    let report = report.map_err(|e| grp_err(py, "fit report", &e))?;
    let models = &trained.models;
    let d = PyDict::new(py);
    d.set_item(
        "model",
        Model {
            pair: models.clone(),
        },
    )?;
    d.set_item("report", ser_to_py(py, &report)?)?;
    d.set_item(
        "config",
        serde_json::to_string(&run.config).map_err(|e| raise(py, "GrpError", e.to_string()))?,
    )?;
    Ok(d)
}

/// The switch choice of `[switch_choice]` on a trained pair, on the demonstrations of its own
/// scenario's training set: returns `(model, report)`, the report as in train.json.
#[pyfunction]
#[pyo3(signature = (model, *, angles, fit_tolerance))]
pub fn choose_switches<'py>(
    py: Python<'py>,
    model: &Bound<'py, Model>,
    angles: &Bound<'py, PyAny>,
    fit_tolerance: f64,
) -> PyResult<(Model, Bound<'py, PyAny>)> {
    let choice = SwitchChoice {
        enabled: true,
        angles: arg_count(angles, "switch_choice.angles", 1, MAX_SWITCH_ANGLES as u64)?,
        fit_tolerance,
    };
    choice
        .check()
        .map_err(|e| raise(py, "ConfigError", e.to_string()))?;
    let pair = &model.get().pair;
    let sc = pair.scenario.validate().map_err(|e| sim_err(py, &e))?;
    let result = no_panic(py, "choose_switches", || {
        Ok(py.detach(|| {
            let demos = Demonstrations::generate(&sc, &sc.training_set())?;
            choose_job(&sc, &choice, &demos, pair)
        }))
    })?;
    let (pair, report) = result.map_err(|e| job_err(py, &e))?;
    Ok((Model { pair }, ser_to_py(py, &report)?))
}

/// The closed-loop evaluation of `grp eval`: returns the content of eval.json as a dict.
#[pyfunction]
#[pyo3(signature = (model, *, swings=None, seed=None, disturbance=None, guard=None))]
pub fn evaluate<'py>(
    py: Python<'py>,
    model: &Bound<'py, Model>,
    swings: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    disturbance: Option<&Bound<'py, PyAny>>,
    guard: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let pair = &model.get().pair;
    let guard = crate::model::guard_of(guard)?;
    let sc = crate::model::with_disturbance(py, pair.scenario.clone(), disturbance)?
        .validate()
        .map_err(|e| sim_err(py, &e))?;
    let n = match swings.filter(|v| !v.is_none()) {
        Some(v) => arg_count(v, "swings", 1, 10_000_000)?,
        None => pair.scenario.test_swings,
    };
    let seed = match seed.filter(|v| !v.is_none()) {
        Some(v) => arg_u64(v, "seed")?,
        None => pair.scenario.test_seed,
    };
    let ics = sample_initial_conditions(&sc, n, seed);
    // Streamed, as `grp eval`: only each swing's summary is kept (memory does not grow with
    // the swings' records), and Ctrl-C is seen after each swing, not after the last one.
    let report = no_panic(py, "evaluate", || {
        Ok(py.detach(|| {
            evaluate_streaming(
                &sc,
                &pair.hip,
                &pair.knee,
                &guard,
                &ics,
                false,
                |_, _| Ok::<(), PyErr>(()),
                |_, _, ()| Python::attach(|py| py.check_signals()),
            )
        }))
    })?;
    match report {
        Ok(r) => ser_to_py(py, &r),
        Err(StreamError::Job(e)) => Err(job_err(py, &e)),
        Err(StreamError::Sink(interrupt)) => Err(interrupt),
    }
}

/// How per-swing labels (e.g. a model's arg-max layer along the target's swings) agree with
/// the target controller's phases (1–4, as `Swing.phase`): the `modularity` of `grp reproduce`.
#[pyfunction]
#[pyo3(signature = (labels, phases, *, layers=None, min_steps=10))]
pub fn modularity<'py>(
    py: Python<'py>,
    labels: Vec<Vec<i64>>,
    phases: Vec<Vec<i64>>,
    layers: Option<usize>,
    min_steps: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = |msg: String| raise(py, "ShapeError", msg);
    let as_index = |v: i64, what: &str, hi: usize| {
        usize::try_from(v)
            .ok()
            .filter(|&u| u < hi)
            .ok_or_else(|| shape(format!("{what} {v} is out of range 0..{hi}")))
    };
    let n_labels = match layers {
        Some(m) if m >= 1 => m,
        Some(_) => return Err(shape("layers must be at least 1".into())),
        None => labels
            .iter()
            .flatten()
            .map(|&l| l.max(0) as usize + 1)
            .max()
            .unwrap_or(1),
    };
    let labels = labels
        .iter()
        .map(|s| s.iter().map(|&l| as_index(l, "label", n_labels)).collect())
        .collect::<PyResult<Vec<Vec<usize>>>>()?;
    let phases = phases
        .iter()
        .map(|s| {
            s.iter()
                .map(|&p| as_index(p - 1, "phase - 1", grp_jobs::reproduce::PHASES))
                .collect()
        })
        .collect::<PyResult<Vec<Vec<usize>>>>()?;
    let m = grp_jobs::reproduce::modularity_of(&labels, n_labels, &phases, min_steps)
        .map_err(|e| shape(e.to_string()))?;
    ser_to_py(py, &m)
}

/// What a training observer does with the answer of the Python progress callback: go on on
/// `true` (or any value but `False`); on `False` or an exception (kept in `failure`, the first
/// one only), set `stop` so that every learner stops, and stop this one.
pub(crate) fn progress_flow(
    answer: PyResult<bool>,
    stop: &AtomicBool,
    failure: &Mutex<Option<PyErr>>,
) -> ControlFlow<()> {
    match answer {
        Ok(true) => ControlFlow::Continue(()),
        Ok(false) => {
            stop.store(true, Ordering::SeqCst);
            ControlFlow::Break(())
        }
        Err(e) => {
            if let Ok(mut f) = failure.lock() {
                f.get_or_insert(e);
            }
            stop.store(true, Ordering::SeqCst);
            ControlFlow::Break(())
        }
    }
}
