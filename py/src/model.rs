//! `Grp` (one grp-core model) and `Model` (the CLI's hip + knee pair, `model.json`).

use std::path::PathBuf;
use std::sync::Mutex;

use grp_core::{GradientRule, GrpConfig, LayerValues, Sequence, gradcheck};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyIndexError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::config::parse;
use crate::errors::{
    Array, arg_array, arg_f64, arg_u64, check_finite, grp_err, no_panic, raise, ser_to_py,
    shape_err,
};

/// Calls `grp_model._config._as_json(obj, kind)`: the JSON of a config object, a dict or
/// `None` (defaults).
pub fn config_json(obj: Option<&Bound<'_, PyAny>>, kind: &str) -> PyResult<Option<String>> {
    match obj {
        None => Ok(None),
        Some(o) if o.is_none() => Ok(None),
        Some(o) => {
            let py = o.py();
            let f = py.import("grp_model._config")?.getattr("_as_json")?;
            Ok(Some(f.call1((o, kind))?.extract::<String>()?))
        }
    }
}

/// The learned controller's guard from a Python argument: None or True the default, False off,
/// a dict its fields (`input_margin`, `hip_torque_limit_nm`, `knee_torque_limit_nm`; missing
/// ones take their defaults).
pub fn guard_of(obj: Option<&Bound<'_, PyAny>>) -> PyResult<grp_jobs::policy::Guard> {
    use grp_jobs::policy::Guard;
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(Guard::default());
    };
    let py = o.py();
    if let Ok(b) = o.cast::<pyo3::types::PyBool>() {
        return Ok(if b.is_true() {
            Guard::default()
        } else {
            Guard::OFF
        });
    }
    let json: String = py
        .import("json")?
        .call_method1("dumps", (o,))
        .map_err(|_| {
            crate::errors::raise(
                py,
                "ConfigError",
                "`guard` must be None, True, False or a dict of input_margin, hip_torque_limit_nm, knee_torque_limit_nm",
            )
        })?
        .extract()?;
    let g: Guard = serde_json::from_str(&json)
        .map_err(|e| crate::errors::raise(py, "ConfigError", format!("guard: {e}")))?;
    g.validate()
        .map_err(|e| crate::errors::raise(py, "ConfigError", e))?;
    Ok(g)
}

/// A scenario config with the disturbance argument (a `DisturbanceConfig` or a dict of its
/// fields) in place of its own, when one is given.
pub fn with_disturbance(
    py: Python<'_>,
    mut cfg: swingleg_sim::ScenarioConfig,
    disturbance: Option<&Bound<'_, PyAny>>,
) -> PyResult<swingleg_sim::ScenarioConfig> {
    if let Some(j) = config_json(disturbance, "disturbance")? {
        cfg.disturbance = serde_json::from_str(&j)
            .map_err(|e| crate::errors::raise(py, "ConfigError", format!("disturbance: {e}")))?;
    }
    Ok(cfg)
}

/// A Python config object of class `class` (in `grp_model._config`) from its JSON.
pub fn config_object<'py>(py: Python<'py>, class: &str, json: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("grp_model._config")?
        .getattr(class)?
        .call_method1("from_json", (json,))
}

/// A model file's text, through the CLI's size cap (`grp_jobs::input::MAX_MODEL_FILE_BYTES`):
/// `OSError` if it cannot be read, `ModelFileError` if it is too large or not text.
pub fn read_text(py: Python<'_>, path: &std::path::Path) -> PyResult<String> {
    grp_jobs::input::read_text(path, grp_jobs::input::Kind::Model)
        .map_err(|e| crate::errors::input_err(py, "ModelFileError", e))
}

pub fn write_text(py: Python<'_>, path: &std::path::Path, text: &str) -> PyResult<()> {
    grp_jobs::output::write_atomic(path, text.as_bytes()).map_err(|e| {
        raise(
            py,
            "GrpError",
            format!("cannot write {}: {e}", path.display()),
        )
    })
}

/// Rows of a 1-D (n,) or 2-D (N, n) input: (rows, flat data, was_batch).
pub fn rows_of(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    n: usize,
) -> PyResult<(usize, Vec<f64>, bool)> {
    let a: Array = arg_array(x, "x")?;
    let expected = format!("({n},) or (N, {n})");
    let (rows, batch) = match a.shape.as_slice() {
        [m] if *m == n => (1, false),
        [r, m] if *m == n => (*r, true),
        _ => return Err(shape_err(py, "x", &expected, &a.shape)),
    };
    check_finite(py, "x", &a)?;
    Ok((rows, a.data, batch))
}

