//! Hyper-parameters: plain serde data with documented defaults, validated once into [`ValidConfig`].

use serde::{Deserialize, Serialize};

use crate::GrpError;

/// Which gradient formulas the learner uses.
#[derive(
    Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum GradientRule {
    /// The exact derivatives of the multiplicative unit (default):
    /// `∂G/∂W_ii = x_i exp(s_i)`, `∂G/∂W_ij = T_i x_j` (j ≠ i), with `T_i = W_ii x_i exp(s_i)`.
    #[default]
    Exact,
    /// The formulas as printed in the paper: `∂G/∂W_ii = G / W_ii`, `∂G/∂W_ij = G x_j`
    /// (same for the RP with `b`). They put the whole sum `G = Σ_i T_i` where only the i-th term
    /// `T_i` belongs: `W_ij` (row i) enters `G` only through `T_i`, so the other n−1 terms
    /// contribute nothing to its derivative. They are exact only when a single term is non-zero
    /// (e.g. n = 1, or all inputs but one zero), and `G / W_ii` is singular at `W_ii = 0` (the
    /// learner then reports [`GrpError::NonFinite`]). Kept for comparison only.
    Paper,
}

/// How the RP activations `b^k` become the responsibilities `π^k` that weight the generators.
///
/// In every rule the RP is trained towards the reference responsibility
/// `r_RP = softmax_k(−γ |e_G^k|)` with rate `mu_rp` and the same L2 term `λ`.
#[derive(
    Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum ResponsibilityRule {
    /// The paper's rule: `π^k = σ(w b^k)` for each layer independently; output
    /// `Σ_k G^k π^k`. Loss per layer `J_RP^k = ½((r_RP^k − π^k)² + λ Σ R²)`, so
    /// `−∂J_RP^k/∂R = (r_RP^k − π^k) w π^k (1 − π^k) ∂b^k/∂R − λ R`. The π need not sum to one.
    Sigmoid,
    /// Sigmoids trained exactly as in [`ResponsibilityRule::Sigmoid`] (same loss), but the
    /// output uses them normalised: `π̂^k = σ(w b^k) / Σ_l σ(w b^l)` (computed in log space, so it
    /// is defined even when every sigmoid underflows), output `Σ_k G^k π̂^k`. The targets
    /// `r_RP` sum to one, so the trained sigmoids approximate a partition of unity already; the
    /// normalisation removes the residual at inference.
    NormalisedSigmoid,
    /// A softmax over the layers (default): `π = softmax_k(w b^k)`, output `Σ_k G^k π^k`. Loss: the
    /// cross-entropy `J_RP = −Σ_k r_RP^k ln π^k + ½ λ Σ_k Σ (R^k)²` (the natural loss of a softmax,
    /// as in Jacobs et al.'s mixtures of experts), so
    /// `−∂J_RP/∂R^k = w (r_RP^k − π^k) ∂b^k/∂R^k − λ R^k`.
    #[default]
    Softmax,
    /// Responsibilities with memory, left to right (requires [`ReferenceRule::Segments`]): one
    /// layer `c` is in charge at a time, `π = onehot(c)`, output `G^c`. A swing starts with
    /// `c = 0`; at each step, layer `c + 1` takes over when its switch detector says so,
    /// `σ(w b^{c+1}) > ½`, and `c` never goes back within the swing. The RP of layer k ≥ 1 is
    /// trained as a logistic classifier of "layer k has taken over" on the samples of segments
    /// k − 1 (target 0) and k (target 1): loss `J_RP^k = −r ln σ^k − (1 − r) ln(1 − σ^k) + ½ λ Σ
    /// (R^k)²`, so `−∂J_RP^k/∂R^k = w (r − σ^k) ∂b^k/∂R^k − λ R^k`; RP 0 is never used. Per-swing
    /// prediction treats its rows as one swing in time order from its start.
    Latched,
}

/// How the reference responsibilities `r_RP` — which layer each sample trains, and what the
/// RPs learn to predict — are decided.
#[derive(
    Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceRule {
    /// The paper's rule, step by step: `r_RP = softmax_k(−γ |e_G^k|)`, γ annealed by β.
    PerStep,
    /// Over whole sequences (default): each training sequence (a swing) is cut into segments
    /// labelled 0, 1, 2, … in time order, `r_RP = onehot(label)`. The labels start as m equal
    /// time bins and are re-decided every `segment_every` episodes, `segment_rounds` times, by
    /// dynamic programming: the labelling that minimises `Σ_t (r_t − G^{l_t}(x_t))² +
    /// switch_penalty · (number of switches)` (scaled units) over labellings that start at 0 and
    /// only ever advance by one, a sequence free to end before the last label (hard EM). Each
    /// generator is thus trained on whole segments and specialises; labels the data does not
    /// need are never reached (retired).
    #[default]
    Segments,
}

