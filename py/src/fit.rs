//! `grp_model.fit`'s native half (grp-fit): the fitted model of anyone's demonstrations, and the
//! stateful `Policy` every learned controller steps through.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use crate::errors::{arg_array, check_finite, grp_err, no_panic, raise, ser_to_py, shape_err};

/// A learned controller stepped one observation at a time (O(1) per step, no replay): call
/// it with an observation, get the action; `reset()` at each episode's start. `layer` is the
/// layer in charge now, `responsibility` the first output's responsibilities at the last step.
#[pyclass(module = "grp_model")]
pub struct Policy {
    pub inner: grp_core::Policy,
}

#[pymethods]
impl Policy {
    /// Starts a new episode: the first layer takes charge again.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The action (shape (J,), float64) for one observation (shape (n,)), as the next step of
    /// the episode since the last `reset()`.
    fn __call__<'py>(
        &mut self,
        py: Python<'py>,
        observation: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.observation_dim();
        let a = arg_array(observation, "observation")?;
        if a.shape.as_slice() != [n] {
            return Err(shape_err(py, "observation", &format!("({n},)"), &a.shape));
        }
        check_finite(py, "observation", &a)?;
        let action = self
            .inner
            .step(&a.data)
            .map_err(|e| grp_err(py, &step_context(&e), &e.source))?;
        Ok(PyArray1::from_slice(py, action))
    }

    /// The layer in charge at the last step (0 after `reset()`).
    #[getter]
    fn layer(&self) -> usize {
        self.inner.layer()
    }

    /// The responsibilities of the first output's layers at the last step, shape (m,).
    #[getter]
    fn responsibility<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.responsibility())
    }

    /// Observation values a step takes.
    #[getter]
    fn observation_dim(&self) -> usize {
        self.inner.observation_dim()
    }

    /// Action values a step gives.
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.models().len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Policy(observation_dim={}, action_dim={}, layer={})",
            self.inner.observation_dim(),
            self.inner.models().len(),
            self.inner.layer()
        )
    }
}

fn step_context(e: &grp_core::StepError) -> String {
    match e.output {
        Some(j) => format!("policy step, output {j}"),
        None => "policy step".into(),
    }
}

fn model_err(py: Python<'_>, what: &str, e: &grp_fit::FitError) -> PyErr {
    raise(py, "ModelFileError", format!("{what}: {e}"))
}

/// A model fitted by `grp_model.fit` (or `grp fit`): one GRP model per action dimension, all
/// switching together, and the map from raw observations to their inputs. Immutable; pickles
/// through its JSON.
#[pyclass(module = "grp_model", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct FitModel {
    pub inner: grp_fit::FitModel,
}