/// One GRP model (grp-core): m layers of generator + responsibility predictor over n inputs.
///
/// Immutable. Build a fresh one with `Grp(config, seed=...)`, train one with `Grp.train`, or
/// read a model file with `Grp.load` / `Grp.from_json` (the grp-core JSON format, which is also
/// the `hip` and `knee` parts of the CLI's model.json). Pickles through its JSON.
#[pyclass(module = "grp_model", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Grp {
    pub inner: grp_core::Grp,
}

#[pymethods]
impl Grp {
    /// A fresh, untrained model: weights drawn from N(0, init_std²) with `seed`.
    #[new]
    #[pyo3(signature = (config=None, *, seed=None))]
    fn new(
        py: Python<'_>,
        config: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let seed = seed_or_zero(seed)?;
        let cfg = grp_config(py, config)?;
        let valid = cfg.validate().map_err(|e| grp_err(py, "GrpConfig", &e))?;
        Ok(Grp {
            inner: grp_core::Grp::new(&valid, seed),
        })
    }

    /// Trains a fresh model on demonstration sequences, online, as grp-core's `train`.
    ///
    /// `inputs`: a list of arrays of shape (T_i, n) (physical units, e.g. the 8 features of
    /// each step of a swing); `targets`: a list of arrays of shape (T_i,) (e.g. a joint's torque
    /// in N·m). A single (T, n) array and (T,) array are one sequence. `progress(metrics)` is
    /// called after every episode with that episode's metrics (a dict); returning `False`
    /// stops training early. Returns `(model, history)`, history being one metrics dict per
    /// episode. Deterministic for a seed. Raises `TrainingError` when the learner diverges.
    #[staticmethod]
    #[pyo3(signature = (inputs, targets, *, config=None, seed=None, progress=None))]
    fn train<'py>(
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
        targets: &Bound<'py, PyAny>,
        config: Option<&Bound<'py, PyAny>>,
        seed: Option<&Bound<'py, PyAny>>,
        progress: Option<Bound<'py, PyAny>>,
    ) -> PyResult<(Grp, Bound<'py, PyList>)> {
        let seed = seed_or_zero(seed)?;
        let cfg = grp_config(py, config)?;
        let valid = cfg.validate().map_err(|e| grp_err(py, "GrpConfig", &e))?;
        let data = sequences(py, inputs, targets, valid.inputs)?;
        let progress = progress.filter(|p| !p.is_none()).map(|p| p.unbind());
        let failure: Mutex<Option<PyErr>> = Mutex::new(None);
        let out = no_panic(py, "Grp.train", || {
            let r = py.detach(|| {
                grp_core::train(&valid, &data, seed, &mut |m| {
                    crate::errors::callback_flow(&progress, &failure, |py| {
                        PyTuple::new(py, [ser_to_py(py, m)?])
                    })
                })
            });
            Ok(r)
        })?;
        if let Some(e) = failure.into_inner().ok().flatten() {
            return Err(e);
        }
        let out = out.map_err(|e| grp_err(py, "training", &e))?;
        let history = out
            .history
            .iter()
            .map(|m| ser_to_py(py, m))
            .collect::<PyResult<Vec<_>>>()?;
        Ok((Grp { inner: out.model }, PyList::new(py, history)?))
    }

    /// Reads a grp-core model file (JSON). Raises `ModelFileError` if it is damaged.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Grp> {
        let text = read_text(py, &path)?;
        grp_core::Grp::from_json(&text)
            .map(|inner| Grp { inner })
            .map_err(|e| grp_err(py, &format!("{}", path.display()), &e))
    }

    /// A model from the text of a grp-core model file. Raises `ModelFileError` if damaged.
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<Grp> {
        grp_core::Grp::from_json(text)
            .map(|inner| Grp { inner })
            .map_err(|e| grp_err(py, "", &e))
    }

    /// Writes the model file (atomically: a temporary file, then a rename).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        write_text(py, &path, &self.inner.to_json())
    }

    /// The model file's text (pretty JSON with a content hash; the format of grp-core).
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// The output Σ_k G^k π^k (physical units, e.g. N·m) for inputs x of shape (n,) (returns a
    /// float) or (N, n) (returns an array of shape (N,)). The rows of one call are one swing in
    /// time order from its start: a model with latched responsibilities carries the layer in
    /// charge from row to row, and each call starts a new swing.
    fn predict<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.inner.inputs();
        let (rows, data, batch) = rows_of(py, x, n)?;
        let model = &self.inner;
        let out = py.detach(|| {
            let mut v = LayerValues::for_model(model);
            let mut y = Vec::with_capacity(rows);
            for (i, row) in data.chunks_exact(n).enumerate() {
                model.forward(row, &mut v).map_err(|e| Box::new((i, e)))?;
                y.push(v.total);
            }
            Ok::<_, Box<(usize, grp_core::GrpError)>>(y)
        });
        let y = out.map_err(|b| grp_err(py, &format!("x[{}]", b.0), &b.1))?;
        if batch {
            Ok(PyArray1::from_vec(py, y).into_any())
        } else {
            Ok(y[0].into_pyobject(py)?.into_any())
        }
    }

    /// Per-layer values for inputs x of shape (n,) or (N, n): a dict with `generator` (G^k,
    /// physical units), `rp_activation` (b^k), `responsibility` (π^k, as it weights the output),
    /// each of shape (m,) or (N, m), and `total` (Σ G^k π^k; a float or shape (N,)). The rows
    /// of one call are one swing in time order from its start, as in `predict`.
    fn predict_layers<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (n, m) = (self.inner.inputs(), self.inner.layers());
        let (rows, data, batch) = rows_of(py, x, n)?;
        let model = &self.inner;
        let out = py.detach(|| {
            let mut v = LayerValues::for_model(model);
            let (mut g, mut b, mut p, mut t) = (
                Vec::with_capacity(rows * m),
                Vec::with_capacity(rows * m),
                Vec::with_capacity(rows * m),
                Vec::with_capacity(rows),
            );
            for (i, row) in data.chunks_exact(n).enumerate() {
                model.forward(row, &mut v).map_err(|e| Box::new((i, e)))?;
                g.extend_from_slice(&v.generator);
                b.extend_from_slice(&v.rp_activation);
                p.extend_from_slice(&v.responsibility);
                t.push(v.total);
            }
            Ok::<_, Box<(usize, grp_core::GrpError)>>((g, b, p, t))
        });
        let (g, b, p, t) = out.map_err(|b| grp_err(py, &format!("x[{}]", b.0), &b.1))?;
        let d = PyDict::new(py);
        for (name, v) in [
            ("generator", g),
            ("rp_activation", b),
            ("responsibility", p),
        ] {
            let a = PyArray1::from_vec(py, v);
            if batch {
                d.set_item(name, a.reshape([rows, m])?)?;
            } else {
                d.set_item(name, a)?;
            }
        }
        if batch {
            d.set_item("total", PyArray1::from_vec(py, t))?;
        } else {
            d.set_item("total", t[0])?;
        }
        Ok(d)
    }

    /// How well the model fits sequences (no learning): a dict with `samples`, `rmse`,
    /// `rmse_reference`, `rmse_generator` (per layer), `mean_responsibility`,
    /// `mean_reference_responsibility` (grp-core's `fit_report`; physical units).
    fn fit_report<'py>(
        &self,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
        targets: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let data = sequences(py, inputs, targets, self.inner.inputs())?;
        let model = &self.inner;
        let r = py
            .detach(|| grp_core::fit_report(model, &data))
            .map_err(|e| grp_err(py, "fit_report", &e))?;
        ser_to_py(py, &r)
    }

    /// Generator weights W^k of layer k, shape (n, n), acting on normalised inputs.
    fn generator_weights<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyAny>> {
        self.weights(py, k, false)
    }

    /// Responsibility-predictor weights R^k of layer k, shape (n, n).
    fn rp_weights<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyAny>> {
        self.weights(py, k, true)
    }

    /// The intercept c^k of layer k's switch detector `σ(w b^k + c^k)` (latched rule; 0 under
    /// the other rules).
    fn rp_bias(&self, k: usize) -> PyResult<f64> {
        self.layer_index(k)?;
        Ok(self.inner.rp_bias(k))
    }

    /// A copy of the model with layer k's responsibility predictor replaced: weights R^k,
    /// shape (n, n), over the normalised inputs (see `input_scale`), and intercept c^k. For
    /// what-if analyses of the switches, e.g. a hand-written switch rule: under the latched
    /// rule, layer k takes over from layer k − 1 at the first step where `σ(w b^k + c^k) > 0.5`.
    /// A diagonal R^k makes b^k linear in the inputs: `b^k = Σ_i R^k_ii x_i / input_scale_i`.
    /// Only the latched rule has intercepts: under the others `rp_bias` must be 0.
    fn with_detector(
        &self,
        py: Python<'_>,
        k: usize,
        rp_weights: &Bound<'_, PyAny>,
        rp_bias: f64,
    ) -> PyResult<Grp> {
        self.layer_index(k)?;
        let n = self.inner.inputs();
        let a = arg_array(rp_weights, "rp_weights")?;
        if a.shape != [n, n] {
            return Err(shape_err(
                py,
                "rp_weights",
                &format!("({n}, {n})"),
                &a.shape,
            ));
        }
        check_finite(py, "rp_weights", &a)?;
        let mut inner = self.inner.clone();
        inner
            .set_rp_weights(k, &a.data)
            .and_then(|()| inner.set_rp_bias(k, rp_bias))
            .map_err(|e| grp_err(py, "with_detector", &e))?;
        Ok(Grp { inner })
    }

    /// Number of layers m.
    #[getter]
    fn layers(&self) -> usize {
        self.inner.layers()
    }

    /// Layers the latched rule can reach (the others were retired by layer merging,
    /// `merge_tolerance`); `layers` when none was.
    #[getter]
    fn live_layers(&self) -> usize {
        self.inner.live_layers()
    }

    /// Input width n.
    #[getter]
    fn inputs(&self) -> usize {
        self.inner.inputs()
    }

    /// The configuration the model was built and trained with (a `GrpConfig`).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let json = serde_json::to_string(self.inner.config())
            .map_err(|e| raise(py, "GrpError", e.to_string()))?;
        config_object(py, "GrpConfig", &json)
    }

    /// Current γ of the reference responsibility.
    #[getter]
    fn gamma(&self) -> f64 {
        self.inner.gamma()
    }

    /// Episodes trained so far.
    #[getter]
    fn episodes_trained(&self) -> usize {
        self.inner.episodes_trained()
    }

    /// Per-input scales (inputs are divided by them before the units), shape (n,).
    #[getter]
    fn input_scale<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.input_scale())
    }

    /// Target scale (the units' outputs are multiplied by it), physical units (N·m).
    #[getter]
    fn target_scale(&self) -> f64 {
        self.inner.target_scale()
    }

    /// SHA-256 (hex) of the model content, as stored in the model file.
    #[getter]
    fn content_hash(&self) -> String {
        self.inner.content_hash()
    }

    fn __repr__(&self) -> String {
        format!(
            "Grp(layers={}, inputs={}, episodes_trained={}, hash={})",
            self.inner.layers(),
            self.inner.inputs(),
            self.inner.episodes_trained(),
            &self.inner.content_hash()[..12]
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py.get_type::<Grp>().getattr("from_json")?;
        PyTuple::new(
            py,
            [f, PyTuple::new(py, [self.inner.to_json()])?.into_any()],
        )
    }
}

