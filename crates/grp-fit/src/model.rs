//! The fitted model ([`FitModel`]) and its file: the input map, one GRP model per action
//! dimension, the action limits.

use grp_core::{Grp, InputMap, Policy};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::FitError;

/// The `format` field of a fit model file.
pub const FORMAT: &str = "grp-fit-model";
/// The file version this build writes (and the newest it reads).
pub const VERSION: u32 = 1;

/// J GRP models of the same inputs, segmented together, and how a raw observation becomes
/// their inputs; stepped by [`FitModel::policy`].
#[derive(Clone, Debug, PartialEq)]
pub struct FitModel {
    /// Observation columns, by name.
    pub observation_names: Vec<String>,
    /// Action columns, by name.
    pub action_names: Vec<String>,
    /// Raw observation → the models' inputs.
    pub input_map: InputMap,
    /// Run-time input clamp: `(1 + input_margin)` × each input's largest trained value.
    pub input_margin: f64,
    /// Action j is limited to `±action_limits[j]` (the demonstrations' largest magnitude).
    pub action_limits: Vec<f64>,
    /// One model per action dimension.
    pub outputs: Vec<Grp>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    version: u32,
    observation_names: Vec<String>,
    action_names: Vec<String>,
    input_map: InputMap,
    input_margin: Option<f64>,
    action_limits: Vec<Option<f64>>,
    outputs: Vec<serde_json::Value>,
    #[serde(default)]
    content_hash: String,
}

impl FitModel {
    /// A fresh stateful policy of this model (the layer in charge at the first).
    pub fn policy(&self) -> Result<Policy, FitError> {
        Policy::new(
            self.outputs.clone(),
            Some(self.input_map.clone()),
            self.input_margin,
            self.action_limits.clone(),
        )
        .map_err(|e| FitError::Model(e.to_string()))
    }

    /// Layers in charge at some point of training (the same in every output).
    pub fn live_layers(&self) -> usize {
        self.outputs[0].live_layers()
    }

    /// SHA-256 of the file's content without this field, hex: equal models, equal hashes.
    pub fn content_hash(&self) -> String {
        hash(&self.file(String::new()))
    }

    /// The model file's text (JSON).
    pub fn to_json(&self) -> String {
        let f = self.file(self.content_hash());
        let mut s = serde_json::to_string_pretty(&f).expect("a fit model serialises");
        s.push('\n');
        s
    }

    /// Reads a model file's text, checking its format, version, shapes and content hash.
    pub fn from_json(text: &str) -> Result<FitModel, FitError> {
        let bad = |m: String| FitError::Model(m);
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
        let stored = v
            .get("content_hash")
            .and_then(|h| h.as_str())
            .map(String::from);
        match v.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            other => {
                return Err(bad(format!(
                    "format {other:?} is not {FORMAT:?}: this is not a `grp fit` model file \
                     (a `grp train` model.json loads with grp_model.Model)"
                )));
            }
        }
        let f: File = serde_path_to_error::deserialize(v)
            .map_err(|e| bad(format!("field `{}`: {}", e.path(), e.inner())))?;
        if f.version > VERSION {
            return Err(bad(format!(
                "file version {} is newer than this build reads ({VERSION}): update grp",
                f.version
            )));
        }
        let outputs = f
            .outputs
            .iter()
            .enumerate()
            .map(|(j, o)| {
                Grp::from_json(&o.to_string()).map_err(|e| bad(format!("output {j}: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let inf = |o: Option<f64>| o.unwrap_or(f64::INFINITY);
        let model = FitModel {
            observation_names: f.observation_names,
            action_names: f.action_names,
            input_map: f.input_map,
            input_margin: inf(f.input_margin),
            action_limits: f.action_limits.into_iter().map(inf).collect(),
            outputs,
        };
        model.check().map_err(bad)?;
        if let Some(h) = stored
            && h != model.content_hash()
        {
            return Err(bad(format!(
                "content hash {h} does not match the content ({}): the file was edited or \
                 damaged; train it again or restore it",
                model.content_hash()
            )));
        }
        Ok(model)
    }

    /// The shapes agree: names, map, limits and outputs.
    pub(crate) fn check(&self) -> Result<(), String> {
        let (n, j) = (self.observation_names.len(), self.action_names.len());
        if self.outputs.len() != j || self.action_limits.len() != j || j == 0 {
            return Err(format!(
                "{} action name(s), {} limit(s) and {} output model(s): they must match",
                j,
                self.action_limits.len(),
                self.outputs.len()
            ));
        }
        if self.input_map.columns != n || self.input_map.parts.iter().any(|p| p.column >= n) {
            return Err(format!(
                "the input map reads {} column(s) where the file names {n}",
                self.input_map.columns
            ));
        }
        let (inputs, layers) = (self.input_map.inputs(), self.outputs[0].layers());
        if let Some(o) = self
            .outputs
            .iter()
            .find(|o| o.inputs() != inputs || o.layers() != layers)
        {
            return Err(format!(
                "an output model of {} inputs and {} layers where the map gives {inputs} inputs \
                 and the first model has {layers} layers",
                o.inputs(),
                o.layers()
            ));
        }
        self.policy().map(drop).map_err(|e| e.to_string())
    }

    fn file(&self, content_hash: String) -> File {
        let finite = |v: f64| v.is_finite().then_some(v);
        File {
            format: FORMAT.into(),
            version: VERSION,
            observation_names: self.observation_names.clone(),
            action_names: self.action_names.clone(),
            input_map: self.input_map.clone(),
            input_margin: finite(self.input_margin),
            action_limits: self.action_limits.iter().map(|&l| finite(l)).collect(),
            outputs: self
                .outputs
                .iter()
                .map(|g| serde_json::from_str(&g.to_json()).expect("a model file is JSON"))
                .collect(),
            content_hash,
        }
    }
}

fn hash(f: &File) -> String {
    let mut v = serde_json::to_value(f).expect("a fit model serialises");
    if let Some(o) = v.as_object_mut() {
        o.remove("content_hash");
    }
    let digest = Sha256::digest(v.to_string().as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}
