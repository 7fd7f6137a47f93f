//! The serde config types of the crates, resolved from Python's JSON form.
//!
//! Python's config classes hold the complete JSON object of a Rust config; this module fills in
//! the defaults, type-checks (serde, with `deny_unknown_fields`), validates and sends the
//! complete object back, so that defaults and rules live only in the crates.

use grp_core::GrpConfig;
use grp_jobs::config::{DemonstrationConfig, RunConfig, SwitchChoice};
use pyo3::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;
use swingleg_sim::{
    ControllerGains, DisturbanceConfig, NoiseConfig, PlantParams, PlantScale, PushConfig, Scenario,
    ScenarioConfig,
};

use crate::errors::raise;

fn config_err(py: Python<'_>, kind: &str, msg: impl std::fmt::Display) -> PyErr {
    raise(py, "ConfigError", format!("{kind}: {msg}"))
}

/// Deserialises `value` as `T`; an error names the dotted path of the field to blame
/// (`plant.thigh_mass_kg`, `hip_velocity_range_rad_s[1]`).
pub fn parse<T: DeserializeOwned>(py: Python<'_>, kind: &str, value: &Value) -> PyResult<T> {
    grp_core::json_errors::from_value_at(value.clone()).map_err(|(path, msg)| {
        let msg = integer_too_large(&msg).unwrap_or(msg);
        match path {
            Some(p) => config_err(py, kind, format!("field `{p}`: {msg}")),
            None => config_err(py, kind, msg),
        }
    })
}

/// serde_json reads an integer past 64 bits (a Python `2**64`) as a float, and serde then calls
/// it "floating point": said as what it is instead.
fn integer_too_large(msg: &str) -> Option<String> {
    let rest = msg.strip_prefix("invalid type: floating point `")?;
    let (num, expected) = rest.split_once("`, expected ")?;
    let v: f64 = num.parse().ok()?;
    (v.fract() == 0.0 && v.abs() >= 9.2e18).then(|| {
        format!("the integer {num} is too large (it does not fit in 64 bits): expected {expected}")
    })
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
        "push" => {
            let c: PushConfig = parse(py, "PushConfig", &v)?;
            DisturbanceConfig {
                push: c.clone(),
                ..Default::default()
            }
            .validate(&Scenario::default())
            .map_err(|e| config_err(py, "PushConfig", e))?;
            to_json(py, &c)
        }
        "noise" => {
            let c: NoiseConfig = parse(py, "NoiseConfig", &v)?;
            DisturbanceConfig {
                noise: c.clone(),
                ..Default::default()
            }
            .validate(&Scenario::default())
            .map_err(|e| config_err(py, "NoiseConfig", e))?;
            to_json(py, &c)
        }
        "plant_scale" => {
            // The scaled plant is checked with the scenario.
            let c: PlantScale = parse(py, "PlantScale", &v)?;
            to_json(py, &c)
        }
        "disturbance" => {
            let c: DisturbanceConfig = parse(py, "DisturbanceConfig", &v)?;
            c.validate(&Scenario::default())
                .map_err(|e| config_err(py, "DisturbanceConfig", e))?;
            to_json(py, &c)
        }
        "demonstrations" => {
            let c: DemonstrationConfig = parse(py, "DemonstrationConfig", &v)?;
            to_json(py, &c)
        }
        "switch_choice" => {
            let c: SwitchChoice = parse(py, "SwitchChoice", &v)?;
            c.check().map_err(|e| config_err(py, "SwitchChoice", e))?;
            to_json(py, &c)
        }
        "run" => {
            let c: RunConfig = parse(py, "RunConfig", &v)?;
            c.validate().map_err(|e| config_err(py, "RunConfig", e))?;
            to_json(py, &c)
        }
        "fit" => {
            let c: grp_fit::FitConfig = parse(py, "FitConfig", &v)?;
            c.validate().map_err(|e| config_err(py, "FitConfig", e))?;
            to_json(py, &c)
        }
        other => Err(config_err(
            py,
            "config",
            format!("unknown config kind {other:?}"),
        )),
    }
}

/// `config_schema(kind)`: the JSON Schema of the config of kind `plant`, `gains`, `scenario`,
/// `grp`, `switch_choice` or `run`, with the Rust fields' doc comments and defaults (schemars). The Python config
/// classes are generated from these schemas (`py/generate_config.py`).
#[pyfunction]
pub fn config_schema(py: Python<'_>, kind: &str) -> PyResult<String> {
    let schema = match kind {
        "plant" => schemars::schema_for!(PlantParams),
        "gains" => schemars::schema_for!(ControllerGains),
        "scenario" => schemars::schema_for!(ScenarioConfig),
        "grp" => schemars::schema_for!(GrpConfig),
        "push" => schemars::schema_for!(PushConfig),
        "noise" => schemars::schema_for!(NoiseConfig),
        "plant_scale" => schemars::schema_for!(PlantScale),
        "disturbance" => schemars::schema_for!(DisturbanceConfig),
        "demonstrations" => schemars::schema_for!(DemonstrationConfig),
        "switch_choice" => schemars::schema_for!(SwitchChoice),
        "run" => schemars::schema_for!(RunConfig),
        "fit" => schemars::schema_for!(grp_fit::FitConfig),
        other => {
            return Err(config_err(
                py,
                "config",
                format!("unknown config kind {other:?}"),
            ));
        }
    };
    to_json(py, &schema)
}

/// `grp_config_recipe(name)`: the named `GrpConfig` recipe of grp-core as JSON: `per_step`
/// ([`GrpConfig::per_step`]) or `paper` ([`GrpConfig::paper`]).
#[pyfunction]
pub fn grp_config_recipe(py: Python<'_>, name: &str) -> PyResult<String> {
    let c = match name {
        "per_step" => GrpConfig::per_step(),
        "paper" => GrpConfig::paper(),
        other => {
            return Err(config_err(
                py,
                "GrpConfig",
                format!("unknown recipe {other:?}: give \"per_step\" or \"paper\""),
            ));
        }
    };
    to_json(py, &c)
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
