//! The swing-leg pair of `model.json` (`Model`): two models of the 8 features and the scenario.

use std::path::PathBuf;

use grp_jobs::model_file::ModelPair;
use grp_jobs::policy::LearnedController;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use swingleg_sim::N_FEATURES;

use crate::config::scenario_of;
use crate::errors::{grp_err, raise};
use crate::model::{Grp, config_json, config_object, guard_of, read_text, rows_of, write_text};

/// A trained hip model and knee model with the scenario they were trained in: the CLI's
/// `model.json`. Use it as `simulate(controller=...)` or `evaluate(model)`. Immutable; pickles
/// through its JSON.
#[pyclass(module = "grp_model", frozen)]
#[derive(Clone)]
pub struct Model {
    pub pair: ModelPair,
}

#[pymethods]
impl Model {
    /// A pair from two models taking the 8 swing-leg features (`scenario`: the
    /// `ScenarioConfig` they drive, default the benchmark's).
    #[new]
    #[pyo3(signature = (hip, knee, *, scenario=None))]
    fn new(
        py: Python<'_>,
        hip: &Bound<'_, Grp>,
        knee: &Bound<'_, Grp>,
        scenario: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let json = config_json(scenario, "scenario")?;
        let scenario = scenario_of(py, json.as_deref())?;
        for (name, g) in [("hip", hip), ("knee", knee)] {
            let n = g.get().inner.inputs();
            if n != N_FEATURES {
                return Err(raise(
                    py,
                    "ShapeError",
                    format!(
                        "`{name}` model takes {n} inputs; a swing-leg controller takes the {N_FEATURES} features"
                    ),
                ));
            }
        }
        Ok(Model {
            pair: ModelPair {
                scenario,
                hip: hip.get().inner.clone(),
                knee: knee.get().inner.clone(),
            },
        })
    }

    /// Reads a model.json written by `grp train` (or `Model.save`). Raises `ModelFileError`
    /// (naming the file and what is wrong) if it is damaged.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Model> {
        let text = read_text(py, &path)?;
        ModelPair::from_json(&text)
            .map(|pair| Model { pair })
            .map_err(|e| {
                raise(
                    py,
                    "ModelFileError",
                    format!("invalid model file {}: {e}", path.display()),
                )
            })
    }

    /// A pair from the text of a model.json.
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<Model> {
        ModelPair::from_json(text)
            .map(|pair| Model { pair })
            .map_err(|e| raise(py, "ModelFileError", format!("invalid model file: {e}")))
    }

    /// Writes model.json (atomically), byte for byte as `grp train` does.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        write_text(py, &path, &self.pair.to_json())
    }

    /// The text of model.json.
    fn to_json(&self) -> String {
        self.pair.to_json()
    }

    /// Torques for features x of shape (8,) or (N, 8): shape (2,) or (N, 2), [τ_h, τ_k] in N·m,
    /// as the pair commands them in closed loop (within `guard`, as in `simulate`). The rows of
    /// one call are one swing in time order from its start.
    #[pyo3(signature = (x, *, guard=None))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        guard: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let guard = guard_of(guard)?;
        let (rows, data, batch) = rows_of(py, x, N_FEATURES)?;
        let pair = &self.pair;
        let out = py.detach(|| {
            let mut ctrl = LearnedController::guarded(&pair.hip, &pair.knee, guard);
            let mut y = Vec::with_capacity(2 * rows);
            for (i, row) in data.chunks_exact(N_FEATURES).enumerate() {
                let t = ctrl.step(row).map_err(|b| Box::new((i, b.0, b.1)))?;
                y.push(t.hip_nm);
                y.push(t.knee_nm);
            }
            Ok::<_, Box<(usize, &str, grp_core::GrpError)>>(y)
        });
        let y = out.map_err(|b| grp_err(py, &format!("x[{}], {} model", b.0, b.1), &b.2))?;
        let a = PyArray1::from_vec(py, y);
        if batch {
            Ok(a.reshape([rows, 2])?.into_any())
        } else {
            Ok(a.into_any())
        }
    }

    /// A stateful `Policy` of the pair within `guard` (as `predict`): called with one step's 8
    /// features, it gives (τ_h, τ_k); stepped along a swing it commands what
    /// `simulate(controller=model)` does, bit for bit.
    #[pyo3(signature = (*, guard=None))]
    fn policy(&self, guard: Option<&Bound<'_, PyAny>>) -> PyResult<crate::fit::Policy> {
        let guard = guard_of(guard)?;
        Ok(crate::fit::Policy {
            inner: grp_jobs::policy::pair_policy(&self.pair.hip, &self.pair.knee, guard),
        })
    }

    /// The hip model (a `Grp`).
    #[getter]
    fn hip(&self) -> Grp {
        Grp {
            inner: self.pair.hip.clone(),
        }
    }

    /// The knee model (a `Grp`).
    #[getter]
    fn knee(&self) -> Grp {
        Grp {
            inner: self.pair.knee.clone(),
        }
    }

    /// The scenario the models were trained in (a `ScenarioConfig`).
    #[getter]
    fn scenario<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let json = serde_json::to_string(&self.pair.scenario)
            .map_err(|e| raise(py, "GrpError", e.to_string()))?;
        config_object(py, "ScenarioConfig", &json)
    }

    /// SHA-256 (hex) identifying the pair (as stored in model.json).
    #[getter]
    fn content_hash(&self) -> String {
        self.pair.content_hash()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Model>()
            .map(|o| o.get().pair.to_json() == self.pair.to_json())
            .unwrap_or(false)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(hip_layers={}, knee_layers={}, hash={})",
            self.pair.hip.layers(),
            self.pair.knee.layers(),
            &self.pair.content_hash()[..12]
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py.get_type::<Model>().getattr("from_json")?;
        PyTuple::new(py, [f, PyTuple::new(py, [self.pair.to_json()])?.into_any()])
    }
}