/// Input normalisation applied before the units (part of the saved model).
#[derive(
    Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum InputNormalisation {
    /// Inputs used as given (the paper).
    None,
    /// Per-input scale = max |x_i| over the training data (1 if that is 0), fitted once at
    /// training start; the units see `x_i / scale_i`. Keeps every input in [−1, 1], so the
    /// exponents `s_i` stay of the order of the weights (default).
    #[default]
    MaxAbs,
}

/// All hyper-parameters of a GRP model and its training.
///
/// Defaults are the best recipe of the project's study (`docs/reproduction.md`): segment
/// references with latched responsibilities, input normalisation `maxabs`, μ = 3e-3,
/// μ_RP = 1e-2, the rest as in the paper recipe (`docs/spec.md#paper-recipe`).
/// [`GrpConfig::per_step`] is the previous recipe (per-step references, a softmax over the RP
/// outputs, μ = 3e-4, μ_RP = 1e-3) and
/// [`GrpConfig::paper`] the paper's (sigmoid RPs, raw inputs, μ = 1e-5, μ_RP = 1e-2),
/// both kept selectable for comparison.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GrpConfig {
    /// Number of layers m (generator + RP pairs), ≥ 1. Default 1.
    pub layers: usize,
    /// Input width n, ≥ 1. Default 8 (the features of `docs/spec.md#features`).
    pub inputs: usize,
    /// Generator learning rate μ (dimensionless, per sample); layer k steps with `r_RP^k μ`.
    /// Default 3e-3 (the per-step recipe: 3e-4; the paper's: 1e-5).
    pub mu: f64,
    /// RP learning rate μ_RP (dimensionless, per sample). Default 1e-2 (the per-step recipe:
    /// 1e-3; the paper's: 1e-2).
    pub mu_rp: f64,
    /// L2 regularisation λ on both generator and RP weights (dimensionless). Default 1e-7.
    pub lambda: f64,
    /// Initial sharpness γ_0 of the reference responsibility `softmax(−γ|e_G|)`, in 1 / (scaled
    /// target unit), i.e. per `target_scale` N·m. Default 1. Used only by the `per_step`
    /// reference: under `segments` (the default) each sample is credited to its segment's layer
    /// and γ plays no part (nor do `beta` and `gamma_max`).
    pub gamma0: f64,
    /// Growth factor β: `γ ← β γ` after each episode (dimensionless, ≥ 1). Default 1.01.
    /// β > 1 anneals the reference responsibilities from soft (every layer learns from every
    /// sample, which lets layers that started apart all make progress) to nearly one-hot (each
    /// sample is credited to the best layer, which makes the layers specialise). `per_step`
    /// reference only, as `gamma0`.
    pub beta: f64,
    /// Optional cap on γ (same unit as `gamma0`); `None` (default) = the paper, uncapped.
    /// `per_step` reference only, as `gamma0`.
    pub gamma_max: Option<f64>,
    /// Sigmoid slope w in `π = σ(w b)` (dimensionless, > 0). Default 1.
    pub rp_slope: f64,
    /// Standard deviation of the initial weights, `N(0, init_std²)` (dimensionless), each layer
    /// its own seeded draw. Default 0.1. Must be > 0 when `layers > 1` (layers must start apart).
    pub init_std: f64,
    /// Number of training episodes (passes over the data). Default 1000.
    pub episodes: usize,
    /// Target scale in physical units (N·m for torques): targets are divided by it before
    /// learning and outputs multiplied back. Default 100.
    pub target_scale: f64,
    /// Input normalisation. Default `maxabs` (the paper's recipe: `none`).
    pub input_normalisation: InputNormalisation,
    /// Gradient formulas. Default `exact`.
    pub gradient: GradientRule,
    /// Responsibility rule. Default `latched` (the per-step recipe: `softmax`; the paper's:
    /// `sigmoid`).
    pub responsibility: ResponsibilityRule,
    /// Shuffle the order of the sequences each episode (seeded). Default true.
    pub shuffle: bool,
    /// Reference rule. Default `segments` (the paper's: `per_step`).
    pub reference: ReferenceRule,
    /// Cost of one segment switch in the segmentation (`segments` only), in scaled target units
    /// squared (`(N·m / target_scale)²` summed over steps), ≥ 0. Default 0.01.
    pub switch_penalty: f64,
    /// Episodes between two segmentations (`segments` only), ≥ 1. Default 50.
    pub segment_every: usize,
    /// How many times the segments are re-decided (`segments` only); after the last round they
    /// stay fixed. Default 8.
    pub segment_rounds: usize,
    /// At the end of training, put each switch detector's boundary where the latched
    /// controller's torque error on the training sequences is least, along its trained
    /// direction or a single input (`latched` rule only; the generators stay as trained; see
    /// [`Trainer::calibrate_switches`]). Default true. Model files write it only when false,
    /// so a model file of grp 0.2 (which lacks the key) keeps its content hash.
    ///
    /// [`Trainer::calibrate_switches`]: crate::Trainer::calibrate_switches
    pub calibrate_switches: bool,
    /// Retiring layers the data does not need (`segments` only): after the last segmentation,
    /// two neighbouring segments are merged into one layer when one generator, refitted on both,
    /// adds at most this fraction of the training squared error, cheapest merge first, until no
    /// merge is that cheap (see [`Trainer::merge_layers`]). A retired layer is never reached
    /// (its switch detector's intercept is [`RETIRED_BIAS`]). In [0, 1], 0 = off. Default 0.03.
    /// Model files write it only when not 0 (a file without it, as of grp 0.2, means 0).
    ///
    /// [`Trainer::merge_layers`]: crate::Trainer::merge_layers
    /// [`RETIRED_BIAS`]: crate::RETIRED_BIAS
    pub merge_tolerance: f64,
    /// Splitting segments that hold two laws (`segments` only): after the merge, each segment
    /// is tried as two, cut at the half of every sequence's run and refined by hard EM between
    /// two refitted generators; the split is made when it saves more than this fraction of the
    /// training squared error, while a retired layer is free (see [`Trainer::split_layers`]).
    /// In [0, 1], 0 = off. Default 0 (off): on the default demonstrations it finds the target
    /// controller's phases 3 and 4 but the switch between them is not where the phase changes,
    /// and it imitates worse (`docs/reproduction.md`, "Splitting segments"). Model files write it
    /// only when not 0 (a file without it, written before splitting existed, means 0).
    ///
    /// [`Trainer::split_layers`]: crate::Trainer::split_layers
    pub split_tolerance: f64,
    /// Episodes of each refit in the split search (`split_tolerance` > 0; fewer when
    /// `episodes` is smaller), ≥ 1. Default 200: enough for two halves' generators to move
    /// apart, short beside the training. Longer refits judge a cut more as the training would
    /// (on the default demonstrations, 200-episode refits make the knee prefer a cut inside
    /// phase 3 to the 3 | 4 change, 1000-episode refits the change; `docs/reproduction.md`,
    /// "The split's refit length"), at a cost of 7 refits per live segment and learner. Model
    /// files write it only when not 200 (a file without it, written before it was a setting,
    /// means 200).
    pub split_refit_episodes: usize,
    /// The target's lower saturation bound, physical units, or `None` (default): none. A
    /// sample whose target is at or below it is fitted one-sidedly: a prediction further below
    /// counts as no error, as for an actuator that saturates there (a policy clamps its action
    /// at the bound, so any prediction past it acts the same). Everywhere an error is measured
    /// (the training step, the segmentation, merging, splitting, calibration and the fit
    /// report) the residual is [`GrpConfig::residual`]. Model files write it only when set.
    pub target_min: Option<f64>,
    /// The target's upper saturation bound, physical units, or `None` (default): as
    /// `target_min`, above. Model files write it only when set.
    pub target_max: Option<f64>,
}

