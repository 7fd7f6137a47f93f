//! The native part of the `grp_model` Python wheel: bindings over `swingleg-sim`, `grp-core`
//! and `grp-jobs`' jobs, so that Python and the `grp` CLI run the same code.
//!
//! The public API is the Python package `grp_model` (py/python/grp_model), which wraps this
//! module (`grp_model._grp_model`) with docstrings, config classes and the `Swing` record.
//! Every argument is checked here before it reaches a crate; errors become the exception
//! classes of `grp_model._errors`; long Rust-only work runs with the GIL released.

mod config;
mod env;
mod errors;
mod fit;
mod jobs;
mod mcap;
mod model;
mod pair;
mod sim;
mod sweep;

use pyo3::prelude::*;

/// Native bindings of grp_model (use the `grp_model` package, not this module).
#[pymodule]
fn _grp_model(m: &Bound<'_, PyModule>) -> PyResult<()> {
    numpy_api(m.py())?;
    m.add_class::<model::Grp>()?;
    m.add_class::<pair::Model>()?;
    m.add_class::<env::LegBatch>()?;
    m.add_class::<fit::FitModel>()?;
    m.add_class::<fit::Policy>()?;
    m.add_function(wrap_pyfunction!(fit::fit_native, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit_report_native, m)?)?;
    m.add_function(wrap_pyfunction!(config::config_resolve, m)?)?;
    m.add_function(wrap_pyfunction!(config::config_schema, m)?)?;
    m.add_function(wrap_pyfunction!(config::grp_config_recipe, m)?)?;
    m.add_function(wrap_pyfunction!(config::run_config_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(config::run_config_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(model::gradient_check, m)?)?;
    m.add_function(wrap_pyfunction!(jobs::modularity, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::sample_initial_conditions_py, m)?)?;
    m.add_function(wrap_pyfunction!(sim::demonstrations, m)?)?;
    m.add_function(wrap_pyfunction!(sim::mechanical_energy, m)?)?;
    m.add_function(wrap_pyfunction!(sim::kinematics_py, m)?)?;
    m.add_function(wrap_pyfunction!(jobs::train_run, m)?)?;
    m.add_function(wrap_pyfunction!(jobs::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(jobs::choose_switches, m)?)?;
    m.add_function(wrap_pyfunction!(mcap::read_mcap_columns, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_local, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_cell, m)?)?;
    m.add("FEATURE_NAMES", swingleg_sim::FEATURE_NAMES_ASCII.to_vec())?;
    m.add("FEATURE_LABELS", swingleg_sim::FEATURE_NAMES.to_vec())?;
    m.add("FEATURE_UNITS", swingleg_sim::FEATURE_UNITS.to_vec())?;
    m.add("N_FEATURES", swingleg_sim::N_FEATURES)?;
    m.add("DEFAULT_TRAIN_SEED", swingleg_sim::DEFAULT_TRAIN_SEED)?;
    m.add("DEFAULT_TEST_SEED", swingleg_sim::DEFAULT_TEST_SEED)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

/// Loads numpy's C API now, at import. The numpy crate loads it at the first array it makes and
/// panics if that fails; the loading runs Python code (numpy's version check), so a Ctrl-C
/// arriving during the first array-returning call became a `PanicException` instead of a
/// `KeyboardInterrupt`. The Python steps of that loading are taken here first, so that what
/// interrupts them is raised as itself by `import grp_model` (a `KeyboardInterrupt`, a numpy
/// without the module); then the crate loads the API (tried twice: a signal in between would
/// only have interrupted its own repetition of those steps).
fn numpy_api(py: Python<'_>) -> PyResult<()> {
    let numpy = py.import("numpy")?;
    let version = numpy.getattr("__version__")?;
    let major: u8 = py
        .import("numpy.lib")?
        .getattr("NumpyVersion")?
        .call1((version,))?
        .getattr("major")?
        .extract()?;
    let core = if major >= 2 {
        "numpy._core"
    } else {
        "numpy.core"
    };
    py.import(format!("{core}.multiarray"))?
        .getattr("_ARRAY_API")?;
    for _ in 0..2 {
        let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            drop(numpy::PyArray1::<f64>::zeros(py, 0, false));
        }));
        if loaded.is_ok() {
            return Ok(());
        }
    }
    Err(pyo3::exceptions::PyImportError::new_err(
        "cannot load numpy's C API (the numpy crate's message is above)",
    ))
}
