//! The model file: pretty JSON with a format tag, version, config, normalisation, weights, γ and a
//! SHA-256 content hash.
//!
//! ```text
//! { "format": "grp-model", "format_version": 2,
//!   "config": { ...GrpConfig... },
//!   "normalisation": { "input_scale": [n], "target_scale": 100.0 },
//!   "gamma": 1.0, "episodes_trained": 0,
//!   "layers": [ { "generator": [n*n row-major], "rp": [n*n], "rp_bias": c }, ... ],
//!   "content_hash": "<sha256 hex>" }
//! ```
//! Version 1 (a model with per-step references) has neither the config's segment keys nor
//! `rp_bias` (see [`FORMAT_VERSION`]).
//! The hash is the SHA-256 of the compact JSON (serde_json, fields in the order above, floats in
//! shortest round-trip form) of everything except `content_hash`. Floats round-trip exactly, so a
//! loaded model re-hashes to the stored value unless the content was changed.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::GrpError;
use crate::config::{GrpConfig, ReferenceRule};
use crate::model::Grp;
use crate::unit;

/// Value of the `"format"` field.
pub const FORMAT: &str = "grp-model";
/// The newest model file version this build writes; it reads every version from 1 to this one.
///
/// - 1: per-step reference responsibilities only (grp 0.1).
/// - 2: adds `config.reference`, `switch_penalty`, `segment_every`, `segment_rounds`,
///   `calibrate_switches` (written only when false; absent, as in files of grp 0.2, it is
///   true), `merge_tolerance` and `split_tolerance` (each written only when not 0; absent, it
///   is 0), `split_refit_episodes` (written only when not 200; absent, it is 200),
///   `target_min` and `target_max` (each written only when set), the `latched`
///   responsibility rule
///   and each layer's `rp_bias`.
///
/// A model that uses nothing of version 2 is written as version 1, byte for byte as grp 0.1
/// wrote it (same content hash), so older builds still read it.
pub const FORMAT_VERSION: u32 = 2;

/// The config keys that version 1 files do not have.
const V2_KEYS: [&str; 10] = [
    "reference",
    "switch_penalty",
    "segment_every",
    "segment_rounds",
    "calibrate_switches",
    "merge_tolerance",
    "split_tolerance",
    "split_refit_episodes",
    "target_min",
    "target_max",
];

/// The version a model's file has: the oldest that can say everything about it.
fn version_of(cfg: &GrpConfig) -> u32 {
    if cfg.is_v1() { 1 } else { FORMAT_VERSION }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The views are the full config without the keys their version leaves out, in the same
    /// order: a field added to `GrpConfig` must be added to `ConfigView` (and to `V2_KEYS`).
    #[test]
    fn the_file_views_are_the_config_without_the_keys_they_leave_out() {
        let full_of = |c: &GrpConfig| serde_json::to_string(c).unwrap();
        let map = |s: &str| -> serde_json::Map<String, serde_json::Value> {
            serde_json::from_str(s).unwrap()
        };
        let view =
            |c: &GrpConfig, version| serde_json::to_string(&ConfigView { c, version }).unwrap();
        let off = GrpConfig {
            calibrate_switches: false,
            merge_tolerance: 0.01,
            split_tolerance: 0.02,
            split_refit_episodes: 800,
            target_min: Some(-1.0),
            target_max: Some(2.0),
            ..GrpConfig::per_step()
        };
        // Version 2 with calibration off, merging on and bounds set writes every field, in
        // struct order.
        assert_eq!(view(&off, 2), full_of(&off));
        // Version 1: without the version-2 keys.
        let mut want = map(&full_of(&off));
        for k in V2_KEYS {
            assert!(want.remove(k).is_some(), "{k} is a config field");
        }
        let v1 = view(&off, 1);
        assert_eq!(map(&v1), want);
        assert!(full_of(&off).starts_with(&v1[..v1.len() - 1]));
        let on = GrpConfig::default();
        let mut want = map(&full_of(&on));
        // Version 2 with calibration on and splitting off (the defaults): without those keys;
        // without `merge_tolerance` too when merging is off.
        want.remove("calibrate_switches");
        want.remove("split_tolerance");
        want.remove("split_refit_episodes");
        want.remove("target_min");
        want.remove("target_max");
        assert_eq!(map(&view(&on, 2)), want);
        let unmerged = GrpConfig {
            merge_tolerance: 0.0,
            ..on
        };
        want.remove("merge_tolerance");
        assert_eq!(map(&view(&unmerged, 2)), want);
    }
}