impl Grp {
    /// Refuses a layer index the model does not have (`IndexError`).
    fn layer_index(&self, k: usize) -> PyResult<()> {
        let m = self.inner.layers();
        if k >= m {
            return Err(PyIndexError::new_err(format!(
                "layer {k} out of range: the model has {m} layers (0..{m})"
            )));
        }
        Ok(())
    }

    fn weights<'py>(&self, py: Python<'py>, k: usize, rp: bool) -> PyResult<Bound<'py, PyAny>> {
        self.layer_index(k)?;
        let n = self.inner.inputs();
        let w = if rp {
            self.inner.rp_weights(k)
        } else {
            self.inner.generator_weights(k)
        };
        Ok(PyArray1::from_vec(py, w).reshape([n, n])?.into_any())
    }
}

/// A seed argument; None (or absent) is 0.
fn seed_or_zero(seed: Option<&Bound<'_, PyAny>>) -> PyResult<u64> {
    match seed.filter(|s| !s.is_none()) {
        None => Ok(0),
        Some(s) => arg_u64(s, "seed"),
    }
}

fn as_list<'py>(o: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let np = o.py().import("numpy")?;
    if o.is_instance(&np.getattr("ndarray")?)? {
        return Ok(vec![o.clone()]);
    }
    let items: Vec<Bound<'py, PyAny>> = o
        .try_iter()
        .map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "`{name}` must be a list of arrays (one per sequence)"
            ))
        })?
        .collect::<PyResult<_>>()?;
    Ok(items)
}