#[pymethods]
impl FitModel {
    /// Reads a model file written by `FitModel.save` or `grp fit` (`ModelFileError` naming the
    /// file and the problem when it is damaged).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<FitModel> {
        let text = grp_jobs::input::read_text(&path, grp_jobs::input::Kind::Model)
            .map_err(|e| crate::errors::input_err(py, "ModelFileError", e))?;
        grp_fit::FitModel::from_json(&text)
            .map(|inner| FitModel { inner })
            .map_err(|e| model_err(py, &format!("invalid model file {}", path.display()), &e))
    }

    /// A model from a model file's text.
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<FitModel> {
        grp_fit::FitModel::from_json(text)
            .map(|inner| FitModel { inner })
            .map_err(|e| model_err(py, "invalid model file", &e))
    }

    /// Writes the model file (atomically).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        grp_jobs::output::write_atomic(&path, self.inner.to_json().as_bytes()).map_err(|e| {
            raise(
                py,
                "GrpError",
                format!("cannot write {}: {e}", path.display()),
            )
        })
    }

    /// The model file's text.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// A fresh stateful `Policy` of this model.
    fn policy(&self, py: Python<'_>) -> PyResult<Policy> {
        self.inner
            .policy()
            .map(|inner| Policy { inner })
            .map_err(|e| model_err(py, "policy", &e))
    }

    /// Actions and layers in charge along one episode of observations (T, n), stepped from its
    /// start as the policy would: `(actions (T, J), layers (T,))`.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        observations: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<usize>>)> {
        let n = self.inner.observation_names.len();
        let j = self.inner.action_names.len();
        let a = arg_array(observations, "observations")?;
        let rows = match a.shape.as_slice() {
            [r, m] if *m == n => *r,
            _ => {
                return Err(shape_err(
                    py,
                    "observations",
                    &format!("(T, {n})"),
                    &a.shape,
                ));
            }
        };
        check_finite(py, "observations", &a)?;
        let mut p = self
            .inner
            .policy()
            .map_err(|e| model_err(py, "policy", &e))?;
        let (mut actions, mut layers) = (Vec::with_capacity(rows * j), Vec::with_capacity(rows));
        for (t, row) in a.data.chunks_exact(n).enumerate() {
            let y = p
                .step(row)
                .map_err(|e| grp_err(py, &format!("observations[{t}]"), &e.source))?;
            actions.extend_from_slice(y);
            layers.push(p.layer());
        }
        let actions = PyArray1::from_vec(py, actions)
            .reshape([rows, j])?
            .into_any();
        Ok((actions, PyArray1::from_vec(py, layers)))
    }

    /// Layers in charge at some point of training.
    #[getter]
    fn live_layers(&self) -> usize {
        self.inner.live_layers()
    }

    /// Layers per output (live or retired).
    #[getter]
    fn layers(&self) -> usize {
        self.inner.outputs[0].layers()
    }

    /// The observation columns' names.
    #[getter]
    fn observation_names(&self) -> Vec<String> {
        self.inner.observation_names.clone()
    }

    /// The action columns' names.
    #[getter]
    fn action_names(&self) -> Vec<String> {
        self.inner.action_names.clone()
    }

    /// The largest action magnitude per output (the policy's limits).
    #[getter]
    fn action_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.action_limits)
    }

    /// The GRP model of each output (a list of `Grp`).
    #[getter]
    fn outputs(&self) -> Vec<crate::model::Grp> {
        self.inner
            .outputs
            .iter()
            .map(|g| crate::model::Grp { inner: g.clone() })
            .collect()
    }

    /// This model with every output's switch detector of layer `k` (1 … layers − 1) moved by
    /// `shift` in its logit (`σ(w b^k + c^k + shift)`: > 0 switches earlier, < 0 later).
    fn with_switch_shift(&self, py: Python<'_>, k: usize, shift: f64) -> PyResult<FitModel> {
        if k == 0 || k >= self.layers() || !shift.is_finite() {
            return Err(raise(
                py,
                "InputError",
                format!(
                    "switch {k} shifted by {shift}: give a layer in 1..{} and a finite shift",
                    self.layers()
                ),
            ));
        }
        let mut inner = self.inner.clone();
        for g in &mut inner.outputs {
            let c = g.rp_bias(k) + shift;
            g.set_rp_bias(k, c)
                .map_err(|e| grp_err(py, "switch shift", &e))?;
        }
        Ok(FitModel { inner })
    }

    /// SHA-256 (hex) of the model's content.
    #[getter]
    fn content_hash(&self) -> String {
        self.inner.content_hash()
    }

    fn __repr__(&self) -> String {
        format!(
            "FitModel(observations={}, actions={}, live_layers={}, hash={})",
            self.inner.observation_names.len(),
            self.inner.action_names.len(),
            self.inner.live_layers(),
            &self.inner.content_hash()[..12]
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py.get_type::<FitModel>().getattr("from_json")?;
        PyTuple::new(
            py,
            [f, PyTuple::new(py, [self.inner.to_json()])?.into_any()],
        )
    }
}

/// One episode's arrays, checked: (observations (T, n), actions (T, J), labels (T,)).
fn episode(
    py: Python<'_>,
    e: usize,
    obs: &Bound<'_, PyAny>,
    act: &Bound<'_, PyAny>,
    labels: Option<&Bound<'_, PyAny>>,
) -> PyResult<grp_fit::Episode> {
    let (on, an) = (
        format!("episode {e} observations"),
        format!("episode {e} actions"),
    );
    let o = arg_array(obs, &on)?;
    let a = arg_array(act, &an)?;
    check_finite(py, &on, &o)?;
    check_finite(py, &an, &a)?;
    let labels = match labels {
        None => None,
        Some(l) if l.is_none() => None,
        Some(l) => {
            let l = arg_array(l, &format!("episode {e} labels"))?;
            if l.data.iter().any(|v| v.fract() != 0.0 || !v.is_finite()) {
                return Err(raise(
                    py,
                    "InputError",
                    format!("episode {e} labels: give integers (the expert's phase per row)"),
                ));
            }
            Some(l.data.iter().map(|&v| v as i64).collect())
        }
    };
    Ok(grp_fit::Episode {
        observations: o.data,
        actions: a.data,
        labels,
    })
}