/// The config as a model file of `version` writes it, in struct order: version 1 every field
/// but [`V2_KEYS`]; version 2 every field, `calibrate_switches` only when false and
/// `merge_tolerance` and `split_tolerance` only when not 0 and `split_refit_episodes` only when
/// not 200 (files of grp 0.2 had none of them: a model trained as grp 0.2 trained keeps their
/// bytes and hash).
struct ConfigView<'a> {
    c: &'a GrpConfig,
    version: u32,
}

impl Serialize for ConfigView<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let c = self.c;
        let mut st = s.serialize_struct("GrpConfig", 24)?;
        st.serialize_field("layers", &c.layers)?;
        st.serialize_field("inputs", &c.inputs)?;
        st.serialize_field("mu", &c.mu)?;
        st.serialize_field("mu_rp", &c.mu_rp)?;
        st.serialize_field("lambda", &c.lambda)?;
        st.serialize_field("gamma0", &c.gamma0)?;
        st.serialize_field("beta", &c.beta)?;
        st.serialize_field("gamma_max", &c.gamma_max)?;
        st.serialize_field("rp_slope", &c.rp_slope)?;
        st.serialize_field("init_std", &c.init_std)?;
        st.serialize_field("episodes", &c.episodes)?;
        st.serialize_field("target_scale", &c.target_scale)?;
        st.serialize_field("input_normalisation", &c.input_normalisation)?;
        st.serialize_field("gradient", &c.gradient)?;
        st.serialize_field("responsibility", &c.responsibility)?;
        st.serialize_field("shuffle", &c.shuffle)?;
        if self.version > 1 {
            st.serialize_field("reference", &c.reference)?;
            st.serialize_field("switch_penalty", &c.switch_penalty)?;
            st.serialize_field("segment_every", &c.segment_every)?;
            st.serialize_field("segment_rounds", &c.segment_rounds)?;
            if !c.calibrate_switches {
                st.serialize_field("calibrate_switches", &c.calibrate_switches)?;
            }
            if c.merge_tolerance != 0.0 {
                st.serialize_field("merge_tolerance", &c.merge_tolerance)?;
            }
            if c.split_tolerance != 0.0 {
                st.serialize_field("split_tolerance", &c.split_tolerance)?;
            }
            if c.split_refit_episodes != crate::config::SPLIT_REFIT_EPISODES {
                st.serialize_field("split_refit_episodes", &c.split_refit_episodes)?;
            }
            if let Some(lo) = c.target_min {
                st.serialize_field("target_min", &lo)?;
            }
            if let Some(hi) = c.target_max {
                st.serialize_field("target_max", &hi)?;
            }
        }
        st.end()
    }
}

#[derive(Serialize)]
struct Normalisation<'a> {
    input_scale: &'a [f64],
    target_scale: f64,
}

#[derive(Serialize)]
struct Layer {
    generator: Vec<f64>,
    rp: Vec<f64>,
    /// The switch detector's intercept (version 2 only).
    #[serde(skip_serializing_if = "Option::is_none")]
    rp_bias: Option<f64>,
}

#[derive(Serialize)]
struct Content<'a> {
    format: &'static str,
    format_version: u32,
    config: ConfigView<'a>,
    normalisation: Normalisation<'a>,
    gamma: f64,
    episodes_trained: usize,
    layers: Vec<Layer>,
}

