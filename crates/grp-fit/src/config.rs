//! What `fit` may be told ([`FitConfig`]); the rest it takes from the data.

use grp_core::{GrpConfig, ValidConfig};
use serde::{Deserialize, Serialize};

/// Where each observation column is cut into its positive and negative part.
#[derive(
    Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Center {
    /// At 0: the user's zero (an error coordinate, an angle's cosine) stays meaningful
    /// (default).
    #[default]
    Zero,
    /// At the column's mean over the demonstrations.
    Mean,
}

/// The settings of [`crate::fit`]. The models' inputs (the [`grp_core::InputMap`] of the
/// observations), their output scales (each action's largest magnitude) and the action limits
/// come from the demonstrations; everything else of the learner is `GrpConfig`'s default (the
/// latched layers, segments decided over whole episodes).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FitConfig {
    /// The most layers; merging retires those the data does not need. Default 6.
    pub layers: usize,
    /// Passes over the demonstrations. Default 400.
    pub episodes: usize,
    /// Generator learning rate (scaled units). Default 0.01.
    pub mu: f64,
    /// Switch-detector learning rate. Default 0.01.
    pub mu_rp: f64,
    /// Cost of one switch in the segmentation (scaled squared error). Default 0.01.
    pub switch_penalty: f64,
    /// Episodes between two segmentations. Default 50.
    pub segment_every: usize,
    /// Segmentations. Default 8.
    pub segment_rounds: usize,
    /// Two segments merge when that costs every output at most this share of its error; 0
    /// turns merging off. Default 0.03.
    pub merge_tolerance: f64,
    /// A segment splits when that saves some output this share of its error; 0 turns
    /// splitting off. Default 0.03.
    pub split_tolerance: f64,
    /// Refit episodes of a merge or split candidate. Default 200.
    pub refit_episodes: usize,
    /// Whether the switch detectors are placed where the error is least after training.
    /// Default true.
    pub calibrate_switches: bool,
    /// Whether a constant 1 is an input (the unit has no bias of its own). Default true.
    pub constant_input: bool,
    /// Where signed columns are cut into parts. Default `zero`.
    pub center: Center,
    /// At run time, inputs are clamped at `(1 + input_margin)` times their largest trained
    /// value; `inf` turns the clamp off. Default 0.
    pub input_margin: f64,
    /// Whether an action that sits at its largest magnitude `L` (at `+L` or at `−L`) on at
    /// least 1 % of the rows (and two rows) is treated as saturated there: at such a row a
    /// prediction past the bound counts as no error, since the policy clamps its action at
    /// `±L` anyway (grp-core's `target_min` / `target_max`). The expert's clipped actions then
    /// need no fit of the clip itself. Default true.
    pub saturation: bool,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            layers: 6,
            episodes: 400,
            mu: 1e-2,
            mu_rp: 1e-2,
            switch_penalty: 0.01,
            segment_every: 50,
            segment_rounds: 8,
            merge_tolerance: 0.03,
            split_tolerance: 0.03,
            refit_episodes: 200,
            calibrate_switches: true,
            constant_input: true,
            center: Center::Zero,
            input_margin: 0.0,
            saturation: true,
        }
    }
}

impl FitConfig {
    /// The learner's config for `inputs` inputs, an output scale `target_scale` and the
    /// saturation bounds `(target_min, target_max)`, validated.
    pub fn learner(
        &self,
        inputs: usize,
        target_scale: f64,
        (target_min, target_max): (Option<f64>, Option<f64>),
    ) -> Result<ValidConfig, grp_core::GrpError> {
        GrpConfig {
            layers: self.layers,
            inputs,
            mu: self.mu,
            mu_rp: self.mu_rp,
            episodes: self.episodes,
            target_scale,
            switch_penalty: self.switch_penalty,
            segment_every: self.segment_every,
            segment_rounds: self.segment_rounds,
            merge_tolerance: self.merge_tolerance,
            split_tolerance: self.split_tolerance,
            split_refit_episodes: self.refit_episodes,
            calibrate_switches: self.calibrate_switches,
            target_min,
            target_max,
            ..GrpConfig::default()
        }
        .validate()
    }

    /// Checks every setting (the learner's ranges, the margin).
    pub fn validate(&self) -> Result<(), String> {
        self.learner(1, 1.0, (None, None))
            .map_err(|e| e.to_string())?;
        if self.input_margin.is_nan() || self.input_margin < 0.0 {
            return Err(format!(
                "input_margin = {}: give a value >= 0 (inf: no clamp)",
                self.input_margin
            ));
        }
        Ok(())
    }
}