fn grp_config(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<GrpConfig> {
    match config_json(config, "grp")? {
        None => Ok(GrpConfig::default()),
        Some(j) => {
            let v: serde_json::Value = serde_json::from_str(&j)
                .map_err(|e| raise(py, "ConfigError", format!("GrpConfig: {e}")))?;
            parse(py, "GrpConfig", &v)
        }
    }
}

/// Training sequences from a list of (T_i, n) input arrays and (T_i,) target arrays.
fn sequences(
    py: Python<'_>,
    inputs: &Bound<'_, PyAny>,
    targets: &Bound<'_, PyAny>,
    n: usize,
) -> PyResult<Vec<Sequence>> {
    let xs = as_list(inputs, "inputs")?;
    let ts = as_list(targets, "targets")?;
    if xs.len() != ts.len() {
        return Err(raise(
            py,
            "ShapeError",
            format!(
                "`inputs` has {} sequences but `targets` has {}: give one target array per input array",
                xs.len(),
                ts.len()
            ),
        ));
    }
    if xs.is_empty() {
        return Err(raise(py, "InputError", "no sequences given"));
    }
    let mut out = Vec::with_capacity(xs.len());
    for (i, (x, t)) in xs.iter().zip(&ts).enumerate() {
        let (xn, tn) = (format!("inputs[{i}]"), format!("targets[{i}]"));
        let xa = arg_array(x, &xn)?;
        let rows = match xa.shape.as_slice() {
            [r, m] if *m == n && *r > 0 => *r,
            _ => {
                return Err(shape_err(
                    py,
                    &xn,
                    &format!("(T, {n}) with T >= 1"),
                    &xa.shape,
                ));
            }
        };
        let ta = arg_array(t, &tn)?;
        if ta.shape.as_slice() != [rows] {
            return Err(shape_err(py, &tn, &format!("({rows},)"), &ta.shape));
        }
        check_finite(py, &xn, &xa)?;
        check_finite(py, &tn, &ta)?;
        out.push(Sequence {
            inputs: xa.data,
            targets: ta.data,
        });
    }
    Ok(out)
}

/// Compares the analytic gradients of the losses (with `rule`) against central finite
/// differences for one sample (grp-core's `gradcheck::try_check`).
#[pyfunction]
#[pyo3(signature = (model, x, target, *, rule="exact", h=None))]
pub fn gradient_check<'py>(
    py: Python<'py>,
    model: &Bound<'py, Grp>,
    x: &Bound<'py, PyAny>,
    target: &Bound<'py, PyAny>,
    rule: &str,
    h: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let g = &model.get().inner;
    let (m, n) = (g.layers(), g.inputs());
    let xa = arg_array(x, "x")?;
    if xa.shape.as_slice() != [n] {
        return Err(shape_err(py, "x", &format!("({n},)"), &xa.shape));
    }
    check_finite(py, "x", &xa)?;
    let target = arg_f64(target, "target")?;
    let h = match h {
        None => 1e-3,
        Some(h) => arg_f64(h, "h")?,
    };
    let rule = match rule {
        "exact" => GradientRule::Exact,
        "paper" => GradientRule::Paper,
        other => {
            return Err(raise(
                py,
                "ConfigError",
                format!("`rule` must be \"exact\" or \"paper\", got {other:?}"),
            ));
        }
    };
    let r = py
        .detach(|| gradcheck::try_check(g, &xa.data, target, rule, h))
        .map_err(|e| grp_err(py, "gradient_check", &e))?;
    let d = PyDict::new(py);
    d.set_item("generator_max_rel_error", r.generator_max_rel_error)?;
    d.set_item("rp_max_rel_error", r.rp_max_rel_error)?;
    d.set_item("max_rel_error", r.max_rel_error)?;
    d.set_item("max_abs_error", r.max_abs_error)?;
    d.set_item("checked", r.checked)?;
    for (name, grads) in [("analytic", &r.analytic), ("numeric", &r.numeric)] {
        let gd = PyDict::new(py);
        gd.set_item(
            "generator",
            PyArray1::from_slice(py, &grads.generator).reshape([m, n, n])?,
        )?;
        gd.set_item(
            "rp",
            PyArray1::from_slice(py, &grads.rp).reshape([m, n, n])?,
        )?;
        d.set_item(name, gd)?;
    }
    Ok(d)
}
