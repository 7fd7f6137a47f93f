//! Trained models stepped in closed loop, one observation at a time ([`Policy`]).
//!
//! A policy holds J models (one per action dimension) that read the same inputs, optionally
//! made from a raw observation by an [`InputMap`]; each step clamps the inputs at their largest
//! trained value (times `1 + input_margin`) so that no exponent of the unit grows without bound
//! outside the demonstrated states, runs every model's forward pass (O(1) per step: the latched
//! layer in charge is the only memory), and clamps each action to its limit. Inside the trained
//! range and the limits it is the models as they are, bit for bit.

use serde::{Deserialize, Serialize};

use crate::GrpError;
use crate::model::{Grp, LayerValues};

/// Which side of its centre an input part keeps.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Sign {
    /// `max(0, x − c)`.
    Positive,
    /// `max(0, c − x)`.
    Negative,
}

/// One input of the models: the positive or negative part of an observation column about a
/// centre.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InputPart {
    /// The observation column (0-based).
    pub column: usize,
    /// The side kept.
    pub sign: Sign,
    /// The centre the part is measured from.
    pub center: f64,
}

/// How a raw observation of `columns` values becomes the models' non-negative inputs: each
/// [`InputPart`] in order, then a constant 1 when `constant` is set (the unit has no bias term
/// of its own: with a constant input, `W_cc exp(Σ_j W_cj x_j)` is one).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InputMap {
    /// Observation columns n.
    pub columns: usize,
    /// The parts, in input order.
    pub parts: Vec<InputPart>,
    /// Whether a constant 1 follows the parts.
    pub constant: bool,
}

impl InputMap {
    /// The models' input count.
    pub fn inputs(&self) -> usize {
        self.parts.len() + usize::from(self.constant)
    }

    /// Writes the inputs of `observation` (length `columns`) into `out`.
    pub fn apply(&self, observation: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.parts.iter().map(|p| {
            let d = observation[p.column] - p.center;
            match p.sign {
                Sign::Positive => d.max(0.0),
                Sign::Negative => (-d).max(0.0),
            }
        }));
        if self.constant {
            out.push(1.0);
        }
    }
}

/// A failed step: which model (action dimension), or `None` for the observation itself.
#[derive(Debug, thiserror::Error)]
#[error("{}{source}", .output.map(|j| format!("output {j}: ")).unwrap_or_default())]
pub struct StepError {
    /// The model that failed, `None` when the observation was refused.
    pub output: Option<usize>,
    /// What went wrong.
    pub source: Box<GrpError>,
}

/// J trained models driving a system step by step (see the module doc).
#[derive(Clone, Debug)]
pub struct Policy {
    models: Vec<Grp>,
    map: Option<InputMap>,
    clamp: Vec<Vec<f64>>,
    limits: Vec<f64>,
    values: Vec<LayerValues>,
    x: Vec<f64>,
    clamped: Vec<f64>,
    action: Vec<f64>,
}

impl Policy {
    /// A policy of `models` (all with the same inputs; with `map`, its [`InputMap::inputs`]),
    /// inputs clamped at `(1 + input_margin)` times each model's input scale (∞: no clamp),
    /// action j limited to `±limits[j]` (∞: no limit).
    ///
    /// Errors: [`GrpError::InvalidData`] when there is no model, the input counts or the
    /// limits do not match, or a margin or limit is negative or NaN.
    pub fn new(
        models: Vec<Grp>,
        map: Option<InputMap>,
        input_margin: f64,
        limits: Vec<f64>,
    ) -> Result<Policy, GrpError> {
        let bad = |reason: String| GrpError::InvalidData {
            sequence: None,
            reason,
        };
        let Some(first) = models.first() else {
            return Err(bad("a policy needs at least one model".into()));
        };
        let n = map.as_ref().map_or(first.inputs(), InputMap::inputs);
        if let Some(m) = models.iter().find(|m| m.inputs() != n) {
            return Err(bad(format!(
                "every model of a policy reads the same {n} inputs; one reads {}",
                m.inputs()
            )));
        }
        if limits.len() != models.len() {
            return Err(bad(format!(
                "{} action limit(s) for {} model(s)",
                limits.len(),
                models.len()
            )));
        }
        if input_margin.is_nan()
            || input_margin < 0.0
            || limits.iter().any(|l| l.is_nan() || *l <= 0.0)
        {
            return Err(bad(format!(
                "input margin {input_margin} and limits {limits:?}: give a margin >= 0 and \
                 limits > 0 (inf turns either off)"
            )));
        }
        let clamp = models
            .iter()
            .map(|m| {
                m.input_scale()
                    .iter()
                    .map(|s| s * (1.0 + input_margin))
                    .collect()
            })
            .collect();
        Ok(Policy {
            values: models.iter().map(LayerValues::for_model).collect(),
            action: vec![0.0; models.len()],
            x: Vec::with_capacity(n),
            clamped: vec![0.0; n],
            models,
            map,
            clamp,
            limits,
        })
    }