impl Default for GrpConfig {
    fn default() -> Self {
        Self {
            layers: 1,
            inputs: 8,
            mu: 3e-3,
            mu_rp: 1e-2,
            lambda: 1e-7,
            gamma0: 1.0,
            beta: 1.01,
            gamma_max: None,
            rp_slope: 1.0,
            init_std: 0.1,
            episodes: 1000,
            target_scale: 100.0,
            input_normalisation: InputNormalisation::MaxAbs,
            gradient: GradientRule::Exact,
            responsibility: ResponsibilityRule::Latched,
            shuffle: true,
            reference: ReferenceRule::Segments,
            switch_penalty: 0.01,
            segment_every: 50,
            segment_rounds: 8,
            calibrate_switches: true,
            merge_tolerance: 0.03,
            split_tolerance: 0.0,
            split_refit_episodes: SPLIT_REFIT_EPISODES,
            target_min: None,
            target_max: None,
        }
    }
}

/// The default [`GrpConfig::split_refit_episodes`].
pub const SPLIT_REFIT_EPISODES: usize = 200;

impl GrpConfig {
    /// The project's defaults before segment references (grp 0.1): per-step reference
    /// responsibilities and a softmax over the RP outputs, the rest as [`GrpConfig::default`].
    /// Kept as a named recipe for comparison.
    pub fn per_step() -> Self {
        Self {
            mu: 3e-4,
            mu_rp: 1e-3,
            reference: ReferenceRule::PerStep,
            responsibility: ResponsibilityRule::Softmax,
            merge_tolerance: 0.0,
            split_tolerance: 0.0,
            ..Self::default()
        }
    }

