//! `grp train` and `grp eval` from Python: the same jobs of `grp_cli::jobs`.

use std::ops::ControlFlow;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use grp_cli::config::RunConfig;
use grp_cli::jobs::{Demonstrations, Joint, evaluate as eval_job, train_pair};
use grp_core::EpisodeMetrics;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};
use swingleg_sim::sample_initial_conditions;

use crate::config::parse;
use crate::errors::{arg_count, arg_u64, grp_err, job_err, no_panic, raise, ser_to_py, sim_err};
use crate::model::Model;

/// Trains a run (its config as JSON) as `grp train` does: demonstrations from the training
/// set, then the hip and knee learners in parallel. Returns a dict with `model` (a `Model`),
/// `report` (the content of train.json) and `config` (the resolved run config as JSON).
#[pyfunction]
#[pyo3(signature = (run_json, progress=None))]
pub fn train_run<'py>(
    py: Python<'py>,
    run_json: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let v: serde_json::Value = serde_json::from_str(run_json)
        .map_err(|e| raise(py, "ConfigError", format!("RunConfig: not JSON: {e}")))?;
    let cfg: RunConfig = parse(py, "RunConfig", &v)?;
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
        match flow {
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
    };
    let result = no_panic(py, "train", || {
        Ok(py.detach(|| {
            let sc = &run.scenario;
            let demos = Demonstrations::generate(sc, &sc.training_set())?;
            let trained = train_pair(&run, &demos, &observer)?;
            let report = trained.report(&demos, trained.stopped_early);
            Ok::<_, grp_cli::jobs::JobError>((trained, report))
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

/// The closed-loop evaluation of `grp eval`: returns the content of eval.json as a dict.
#[pyfunction]
#[pyo3(signature = (model, *, swings=None, seed=None))]
pub fn evaluate<'py>(
    py: Python<'py>,
    model: &Bound<'py, Model>,
    swings: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let pair = &model.get().pair;
    let sc = pair.scenario.validate().map_err(|e| sim_err(py, &e))?;
    let n = match swings.filter(|v| !v.is_none()) {
        Some(v) => arg_count(v, "swings", 1, 10_000_000)?,
        None => pair.scenario.test_swings,
    };
    let seed = match seed.filter(|v| !v.is_none()) {
        Some(v) => arg_u64(v, "seed")?,
        None => pair.scenario.test_seed,
    };
    let ics = sample_initial_conditions(&sc, n, seed);
    let evaluation = no_panic(py, "evaluate", || {
        Ok(py.detach(|| eval_job(&sc, &pair.hip, &pair.knee, &ics)))
    })?
    .map_err(|e| job_err(py, &e))?;
    ser_to_py(py, &evaluation.report)
}
