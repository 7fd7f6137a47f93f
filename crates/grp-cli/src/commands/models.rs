//! The learned controller of `grp eval` and `grp simulate`: a model pair file (`--model`, as
//! written by `grp train`) or two single-joint model files (`--hip FILE --knee FILE`, e.g. any
//! `hip-M` and `knee-M` from the `models/` of a `grp reproduce` run) with the scenario of a run
//! configuration (`--config FILE.toml`, e.g. that run's `config.toml`) or the built-in one.

use std::path::Path;

use anyhow::Context;
use grp_core::Grp;
use grp_jobs::model_file::{self, ModelPair};
use serde_json::Value;

use super::{Code, Failure, WithCode, eval::load_model, run_config};

/// Help of `--hip`.
pub const HIP_HELP: &str = "The hip model of one joint (a grp-core model file, e.g. \
    models/hip-1.json of `grp reproduce`); with --knee, instead of --model";
/// Help of `--knee`.
pub const KNEE_HELP: &str = "The knee model of one joint (e.g. models/knee-3.json of `grp \
    reproduce`); with --hip";
/// Help of `--config`.
pub const CONFIG_HELP: &str = "With --hip/--knee: the run configuration whose [scenario] the \
    models were trained in (e.g. config.toml of the `grp reproduce` run) [default: the built-in \
    scenario]";

/// Reads the single-joint model file of `flag` (`--hip` / `--knee`). Exit 3 when it is not one,
/// with the flag to use instead when it is a model pair file.
pub fn load_joint(flag: &str, path: &Path) -> Result<Grp, Failure> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read {flag} {}", path.display()))
        .code(Code::BadInput)?;
    let format = serde_json::from_str::<Value>(&text)
        .ok()
        .and_then(|v| v.get("format").and_then(Value::as_str).map(str::to_string));
    if format.as_deref() == Some(model_file::FORMAT) {
        return Err(anyhow::anyhow!(
            "{flag} {} is a model pair file (hip and knee, written by `grp train`); give it with \
             --model instead",
            path.display()
        ))
        .code(Code::BadInput);
    }
    Grp::from_json(&text)
        .with_context(|| format!("invalid model file {flag} {}", path.display()))
        .code(Code::BadInput)
}

/// The pair of `--hip` and `--knee` in the scenario of `--config` (built-in without it).
pub fn load_joints(hip: &Path, knee: &Path, config: Option<&Path>) -> Result<ModelPair, Failure> {
    let scenario = run_config(config, None, None)?.scenario;
    let pair = ModelPair {
        scenario,
        hip: load_joint("--hip", hip)?,
        knee: load_joint("--knee", knee)?,
    };
    Ok(pair)
}

/// The models given on the command line: `--model FILE`, or `--hip` and `--knee` (clap makes
/// sure that exactly one of the two forms is given, when one is).
pub fn load(
    model: Option<&Path>,
    hip: Option<&Path>,
    knee: Option<&Path>,
    config: Option<&Path>,
) -> Result<Option<ModelPair>, Failure> {
    match (model, hip, knee) {
        (Some(m), _, _) => load_model(m).map(Some),
        (None, Some(h), Some(k)) => load_joints(h, k, config).map(Some),
        _ => Ok(None),
    }
}
