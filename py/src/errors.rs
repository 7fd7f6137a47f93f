//! Errors and argument checks shared by the bindings.
//!
//! The exception classes live in `grp_model/_errors.py` (so that e.g. `ShapeError` can be both a
//! `GrpError` and a `ValueError`); [`raise`] looks them up by name. Every Rust error type of the
//! crates maps to one class here, and every argument coming from Python is checked before it
//! reaches a crate, so that no input can end in a Rust panic.

use grp_core::GrpError;
use grp_jobs::jobs::JobError;
use grp_jobs::mcaplog::{Damage, LogError};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyString, PyType};
use serde_json::Value;
use swingleg_sim::SimError;

/// An exception of class `class` (a name from `grp_model._errors`) with message `msg`.
pub fn raise(py: Python<'_>, class: &str, msg: impl Into<String>) -> PyErr {
    let msg = msg.into();
    let ty = py
        .import("grp_model._errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from));
    match ty {
        Ok(ty) => PyErr::from_type(ty, msg),
        Err(_) => PyRuntimeError::new_err(format!("{class}: {msg}")),
    }
}

/// The class of a `grp-core` error.
pub fn grp_class(e: &GrpError) -> &'static str {
    match e {
        GrpError::InvalidConfig { .. } => "ConfigError",
        GrpError::InvalidData { .. } => "InputError",
        GrpError::ShapeMismatch { .. } => "ShapeError",
        GrpError::Overflow {
            episode: Some(_), ..
        }
        | GrpError::NonFinite {
            episode: Some(_), ..
        } => "TrainingError",
        GrpError::Overflow { .. } | GrpError::NonFinite { .. } => "NonFiniteError",
        GrpError::ModelFile { .. }
        | GrpError::UnsupportedVersion { .. }
        | GrpError::HashMismatch { .. } => "ModelFileError",
        _ => "GrpError",
    }
}

/// A `grp-core` error as a Python exception, its message prefixed by `context` (if not empty).
pub fn grp_err(py: Python<'_>, context: &str, e: &GrpError) -> PyErr {
    let msg = if context.is_empty() {
        e.to_string()
    } else {
        format!("{context}: {e}")
    };
    raise(py, grp_class(e), msg)
}

/// The class of a simulator error.
pub fn sim_class(e: &SimError) -> &'static str {
    match e {
        SimError::InvalidParameter { .. }
        | SimError::InvalidRange { .. }
        | SimError::InvalidSeed { .. }
        | SimError::InvalidInitialCondition { .. }
        | SimError::TargetOutOfRange { .. } => "ConfigError",
        SimError::NonFiniteInitialState { .. } | SimError::NonFiniteTorque { .. } => {
            "NonFiniteError"
        }
        SimError::Controller { .. } => "SimulationError",
    }
}

/// A simulator error as a Python exception.
pub fn sim_err(py: Python<'_>, e: &SimError) -> PyErr {
    raise(py, sim_class(e), e.to_string())
}

/// An error of [`swingleg_sim::InitialCondition::new`] as `ConfigError`, naming the Python
/// argument (`hip_velocity`); `context` ends the message (` (leg 3)` or nothing).
pub fn initial_err(py: Python<'_>, e: &SimError, context: &str) -> PyErr {
    match e {
        SimError::InvalidInitialCondition {
            field,
            value,
            reason,
        } => {
            let arg = match field {
                swingleg_sim::InitialField::AlphaTgtDeg => "alpha_tgt_deg",
                swingleg_sim::InitialField::HipVelocity => "hip_velocity",
                swingleg_sim::InitialField::KneeVelocity => "knee_velocity",
            };
            raise(
                py,
                "ConfigError",
                format!("`{arg}` {reason}, got {value}{context}"),
            )
        }
        other => sim_err(py, other),
    }
}

/// A job error (demonstrations, training, evaluation) as a Python exception.
pub fn job_err(py: Python<'_>, e: &JobError) -> PyErr {
    match e {
        JobError::Sim { source, .. } => raise(py, sim_class(source), e.to_string()),
        JobError::Learn { source, .. } | JobError::Model { source, .. } => {
            raise(py, grp_class(source), e.to_string())
        }
        JobError::Demonstrations { .. } => raise(py, "SimulationError", e.to_string()),
        JobError::SwitchChoice(_) => raise(py, "ConfigError", e.to_string()),
        JobError::Interrupted => raise(py, "GrpError", e.to_string()),
    }
}

