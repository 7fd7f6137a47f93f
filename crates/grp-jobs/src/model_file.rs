//! `model.json`: a trained hip model and knee model together, with the scenario they were
//! trained in, a format version and a content hash.
//!
//! Layout (format version 1):
//! ```json
//! { "format": "grp-swingleg-model", "format_version": 1,
//!   "scenario": { ...ScenarioConfig... },
//!   "hip": { ...grp-core model... }, "knee": { ...grp-core model... },
//!   "content_hash": "sha256 of hip hash, knee hash and scenario" }
//! ```
//! Each of `hip` and `knee` is a complete `grp-core` model file with its own hash, so either
//! can be extracted and loaded on its own.

use grp_core::Grp;
use grp_core::json_errors::from_value_at;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::{Digest, Sha256};
use swingleg_sim::ScenarioConfig;

/// The `format` tag of a model pair file.
pub const FORMAT: &str = "grp-swingleg-model";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// A hip model and a knee model that drive the swing leg together.
#[derive(Clone, Debug)]
pub struct ModelPair {
    /// The scenario the models were trained in (plant, dt, touchdown rule).
    pub scenario: ScenarioConfig,
    /// The hip torque model.
    pub hip: Grp,
    /// The knee torque model.
    pub knee: Grp,
}

/// Why a model file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    /// Not JSON: the cause (truncated, a byte order mark, NaN, a syntax error) and where.
    #[error("not a valid model file: {0}; re-run `grp train` to write a new one")]
    Json(String),
    /// Valid JSON, but not a model pair file.
    #[error("not a grp model file: {0}")]
    Format(String),
    /// A version this build does not read.
    #[error("{}", version_message(*found))]
    Version {
        /// The version found in the file.
        found: u64,
    },
    /// One of the two models is damaged.
    #[error("the `{joint}` model in the file is invalid: {source}")]
    Model {
        /// `hip` or `knee`.
        joint: &'static str,
        /// What is wrong.
        source: Box<grp_core::GrpError>,
    },
    /// The file was edited after it was written.
    #[error(
        "content hash mismatch (file says {stored}, content gives {computed}): the file was modified or corrupted; re-train"
    )]
    Hash {
        /// Hash stored in the file.
        stored: String,
        /// Hash of the content.
        computed: String,
    },
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    format: String,
    format_version: u64,
    scenario: ScenarioConfig,
    hip: Value,
    knee: Value,
    content_hash: String,
}

/// The path (`hip.layers[0].generator[3]`) of the first `null` in `v`, other than the one
/// optional field of a model's config (`gamma_max`, null when uncapped). serde's own error for
/// a null weight would say "invalid type: null, expected f64" without saying where.
fn first_null(v: &Value, path: &str) -> Option<String> {
    match v {
        Value::Null => Some(path.to_string()),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, x)| first_null(x, &format!("{path}[{i}]"))),
        Value::Object(map) => map
            .iter()
            .filter(|(k, _)| k.as_str() != "gamma_max")
            .find_map(|(k, x)| first_null(x, &format!("{path}.{k}"))),
        _ => None,
    }
}

impl ModelPair {
    /// The hash identifying this pair: SHA-256 over the two model hashes and the scenario
    /// (its compact JSON). The validation-set fields (`validation_swings`, `validation_seed`,
    /// the last two of the scenario, added after the first files were written) enter the hash
    /// only when they differ from their defaults, so that a file written before they existed
    /// keeps its hash and still loads (the fields take their defaults).
    /// The disturbance (the scenario's last field, added later still) enters the hash likewise
    /// only when it is not the default.
    pub fn content_hash(&self) -> String {
        let json = serde_json::to_string(&self.scenario).expect("scenario serialises");
        let disturbance = serde_json::to_string(&self.scenario.disturbance).expect("serialises");
        let json = match json.strip_suffix(&format!(",\"disturbance\":{disturbance}}}")) {
            Some(head) if self.scenario.disturbance == Default::default() => format!("{head}}}"),
            _ => json,
        };
        let d = ScenarioConfig::default();
        let defaults = self.scenario.validation_swings == d.validation_swings
            && self.scenario.validation_seed == d.validation_seed;
        let tail = format!(
            ",\"validation_swings\":{},\"validation_seed\":{}}}",
            d.validation_swings, d.validation_seed
        );
        let scenario = match json.strip_suffix(&tail) {
            Some(head) if defaults => format!("{head}}}"),
            _ => json,
        };
        let mut h = Sha256::new();
        h.update(self.hip.content_hash().as_bytes());
        h.update(b"\n");
        h.update(self.knee.content_hash().as_bytes());
        h.update(b"\n");
        h.update(scenario.as_bytes());
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The file content (pretty JSON, deterministic).
    pub fn to_json(&self) -> String {
        let parse =
            |s: String| -> Value { serde_json::from_str(&s).expect("grp-core writes valid JSON") };
        let raw = Raw {
            format: FORMAT.to_string(),
            format_version: u64::from(FORMAT_VERSION),
            scenario: self.scenario.clone(),
            hip: parse(self.hip.to_json()),
            knee: parse(self.knee.to_json()),
            content_hash: self.content_hash(),
        };
        let mut s = serde_json::to_string_pretty(&raw).expect("model pair serialises");
        s.push('\n');
        s
    }

    /// Reads and validates a model pair file's content.
    pub fn from_json(text: &str) -> Result<ModelPair, ModelFileError> {
        let value: Value =
            grp_core::json_errors::parse_unique(text).map_err(ModelFileError::Json)?;
        match value.get("format").and_then(Value::as_str) {
            Some(FORMAT) => {}
            Some(grp_core::FORMAT) => {
                return Err(ModelFileError::Format(format!(
                    "`format` is {:?}, expected {FORMAT:?}: this is the model of one joint (as \
                     in the models/ of `grp reproduce`); give it with `--hip FILE --knee FILE` \
                     instead",
                    grp_core::FORMAT
                )));
            }
            Some(other) => {
                return Err(ModelFileError::Format(format!(
                    "`format` is {other:?}, expected {FORMAT:?}"
                )));
            }
            None => {
                return Err(ModelFileError::Format(
                    "no `format` field; expected a file written by `grp train`".into(),
                ));
            }
        }
        if let Some(v) = value.get("format_version").and_then(Value::as_u64)
            && v != u64::from(FORMAT_VERSION)
        {
            return Err(ModelFileError::Version { found: v });
        }
        for joint in ["hip", "knee"] {
            if let Some(v) = value.get(joint)
                && let Some(at) = first_null(v, joint)
            {
                return Err(ModelFileError::Format(format!(
                    "`{at}` is null where a number is expected: JSON has no NaN or infinity, so \
                     a non-finite value was written (or edited) as null; re-train with `grp train`"
                )));
            }
        }
        let raw: Raw = match from_value_at(value) {
            Ok(raw) => raw,
            Err((path, e)) => {
                let at = path.map(|p| format!("field `{p}`: ")).unwrap_or_default();
                return Err(ModelFileError::Format(format!("{at}{e}")));
            }
        };
        let load = |joint: &'static str, v: &Value| {
            Grp::from_json(&v.to_string()).map_err(|source| ModelFileError::Model {
                joint,
                source: Box::new(source),
            })
        };
        let pair = ModelPair {
            scenario: raw.scenario,
            hip: load("hip", &raw.hip)?,
            knee: load("knee", &raw.knee)?,
        };
        pair.scenario
            .validate()
            .map_err(|e| ModelFileError::Format(format!("scenario: {e}")))?;
        let computed = pair.content_hash();
        if computed != raw.content_hash {
            return Err(ModelFileError::Hash {
                stored: raw.content_hash,
                computed,
            });
        }
        Ok(pair)
    }
}