#[derive(Serialize)]
struct File<'a> {
    #[serde(flatten)]
    content: Content<'a>,
    content_hash: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNormalisation {
    input_scale: Vec<Option<f64>>,
    target_scale: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayer {
    generator: Vec<Option<f64>>,
    rp: Vec<Option<f64>>,
    /// Present in every layer of a version-2 file (checked on the raw JSON), absent in version 1.
    #[serde(default)]
    rp_bias: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // format fields are checked on the raw JSON value first
struct RawFile {
    format: String,
    format_version: u64,
    config: GrpConfig,
    normalisation: RawNormalisation,
    gamma: Option<f64>,
    episodes_trained: usize,
    layers: Vec<RawLayer>,
    content_hash: String,
}

fn content(g: &Grp) -> Content<'_> {
    let version = version_of(&g.config);
    Content {
        format: FORMAT,
        format_version: version,
        config: ConfigView {
            c: &g.config,
            version,
        },
        normalisation: Normalisation {
            input_scale: &g.input_scale,
            target_scale: g.config.target_scale,
        },
        gamma: g.gamma,
        episodes_trained: g.episodes_trained,
        layers: (0..g.layers())
            .map(|k| Layer {
                generator: g.generator_weights(k),
                rp: g.rp_weights(k),
                rp_bias: (version > 1).then(|| g.rp_bias[k]),
            })
            .collect(),
    }
}

fn hash_of(c: &Content<'_>) -> String {
    // Serialising plain structs of numbers and strings to a String cannot fail.
    let s = serde_json::to_string(c).unwrap_or_else(|e| unreachable!("{e}"));
    let digest = Sha256::digest(s.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

fn file_err(reason: impl Into<String>) -> GrpError {
    GrpError::ModelFile {
        reason: reason.into(),
    }
}

fn finite_vec(what: &str, v: Vec<Option<f64>>, n: usize) -> Result<Vec<f64>, GrpError> {
    if v.len() != n {
        return Err(GrpError::ShapeMismatch {
            what: what.to_owned(),
            expected: n,
            found: v.len(),
        });
    }
    v.into_iter()
        .enumerate()
        .map(|(i, x)| match x {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(GrpError::NonFinite {
                what: format!(
                    "{what}[{i}] (null or non-finite in the file; JSON writes NaN as null)"
                ),
                episode: None,
                sample: None,
                layer: None,
                hint: "the model file is corrupted or was saved from a diverged run; retrain",
            }),
        })
        .collect()
}

impl Grp {
    /// SHA-256 (hex) of the model content (everything in the file except the hash itself).
    pub fn content_hash(&self) -> String {
        hash_of(&content(self))
    }

    /// The model file as pretty JSON (see the module docs of the format).
    pub fn to_json(&self) -> String {
        let content = content(self);
        let content_hash = hash_of(&content);
        serde_json::to_string_pretty(&File {
            content,
            content_hash,
        })
        .unwrap_or_else(|e| unreachable!("{e}"))
    }

    /// Reads a model file. Checks, in this order, with a distinct error each: JSON syntax
    /// ([`GrpError::ModelFile`]), format tag and version ([`GrpError::UnsupportedVersion`]), field
    /// types, the config ([`GrpError::InvalidConfig`]), shapes ([`GrpError::ShapeMismatch`]),
    /// finiteness ([`GrpError::NonFinite`]), consistency, and the hash ([`GrpError::HashMismatch`]).
    pub fn from_json(s: &str) -> Result<Grp, GrpError> {
        let v: serde_json::Value = crate::json_errors::parse_unique(s).map_err(file_err)?;
        Self::from_value(v)
    }

    fn from_value(v: serde_json::Value) -> Result<Grp, GrpError> {
        let obj = v
            .as_object()
            .ok_or_else(|| file_err("top level must be a JSON object"))?;
        match obj.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            other => {
                return Err(file_err(format!(
                    "not a grp model file: \"format\" is {other:?}, expected \"{FORMAT}\""
                )));
            }
        }
        let version = match obj.get("format_version").and_then(|v| v.as_u64()) {
            Some(fv) if (1..=u64::from(FORMAT_VERSION)).contains(&fv) => fv as u32,
            _ => {
                return Err(GrpError::UnsupportedVersion {
                    found: obj
                        .get("format_version")
                        .map_or_else(|| "missing".to_owned(), |v| v.to_string()),
                    supported: FORMAT_VERSION,
                });
            }
        };
        let layers = obj.get("layers").and_then(|l| l.as_array());
        for (k, l) in layers.into_iter().flatten().enumerate() {
            let has = l.as_object().is_some_and(|l| l.contains_key("rp_bias"));
            if has != (version > 1) {
                return Err(file_err(format!(
                    "layers[{k}].rp_bias must be {} in a version {version} file",
                    if version > 1 { "present" } else { "absent" }
                )));
            }
        }
        if version == 1 {
            let cfg = obj.get("config").and_then(|c| c.as_object());
            if let Some(k) = V2_KEYS
                .iter()
                .find(|k| cfg.is_some_and(|c| c.contains_key(**k)))
            {
                return Err(file_err(format!(
                    "config.{k} is not part of format version 1; the file was edited or \
                     its format_version is wrong"
                )));
            }
        }
        let raw: RawFile = match crate::json_errors::from_value_at(v.clone()) {
            Ok(raw) => raw,
            Err((Some(path), e)) => return Err(file_err(format!("field `{path}`: {e}"))),
            Err((None, e)) => return Err(file_err(format!("bad field: {e}"))),
        };
        let mut config = raw.config;
        // A file without the key was trained without merging (grp 0.2 and before).
        let cfg_keys = obj.get("config").and_then(|c| c.as_object());
        if !cfg_keys.is_some_and(|c| c.contains_key("merge_tolerance")) {
            config.merge_tolerance = 0.0;
        }
        // Nor splitting (files written before it existed).
        if !cfg_keys.is_some_and(|c| c.contains_key("split_tolerance")) {
            config.split_tolerance = 0.0;
        }
        if version == 1 {
            // What version 1 meant by a config without these keys.
            config.reference = ReferenceRule::PerStep;
        }
        let cfg = config.validate()?;
        let (m, n) = (cfg.layers, cfg.inputs);
        if raw.layers.len() != m {
            return Err(GrpError::ShapeMismatch {
                what: "layers (config.layers)".into(),
                expected: m,
                found: raw.layers.len(),
            });
        }
        let input_scale = finite_vec(
            "normalisation.input_scale",
            raw.normalisation.input_scale,
            n,
        )?;
        // Capacity from what the file holds, not from `m n²`: a small file that claims a huge
        // `inputs` must get a shape error, not an allocation of terabytes.
        let mut gen_w = Vec::with_capacity(raw.layers.iter().map(|l| l.generator.len()).sum());
        let mut rp_w = Vec::with_capacity(raw.layers.iter().map(|l| l.rp.len()).sum());
        let mut rp_bias = vec![0.0; m];
        for (k, l) in raw.layers.into_iter().enumerate() {
            if version > 1 {
                rp_bias[k] = finite_vec(&format!("layers[{k}].rp_bias"), vec![l.rp_bias], 1)?[0];
            }
            gen_w.extend(finite_vec(
                &format!("layers[{k}].generator"),
                l.generator,
                n * n,
            )?);
            rp_w.extend(finite_vec(&format!("layers[{k}].rp"), l.rp, n * n)?);
        }
        let ts = finite_vec(
            "normalisation.target_scale",
            vec![raw.normalisation.target_scale],
            1,
        )?[0];
        if ts != cfg.target_scale {
            return Err(file_err(format!(
                "normalisation.target_scale {ts} differs from config.target_scale {}",
                cfg.target_scale
            )));
        }
        let gamma = finite_vec("gamma", vec![raw.gamma], 1)?[0];
        if gamma <= 0.0 {
            return Err(file_err(format!("gamma = {gamma} must be > 0")));
        }
        let mut model = Grp::new(&cfg, 0);
        model
            .set_input_scale(&input_scale)
            .map_err(|e| file_err(e.to_string()))?;
        // The file is row-major, the model stores each matrix column-major.
        let nn = n * n;
        let store = |w: Vec<f64>| -> Vec<f64> {
            w.chunks_exact(nn)
                .flat_map(|l| unit::transposed(l, n))
                .collect()
        };
        model.gen_w = store(gen_w);
        model.rp_w = store(rp_w);
        model.rp_bias = rp_bias;
        model.gamma = gamma;
        model.episodes_trained = raw.episodes_trained;
        let computed = model.content_hash();
        if computed != raw.content_hash {
            return Err(GrpError::HashMismatch {
                stored: raw.content_hash,
                computed,
            });
        }
        Ok(model)
    }
}

impl Serialize for Grp {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let content = content(self);
        let content_hash = hash_of(&content);
        File {
            content,
            content_hash,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Grp {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = serde_json::Value::deserialize(d)?;
        Grp::from_value(v).map_err(serde::de::Error::custom)
    }
}