/// An MCAP reading error as `McapError`, with its `kind` attribute set.
pub fn log_err(py: Python<'_>, e: &LogError) -> PyErr {
    mcap_err(py, e.damage(), e.to_string())
}

/// `McapError(msg)` with `kind` = the damage's name (`"truncated"`, `"crc"`, ...) or `None`.
pub fn mcap_err(py: Python<'_>, damage: Option<Damage>, msg: String) -> PyErr {
    let err = raise(py, "McapError", msg);
    let kind = damage.map(|d| match d {
        Damage::Empty => "empty",
        Damage::NotMcap => "not_mcap",
        Damage::Truncated => "truncated",
        Damage::Crc => "crc",
        Damage::Corrupt => "corrupt",
        Damage::Index => "index",
        Damage::Content => "content",
    });
    let _ = err.value(py).setattr("kind", kind);
    err
}

/// Runs `f`, turning a Rust panic (a bug: inputs are validated first) into a `GrpError`
/// instead of letting pyo3 raise `PanicException`.
pub fn no_panic<T>(py: Python<'_>, what: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(raise(
                py,
                "GrpError",
                format!("internal error in {what} (please report this bug): {msg}"),
            ))
        }
    }
}

fn repr(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "<object>".into())
}

/// An integer argument in [0, 2⁶⁴) (a seed). Bools and floats are refused.
pub fn arg_u64(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    let py = obj.py();
    if obj.is_instance_of::<PyBool>() {
        return Err(raise(
            py,
            "ConfigError",
            format!("`{name}` must be an integer, got a bool ({})", repr(obj)),
        ));
    }
    obj.extract::<u64>().map_err(|_| {
        raise(
            py,
            "ConfigError",
            format!(
                "`{name}` must be an integer in [0, 2**64), got {}",
                repr(obj)
            ),
        )
    })
}

/// A count argument ≥ `min` (and at most `max`).
pub fn arg_count(obj: &Bound<'_, PyAny>, name: &str, min: u64, max: u64) -> PyResult<usize> {
    let py = obj.py();
    let bad = || {
        raise(
            py,
            "ConfigError",
            format!(
                "`{name}` must be an integer in [{min}, {max}], got {}",
                repr(obj)
            ),
        )
    };
    if obj.is_instance_of::<PyBool>() {
        return Err(bad());
    }
    let v = obj.extract::<i128>().map_err(|_| bad())?;
    if v < i128::from(min) || v > i128::from(max) {
        return Err(bad());
    }
    usize::try_from(v).map_err(|_| bad())
}

/// A finite float argument (ints are accepted, bools and NaN are not).
pub fn arg_f64(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let py = obj.py();
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "`{name}` must be a number, got {}",
            repr(obj)
        )));
    }
    let v = obj.extract::<f64>().map_err(|_| {
        PyTypeError::new_err(format!("`{name}` must be a number, got {}", repr(obj)))
    })?;
    if !v.is_finite() {
        return Err(raise(
            py,
            "NonFiniteError",
            format!("`{name}` must be finite, got {v}"),
        ));
    }
    Ok(v)
}

/// A shape as Python prints it: `()`, `(3,)`, `(3, 8)`.
pub fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A float array copied out of anything `numpy.asarray(obj, dtype=float64)` accepts:
/// its shape and its values in row-major order.
pub struct Array {
    /// The shape.
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: Vec<f64>,
}

/// Converts `obj` with `numpy.asarray(obj, dtype=float64)`; a `TypeError` names `name` if it
/// is not numeric.
pub fn arg_array(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Array> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    let arr = np
        .call_method("asarray", (obj,), Some(&kwargs))
        .map_err(|e| {
            PyTypeError::new_err(format!(
                "`{name}` must be a numeric array (or nested sequence of numbers): {e}"
            ))
        })?;
    let arr = arr.cast_into::<PyArrayDyn<f64>>().map_err(PyErr::from)?;
    let ro = arr.readonly();
    let view = ro.as_array();
    Ok(Array {
        shape: ro.shape().to_vec(),
        data: view.iter().copied().collect(),
    })
}