/// The message of [`ModelFileError::Version`]: a newer version was written by a newer grp,
/// which this one cannot read (re-training would not help); an older one never existed.
fn version_message(found: u64) -> String {
    if found > u64::from(FORMAT_VERSION) {
        format!(
            "model file format version {found} is newer than this build of grp reads (version \
             {FORMAT_VERSION}): a newer grp wrote it; upgrade grp to read it"
        )
    } else {
        format!(
            "model file format version {found} is not one grp writes (this build reads version \
             {FORMAT_VERSION}); re-train with `grp train`"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grp_core::GrpConfig;

    fn pair() -> ModelPair {
        let cfg = GrpConfig {
            layers: 2,
            ..GrpConfig::default()
        }
        .validate()
        .unwrap();
        let m = Grp::new(&cfg, 3);
        ModelPair {
            scenario: ScenarioConfig::default(),
            hip: m.clone(),
            knee: m,
        }
    }

    #[test]
    fn a_file_from_before_the_validation_set_still_loads_with_its_hash() {
        let p = pair();
        let mut v: Value = serde_json::from_str(&p.to_json()).unwrap();
        let sc = v["scenario"].as_object_mut().unwrap();
        assert!(sc.remove("validation_swings").is_some());
        assert!(sc.remove("validation_seed").is_some());
        let old = ModelPair::from_json(&v.to_string()).unwrap();
        assert_eq!(old.content_hash(), p.content_hash());
        assert_eq!(old.scenario, ScenarioConfig::default());
        // The hash is that of the scenario without the two fields.
        let mut h = Sha256::new();
        h.update(p.hip.content_hash().as_bytes());
        h.update(b"\n");
        h.update(p.knee.content_hash().as_bytes());
        h.update(b"\n");
        let full = serde_json::to_string(&p.scenario).unwrap();
        let cut = full.find(",\"validation_swings\"").unwrap();
        h.update(format!("{}}}", &full[..cut]).as_bytes());
        let want: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(p.content_hash(), want);
    }

    #[test]
    fn a_non_default_validation_set_is_part_of_the_hash() {
        let p = pair();
        let mut q = p.clone();
        q.scenario.validation_seed = 77;
        assert_ne!(p.content_hash(), q.content_hash());
        let mut r = p.clone();
        r.scenario.validation_swings = 5;
        assert_ne!(p.content_hash(), r.content_hash());
        assert_ne!(q.content_hash(), r.content_hash());
        let back = ModelPair::from_json(&q.to_json()).unwrap();
        assert_eq!(back.content_hash(), q.content_hash());
    }

    #[test]
    fn a_newer_format_version_says_to_upgrade_grp_not_to_re_train() {
        let mut v: Value = serde_json::from_str(&pair().to_json()).unwrap();
        v["format_version"] = (u64::from(FORMAT_VERSION) + 1).into();
        let e = ModelPair::from_json(&v.to_string())
            .unwrap_err()
            .to_string();
        assert!(e.contains("newer grp") && e.contains("upgrade grp"), "{e}");
        assert!(!e.contains("re-train"), "{e}");
        v["format_version"] = 0.into();
        let e = ModelPair::from_json(&v.to_string())
            .unwrap_err()
            .to_string();
        assert!(e.contains("re-train") && !e.contains("upgrade"), "{e}");
    }

    #[test]
    fn a_duplicate_key_is_refused_naming_it() {
        let text = pair().to_json();
        let dup = text.replacen("{", "{\"format_version\": 1,", 1);
        let e = ModelPair::from_json(&dup).unwrap_err().to_string();
        assert!(e.contains("duplicate key `format_version`"), "{e}");
    }
}