    /// True when the configuration uses only what model files of format version 1 could say
    /// (no segment references, no latched responsibilities, no target bounds).
    pub fn is_v1(&self) -> bool {
        self.reference == ReferenceRule::PerStep
            && self.responsibility != ResponsibilityRule::Latched
            && self.target_min.is_none()
            && self.target_max.is_none()
    }

    /// The residual `t − g` of a prediction `g` of the target `t`, both in units of `unit`
    /// physical units (1 for physical, `target_scale` for scaled), with the saturation bounds
    /// `target_min` / `target_max`: 0 where `t` is at a bound and `g` is past it on the same
    /// side. Exactly `t − g` without bounds.
    #[inline]
    pub fn residual(&self, t: f64, g: f64, unit: f64) -> f64 {
        let e = t - g;
        match (self.target_min, self.target_max) {
            (None, None) => e,
            (lo, hi) => {
                let past_hi = hi.is_some_and(|h| t * unit >= h && e < 0.0);
                let past_lo = lo.is_some_and(|l| t * unit <= l && e > 0.0);
                if past_hi || past_lo { 0.0 } else { e }
            }
        }
    }

    /// The paper's recipe, as far as the paper gives one: independent sigmoid RPs, raw inputs,
    /// and the rates of `docs/spec.md#paper-recipe` (μ = 1e-5, μ_RP = 1e-2, λ = 1e-7,
    /// γ_0 = 1, β = 1.01, weights N(0, 0.1²), target scale 100 N·m, 1000 episodes), exact
    /// gradients. Set `gradient = GradientRule::Paper` on top of it for the printed formulas.
    pub fn paper() -> Self {
        Self {
            mu: 1e-5,
            mu_rp: 1e-2,
            input_normalisation: InputNormalisation::None,
            responsibility: ResponsibilityRule::Sigmoid,
            reference: ReferenceRule::PerStep,
            merge_tolerance: 0.0,
            split_tolerance: 0.0,
            ..Self::default()
        }
    }
}

/// A [`GrpConfig`] that passed [`GrpConfig::validate`]. The only way to build a model or trainer.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidConfig(GrpConfig);

impl ValidConfig {
    /// The validated configuration.
    pub fn config(&self) -> &GrpConfig {
        &self.0
    }
}

impl std::ops::Deref for ValidConfig {
    type Target = GrpConfig;
    fn deref(&self) -> &GrpConfig {
        &self.0
    }
}

impl TryFrom<GrpConfig> for ValidConfig {
    type Error = GrpError;
    fn try_from(c: GrpConfig) -> Result<Self, GrpError> {
        c.validate()
    }
}

fn bad(field: &'static str, value: impl std::fmt::Display, reason: &str) -> GrpError {
    GrpError::InvalidConfig {
        field,
        value: value.to_string(),
        reason: reason.to_owned(),
    }
}

fn finite_in(field: &'static str, v: f64, ok: bool, reason: &str) -> Result<(), GrpError> {
    if v.is_finite() && ok {
        Ok(())
    } else {
        Err(bad(field, v, reason))
    }
}