/// The lists of 2-D arrays the Python wrapper shaped, as checked demonstrations.
fn demos_of(
    py: Python<'_>,
    observations: &Bound<'_, PyList>,
    actions: &Bound<'_, PyList>,
    labels: Option<&Bound<'_, PyList>>,
    observation_names: Vec<String>,
    action_names: Vec<String>,
) -> PyResult<grp_fit::Demos> {
    if observations.len() != actions.len() || labels.is_some_and(|l| l.len() != observations.len())
    {
        return Err(raise(
            py,
            "ShapeError",
            format!(
                "{} observation arrays, {} action arrays and {} label arrays: give one of each \
                 per episode",
                observations.len(),
                actions.len(),
                labels.map_or("no".into(), |l| l.len().to_string())
            ),
        ));
    }
    let mut episodes = Vec::with_capacity(observations.len());
    for (e, (o, a)) in observations.iter().zip(actions.iter()).enumerate() {
        let l = labels.map(|l| l.get_item(e)).transpose()?;
        episodes.push(episode(py, e, &o, &a, l.as_ref())?);
    }
    grp_fit::Demos::new(observation_names, action_names, episodes)
        .map_err(|e| raise(py, "InputError", e.to_string()))
}

/// `_fit_report(model, observations, actions, labels)`: `model`'s report on these
/// demonstrations (grp-fit's `report`), a dict.
#[pyfunction]
#[pyo3(name = "_fit_report", signature = (model, observations, actions, labels=None))]
pub fn fit_report_native<'py>(
    py: Python<'py>,
    model: &FitModel,
    observations: &Bound<'py, PyList>,
    actions: &Bound<'py, PyList>,
    labels: Option<&Bound<'py, PyList>>,
) -> PyResult<Bound<'py, PyAny>> {
    let m = &model.inner;
    let demos = demos_of(
        py,
        observations,
        actions,
        labels,
        m.observation_names.clone(),
        m.action_names.clone(),
    )?;
    let report = grp_fit::report(m, &demos).map_err(|e| raise(py, "InputError", e.to_string()))?;
    ser_to_py(py, &report)
}

/// `_fit(observations, actions, labels, observation_names, action_names, config_json, seed,
/// progress)`: grp-fit's `fit` on lists of 2-D arrays (the Python wrapper shapes them), returning
/// `(FitModel, report dict)`. `progress(done, episodes)` may return False to stop.
#[pyfunction]
#[pyo3(signature = (observations, actions, labels, observation_names, action_names, config_json, seed, progress=None))]
#[allow(clippy::too_many_arguments)]
#[pyo3(name = "_fit")]
pub fn fit_native<'py>(
    py: Python<'py>,
    observations: &Bound<'py, PyList>,
    actions: &Bound<'py, PyList>,
    labels: Option<&Bound<'py, PyList>>,
    observation_names: Vec<String>,
    action_names: Vec<String>,
    config_json: Option<String>,
    seed: u64,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<(FitModel, Bound<'py, PyAny>)> {
    let cfg: grp_fit::FitConfig = match config_json {
        None => grp_fit::FitConfig::default(),
        Some(j) => serde_json::from_str(&j)
            .map_err(|e| raise(py, "ConfigError", format!("FitConfig: {e}")))?,
    };
    let demos = demos_of(
        py,
        observations,
        actions,
        labels,
        observation_names,
        action_names,
    )?;
    let progress = progress.filter(|p| !p.is_none()).map(|p| p.unbind());
    let failure: Mutex<Option<PyErr>> = Mutex::new(None);
    let out = no_panic(py, "fit", || {
        Ok(py.detach(|| {
            grp_fit::fit(&demos, &cfg, seed, &mut |p| {
                crate::errors::callback_flow(&progress, &failure, |py| {
                    PyTuple::new(py, [p.done, p.episodes])
                })
            })
        }))
    })?;
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let fitted = out.map_err(|e| match &e {
        grp_fit::FitError::Learn { source, .. } => grp_err(py, "fit", source),
        grp_fit::FitError::Config(_) => raise(py, "ConfigError", e.to_string()),
        _ => raise(py, "InputError", e.to_string()),
    })?;
    let report = ser_to_py(py, &fitted.report)?;
    report.set_item("stopped_early", fitted.stopped_early)?;
    Ok((
        FitModel {
            inner: fitted.model,
        },
        report,
    ))
}