    /// Starts a new episode: the layer in charge goes back to the first.
    pub fn reset(&mut self) {
        for v in &mut self.values {
            v.reset();
        }
    }

    /// The observations a step takes: the map's columns, or the models' inputs.
    pub fn observation_dim(&self) -> usize {
        self.map
            .as_ref()
            .map_or(self.models[0].inputs(), |m| m.columns)
    }

    /// The action for `observation`, as the next step of the episode since the last reset.
    ///
    /// Errors: the observation's length or a non-finite value (`output: None`), or a model's
    /// forward pass (overflow: the policy was driven far outside its trained states).
    pub fn step(&mut self, observation: &[f64]) -> Result<&[f64], StepError> {
        let refuse = |reason: String| StepError {
            output: None,
            source: Box::new(GrpError::InvalidData {
                sequence: None,
                reason,
            }),
        };
        if observation.len() != self.observation_dim() {
            return Err(refuse(format!(
                "an observation of {} value(s) where the policy reads {}",
                observation.len(),
                self.observation_dim()
            )));
        }
        if let Some(i) = observation.iter().position(|v| !v.is_finite()) {
            return Err(refuse(format!(
                "observation value {i} is {}: give finite values",
                observation[i]
            )));
        }
        let x: &[f64] = match &self.map {
            Some(map) => {
                map.apply(observation, &mut self.x);
                &self.x
            }
            None => observation,
        };
        for (j, model) in self.models.iter().enumerate() {
            for ((c, &xi), &m) in self.clamped.iter_mut().zip(x).zip(&self.clamp[j]) {
                *c = if xi > m { m } else { xi };
            }
            model
                .forward(&self.clamped, &mut self.values[j])
                .map_err(|source| StepError {
                    output: Some(j),
                    source: Box::new(source),
                })?;
            let l = self.limits[j];
            self.action[j] = self.values[j].total.clamp(-l, l);
        }
        Ok(&self.action)
    }

    /// The layer in charge now (of the first model; models segmented together switch
    /// together): the latched layer, or under the other rules the most responsible one.
    pub fn layer(&self) -> usize {
        let (model, v) = (&self.models[0], &self.values[0]);
        if model.config().responsibility == crate::ResponsibilityRule::Latched {
            v.latched
        } else {
            // The first of the largest, as `Iterator::max_by` would give the last.
            v.responsibility
                .iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |best, (k, &p)| {
                    if p > best.1 { (k, p) } else { best }
                })
                .0
        }
    }

    /// The first model's responsibilities at the last step.
    pub fn responsibility(&self) -> &[f64] {
        &self.values[0].responsibility
    }

    /// Every model's per-layer values at the last step.
    pub fn values(&self) -> &[LayerValues] {
        &self.values
    }

    /// The models, one per action dimension.
    pub fn models(&self) -> &[Grp] {
        &self.models
    }

    /// The input map, if the policy reads raw observations.
    pub fn input_map(&self) -> Option<&InputMap> {
        self.map.as_ref()
    }
}