impl GrpConfig {
    /// Checks every field once; the error names the field and its valid range.
    pub fn validate(&self) -> Result<ValidConfig, GrpError> {
        if self.layers == 0 {
            return Err(bad("layers", self.layers, "must be at least 1"));
        }
        if self.inputs == 0 {
            return Err(bad("inputs", self.inputs, "must be at least 1"));
        }
        finite_in(
            "mu",
            self.mu,
            self.mu >= 0.0,
            "must be finite and ≥ 0 (try 1e-5)",
        )?;
        finite_in(
            "mu_rp",
            self.mu_rp,
            self.mu_rp >= 0.0,
            "must be finite and ≥ 0 (try 1e-2)",
        )?;
        finite_in(
            "lambda",
            self.lambda,
            self.lambda >= 0.0,
            "must be finite and ≥ 0 (try 1e-7)",
        )?;
        finite_in(
            "gamma0",
            self.gamma0,
            self.gamma0 > 0.0,
            "must be finite and > 0 (try 1)",
        )?;
        finite_in(
            "beta",
            self.beta,
            self.beta >= 1.0,
            "must be finite and ≥ 1 (try 1.01)",
        )?;
        if let Some(g) = self.gamma_max {
            finite_in(
                "gamma_max",
                g,
                g >= self.gamma0,
                "must be finite and ≥ gamma0, or absent for no cap",
            )?;
        }
        finite_in(
            "rp_slope",
            self.rp_slope,
            self.rp_slope > 0.0,
            "must be finite and > 0 (try 1)",
        )?;
        finite_in(
            "init_std",
            self.init_std,
            self.init_std >= 0.0,
            "must be finite and ≥ 0 (try 0.1)",
        )?;
        if self.layers > 1 && self.init_std <= 0.0 {
            return Err(bad(
                "init_std",
                self.init_std,
                "must be > 0 when layers > 1: layers started equal stay equal (try 0.1)",
            ));
        }
        finite_in(
            "target_scale",
            self.target_scale,
            self.target_scale > 0.0,
            "must be finite and > 0 (the torque scale in N·m; try 100)",
        )?;
        finite_in(
            "switch_penalty",
            self.switch_penalty,
            self.switch_penalty >= 0.0,
            "must be finite and ≥ 0 (try 0.01)",
        )?;
        finite_in(
            "merge_tolerance",
            self.merge_tolerance,
            (0.0..=1.0).contains(&self.merge_tolerance),
            "must be finite and in [0, 1], a fraction of the training squared error (0 = off)",
        )?;
        finite_in(
            "split_tolerance",
            self.split_tolerance,
            (0.0..=1.0).contains(&self.split_tolerance),
            "must be finite and in [0, 1], a fraction of the training squared error (0 = off)",
        )?;
        if self.segment_every == 0 {
            return Err(bad("segment_every", 0, "must be at least 1 (try 50)"));
        }
        if self.split_refit_episodes == 0 {
            return Err(bad(
                "split_refit_episodes",
                0,
                "must be at least 1 (try 200)",
            ));
        }
        for (field, bound) in [
            ("target_min", self.target_min),
            ("target_max", self.target_max),
        ] {
            if let Some(b) = bound {
                finite_in(
                    field,
                    b,
                    true,
                    "must be finite (a saturation bound in physical units), or absent for none",
                )?;
            }
        }
        if let (Some(lo), Some(hi)) = (self.target_min, self.target_max)
            && lo >= hi
        {
            return Err(bad(
                "target_min",
                lo,
                &format!("must be below target_max ({hi})"),
            ));
        }
        if self.responsibility == ResponsibilityRule::Latched
            && self.reference != ReferenceRule::Segments
        {
            return Err(bad(
                "responsibility",
                "latched",
                "needs reference = \"segments\" (its switch detectors learn the segment \
                 boundaries); with reference = \"per_step\" use \"softmax\"",
            ));
        }
        Ok(ValidConfig(self.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::GrpConfig;

    #[test]
    fn the_residual_is_one_sided_only_at_a_bound() {
        let free = GrpConfig::default();
        assert_eq!(free.residual(1.0, 3.0, 1.0), -2.0);
        let c = GrpConfig {
            target_min: Some(-2.0),
            target_max: Some(4.0),
            ..GrpConfig::default()
        };
        // At the upper bound: past it no error, short of it the usual one.
        assert_eq!(c.residual(4.0, 5.0, 1.0), 0.0);
        assert_eq!(c.residual(4.0, 3.0, 1.0), 1.0);
        // At the lower bound, mirrored; inside the bounds, always the usual one.
        assert_eq!(c.residual(-2.0, -3.0, 1.0), 0.0);
        assert_eq!(c.residual(-2.0, -1.0, 1.0), -1.0);
        assert_eq!(c.residual(1.0, 5.0, 1.0), -4.0);
        // Scaled units: the bounds are physical, the values in units of `unit`.
        assert_eq!(c.residual(0.04, 0.05, 100.0), 0.0);
        assert!((c.residual(0.03, 0.05, 100.0) + 0.02).abs() < 1e-15);
        let bad = GrpConfig {
            target_min: Some(4.0),
            ..c.clone()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("target_max")
        );
        let nan = GrpConfig {
            target_max: Some(f64::NAN),
            ..c
        };
        assert!(
            nan.validate()
                .unwrap_err()
                .to_string()
                .contains("target_max")
        );
    }
}