/// Refuses non-finite entries, naming the first one by its index.
pub fn check_finite(py: Python<'_>, name: &str, a: &Array) -> PyResult<()> {
    if let Some(i) = a.data.iter().position(|v| !v.is_finite()) {
        let mut idx = Vec::with_capacity(a.shape.len());
        let mut rest = i;
        for d in a.shape.iter().rev() {
            idx.push(rest % d.max(&1));
            rest /= d.max(&1);
        }
        idx.reverse();
        let idx: Vec<String> = idx.iter().map(|v| v.to_string()).collect();
        return Err(raise(
            py,
            "NonFiniteError",
            format!(
                "`{name}`[{}] = {} is not finite; give finite values",
                idx.join(", "),
                a.data[i]
            ),
        ));
    }
    Ok(())
}

/// A `ShapeError` saying what was expected and what was given.
pub fn shape_err(py: Python<'_>, name: &str, expected: &str, got: &[usize]) -> PyErr {
    raise(
        py,
        "ShapeError",
        format!(
            "`{name}`: expected shape {expected}, got shape {}",
            fmt_shape(got)
        ),
    )
}

/// A JSON value as the equivalent Python object (dicts, lists, floats, ints, str, None).
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Any serialisable value as a Python object (through its JSON form).
pub fn ser_to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v)
        .map_err(|e| raise(py, "GrpError", format!("cannot convert to Python: {e}")))?;
    to_py(py, &value)
}

/// An input file that could not be read (`OSError`, as Python's own `open` would raise:
/// `FileNotFoundError` for a missing file, with `errno`, `strerror` and `filename` set) or
/// that is past its size cap or not text (`class`, e.g. `ModelFileError`).
pub fn input_err(py: Python<'_>, class: &str, e: grp_jobs::input::InputError) -> PyErr {
    match e {
        grp_jobs::input::InputError::Io { source, path, .. } => os_error(py, source, &path),
        e => raise(py, class, e.to_string()),
    }
}

/// `OSError(errno, strerror, filename)`, which Python turns into the subclass of the errno
/// (`FileNotFoundError`, `PermissionError`, …), as `open` raises it; an error without an
/// errno (a directory given for a file) is an `OSError` with its message and the file name.
pub fn os_error(py: Python<'_>, source: std::io::Error, path: &std::path::Path) -> PyErr {
    let made = || -> PyResult<PyErr> {
        let os_error = py.get_type::<pyo3::exceptions::PyOSError>();
        let value = match source.raw_os_error() {
            Some(errno) => {
                let strerror = py.import("os")?.call_method1("strerror", (errno,))?;
                os_error.call1((errno, strerror, path.as_os_str()))?
            }
            None => os_error.call1((py.None(), source.to_string(), path.as_os_str()))?,
        };
        Ok(PyErr::from_value(value))
    };
    made().unwrap_or_else(|e| e)
}

/// The bridge from a crate's observer to a Python progress callback: Python's signals are
/// checked (Ctrl-C stops the job), then `progress(*args())` is called when there is one; it
/// returning `False` stops the job, and an exception it raises (or an interrupt) is kept in
/// `failure` for the caller to raise once the job has stopped.
pub fn callback_flow(
    progress: &Option<Py<PyAny>>,
    failure: &std::sync::Mutex<Option<PyErr>>,
    args: impl for<'py> FnOnce(Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>>,
) -> std::ops::ControlFlow<()> {
    use std::ops::ControlFlow;
    let flow = Python::attach(|py| -> PyResult<bool> {
        py.check_signals()?;
        match progress {
            None => Ok(true),
            Some(cb) => {
                let ret = cb.bind(py).call1(args(py)?)?;
                Ok(!ret.is(&*PyBool::new(py, false)))
            }
        }
    });
    match flow {
        Ok(true) => ControlFlow::Continue(()),
        Ok(false) => ControlFlow::Break(()),
        Err(e) => {
            if let Ok(mut f) = failure.lock() {
                f.get_or_insert(e);
            }
            ControlFlow::Break(())
        }
    }
}
