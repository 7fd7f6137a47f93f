//! The serde config types of the crates, resolved from Python's JSON form.
//!
//! Python's config classes hold the complete JSON object of a Rust config; this module fills in
//! the defaults, type-checks (serde, with `deny_unknown_fields`), validates and sends the
//! complete object back, so that defaults and rules live only in the crates.

use grp_core::GrpConfig;
use grp_jobs::config::RunConfig;
use pyo3::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;
use swingleg_sim::{ControllerGains, PlantParams, ScenarioConfig};

use crate::errors::raise;

fn config_err(py: Python<'_>, kind: &str, msg: impl std::fmt::Display) -> PyErr {
    raise(py, "ConfigError", format!("{kind}: {msg}"))
}

/// Deserialises `value` as `T`; on failure, names the first top-level field to blame.
pub fn parse<T: DeserializeOwned>(py: Python<'_>, kind: &str, value: &Value) -> PyResult<T> {
    match serde_json::from_value::<T>(value.clone()) {
        Ok(t) => Ok(t),
        Err(e) => {
            if let Value::Object(map) = value {
                for (k, v) in map {
                    let mut one = serde_json::Map::new();
                    one.insert(k.clone(), v.clone());
                    if let Err(e1) = serde_json::from_value::<T>(Value::Object(one)) {
                        let msg = e1.to_string();
                        if msg.starts_with("unknown field") {
                            return Err(config_err(py, kind, msg));
                        }
                        return Err(config_err(py, kind, format!("field `{k}`: {msg}")));
                    }
                }
            }
            Err(config_err(py, kind, e))
        }
    }
}

fn to_json<T: Serialize>(py: Python<'_>, t: &T) -> PyResult<String> {
    serde_json::to_string(t).map_err(|e| raise(py, "GrpError", format!("serialising: {e}")))
}

fn parse_json(py: Python<'_>, kind: &str, json: &str) -> PyResult<Value> {
    serde_json::from_str(json).map_err(|e| config_err(py, kind, format!("not JSON: {e}")))
}

/// The scenario of a JSON text (defaults for missing fields), validated.
pub fn scenario_of(py: Python<'_>, json: Option<&str>) -> PyResult<ScenarioConfig> {
    match json {
        None => Ok(ScenarioConfig::default()),
        Some(j) => {
            let v = parse_json(py, "ScenarioConfig", j)?;
            parse(py, "ScenarioConfig", &v)
        }
    }
}

/// `config_resolve(kind, json)`: the complete, validated config of kind `plant`, `gains`,
/// `scenario`, `grp` or `run` as JSON, from a partial JSON object.
#[pyfunction]
pub fn config_resolve(py: Python<'_>, kind: &str, json: &str) -> PyResult<String> {
    let v = parse_json(py, kind, json)?;
    match kind {
        "plant" => {
            let c: PlantParams = parse(py, "PlantParams", &v)?;
            c.validate().map_err(|e| config_err(py, "PlantParams", e))?;
            to_json(py, &c)
        }
        "gains" => {
            let c: ControllerGains = parse(py, "ControllerGains", &v)?;
            // The clearance bound depends on the plant: checked with the scenario.
            c.validate(f64::INFINITY)
                .map_err(|e| config_err(py, "ControllerGains", e))?;
            to_json(py, &c)
        }
        "scenario" => {
            let c: ScenarioConfig = parse(py, "ScenarioConfig", &v)?;
            c.validate()
                .map_err(|e| config_err(py, "ScenarioConfig", e))?;
            to_json(py, &c)
        }
        "grp" => {
            let c: GrpConfig = parse(py, "GrpConfig", &v)?;
            c.validate().map_err(|e| config_err(py, "GrpConfig", e))?;
            to_json(py, &c)
        }
        "run" => {
            let c: RunConfig = parse(py, "RunConfig", &v)?;
            c.validate().map_err(|e| config_err(py, "RunConfig", e))?;
            to_json(py, &c)
        }
        other => Err(config_err(
            py,
            "config",
            format!("unknown config kind {other:?}"),
        )),
    }
}

/// The run configuration of a TOML document (as `grp train --config` reads it), as JSON.
#[pyfunction]
pub fn run_config_from_toml(py: Python<'_>, text: &str) -> PyResult<String> {
    let c = RunConfig::from_toml(text).map_err(|e| config_err(py, "RunConfig (TOML)", e))?;
    c.validate().map_err(|e| config_err(py, "RunConfig", e))?;
    to_json(py, &c)
}

/// The TOML document of a run configuration given as JSON (as `grp train` writes it).
#[pyfunction]
pub fn run_config_to_toml(py: Python<'_>, json: &str) -> PyResult<String> {
    let v = parse_json(py, "RunConfig", json)?;
    let c: RunConfig = parse(py, "RunConfig", &v)?;
    Ok(c.to_toml())
}
