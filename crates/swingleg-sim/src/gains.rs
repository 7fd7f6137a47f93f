//! The target controller's gains (`docs/spec.md#target-controller`), below the scenario that
//! holds them and the controller that uses them.

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// Gains of the target controller. Defaults are the paper's Table I.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerGains {
    /// Hip proportional gain on α_tgt − α, N·m/rad. Default 110.
    pub kp: f64,
    /// Hip derivative gain on α̇, N·m·s/rad. Default 8.5.
    pub kd: f64,
    /// Knee flexion gain on min(α̇, 0) (Phase 1), N·m·s/rad. Default 23.
    pub k1: f64,
    /// Knee hold gain. N·m·s/rad in the damping branch −k2 Φ̇_k; the extension-braking branch
    /// −k2 Φ̇_k (α − α_tgt)(Φ̇_k + α̇) uses the same number (units N·m·s³/rad³). Default 4.
    pub k2: f64,
    /// Knee stop gain on α_thr − α, N·m/rad. Default 250.
    pub k_stp: f64,
    /// α̇_max in the stop term's factor (1 − α̇/α̇_max), rad/s; must be > 0. Default 10.
    pub alpha_rate_max_rad_s: f64,
    /// Knee extension gain on l0 − l (Phase 4), N·m/m. Default 200.
    pub k_ext: f64,
    /// Δα_thr, degrees: α_thr = α_tgt + Δα_thr ends Phase 2. Default 8.
    pub delta_alpha_thr_deg: f64,
    /// l_clr, m: Phase 1 ends when l < l0 − l_clr. Default 0.05.
    pub clearance_m: f64,
}

impl Default for ControllerGains {
    fn default() -> Self {
        Self {
            kp: 110.0,
            kd: 8.5,
            k1: 23.0,
            k2: 4.0,
            k_stp: 250.0,
            alpha_rate_max_rad_s: 10.0,
            k_ext: 200.0,
            delta_alpha_thr_deg: 8.0,
            clearance_m: 0.05,
        }
    }
}

/// Largest gain accepted (`kp`, `kd`, `k1`, `k2`, `k_stp`, `k_ext`, each in its own unit):
/// 10⁵, 400 times the largest default (250). Issue 14: `kp = 1e300` passed and ended in a
/// divergence with a hint about the learner.
pub const MAX_GAIN: f64 = 1e5;
/// Largest angular rate accepted (velocity ranges, `alpha_rate_max_rad_s`), rad/s: the bound
/// of `grp simulate`'s velocity flags.
pub const MAX_RATE_RAD_S: f64 = 100.0;

impl ControllerGains {
    /// Δα_thr in radians.
    #[inline]
    pub fn delta_alpha_thr_rad(&self) -> f64 {
        self.delta_alpha_thr_deg.to_radians()
    }

    /// Checks every gain: finite and ≥ 0, α̇_max > 0, clearance in [0, l0).
    pub fn validate(&self, full_length_m: f64) -> Result<(), SimError> {
        let nonneg = [
            ("gains.kp", self.kp),
            ("gains.kd", self.kd),
            ("gains.k1", self.k1),
            ("gains.k2", self.k2),
            ("gains.k_stp", self.k_stp),
            ("gains.k_ext", self.k_ext),
            ("gains.delta_alpha_thr_deg", self.delta_alpha_thr_deg),
        ];
        for (name, value) in nonneg {
            if !value.is_finite() || value < 0.0 {
                return Err(SimError::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite and >= 0 (defaults: the paper's Table I, in \
                             docs/spec.md#target-controller)"
                        .into(),
                });
            }
        }
        for (name, value, default) in [
            ("gains.kp", self.kp, 110.0),
            ("gains.kd", self.kd, 8.5),
            ("gains.k1", self.k1, 23.0),
            ("gains.k2", self.k2, 4.0),
            ("gains.k_stp", self.k_stp, 250.0),
            ("gains.k_ext", self.k_ext, 200.0),
        ] {
            crate::plant::at_most(
                name,
                value,
                MAX_GAIN,
                &format!("in its unit (default {default}; Table I)"),
            )?;
        }
        crate::plant::at_most(
            "gains.delta_alpha_thr_deg",
            self.delta_alpha_thr_deg,
            90.0,
            "degrees (default 8)",
        )?;
        crate::plant::positive(
            "gains.alpha_rate_max_rad_s",
            self.alpha_rate_max_rad_s,
            "an angular rate in rad/s (it divides α̇ in the stop term)",
        )?;
        crate::plant::at_most(
            "gains.alpha_rate_max_rad_s",
            self.alpha_rate_max_rad_s,
            MAX_RATE_RAD_S,
            "rad/s (default 10)",
        )?;
        if !self.clearance_m.is_finite()
            || self.clearance_m < 0.0
            || self.clearance_m >= full_length_m
        {
            return Err(SimError::InvalidParameter {
                name: "gains.clearance_m",
                value: self.clearance_m,
                reason: format!(
                    "must be finite, >= 0 and below the straight-leg length {full_length_m} m"
                ),
            });
        }
        Ok(())
    }
}
