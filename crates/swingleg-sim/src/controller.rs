//! The target swing-leg controller ("the brain", `docs/spec.md#target-controller`): a latched
//! four-phase machine and the torque terms it switches on.

use serde::{Deserialize, Serialize};

use crate::control::{Controller, Observation};
use crate::error::ControlError;
use crate::gains::ControllerGains;
use crate::plant::Kinematics;
use crate::scenario::{InitialCondition, Scenario};
use crate::state::{State, Torque};

/// The target controller's phase. Latched: it only ever moves forward within a swing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Phase {
    /// Phase 1: flex the knee (τ_flex) while the leg swings forward.
    Flex = 1,
    /// Phase 2: hold the knee (τ_hold) once the foot has cleared (l < l0 − l_clr).
    Hold = 2,
    /// Phase 3: stop the forward swing (τ_stop) once α < α_thr.
    Stop = 3,
    /// Phase 4: extend the knee (τ_ext) once the forward swing has stopped (α̇ ≥ 0).
    Extend = 4,
}

impl Phase {
    /// The phase number 1..=4 (the numbering used in logs).
    #[inline]
    pub fn as_u8(self) -> u8 {
        self as u8
    }
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Phase::Flex => "flex",
            Phase::Hold => "hold",
            Phase::Stop => "stop",
            Phase::Extend => "extend",
        })
    }
}

/// The latched phase machine (`docs/spec.md#target-controller`).
///
/// Transitions are checked in order within one [`update`](Self::update), so a state that
/// satisfies several conditions at once passes through several phases in one step:
/// 1→2 when l < l0 − l_clr; 2→3 when α < α_thr = α_tgt + Δα_thr; 3→4 when α̇ ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PhaseMachine {
    phase: Phase,
}

impl Default for PhaseMachine {
    fn default() -> Self {
        Self::new()
    }
}

impl PhaseMachine {
    /// A machine in Phase 1.
    pub fn new() -> Self {
        Self { phase: Phase::Flex }
    }

    /// Back to Phase 1 (start of a swing).
    pub fn reset(&mut self) {
        self.phase = Phase::Flex;
    }

    /// The current phase.
    #[inline]
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Advances the machine on the current kinematics and returns the phase to use now.
    #[inline]
    pub fn update(
        &mut self,
        gains: &ControllerGains,
        alpha_tgt_rad: f64,
        kin: &Kinematics,
        full_length_m: f64,
    ) -> Phase {
        if self.phase == Phase::Flex && kin.leg_length_m < full_length_m - gains.clearance_m {
            self.phase = Phase::Hold;
        }
        if self.phase == Phase::Hold
            && kin.leg_angle_rad < alpha_tgt_rad + gains.delta_alpha_thr_rad()
        {
            self.phase = Phase::Stop;
        }
        if self.phase == Phase::Stop && kin.leg_angle_rate_rad_s >= 0.0 {
            self.phase = Phase::Extend;
        }
        self.phase
    }
}

/// Every term of the target controller's torque at one instant (N·m), for logs.
///
/// Inactive terms are 0. `knee_nm` = flex + hold + stop + ext;
/// `hip_nm` = `hip_pd_nm` + `hip_comp_nm`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetTerms {
    /// The phase these terms were computed in.
    pub phase: Phase,
    /// τ_flex = k1 min(α̇, 0), Phase 1 only.
    pub knee_flex_nm: f64,
    /// τ_hold, Phases 2–4.
    pub knee_hold_nm: f64,
    /// τ_stop, Phases 3–4.
    pub knee_stop_nm: f64,
    /// τ_ext = k_ext (l0 − l), Phase 4.
    pub knee_ext_nm: f64,
    /// kp (α_tgt − α) − kd α̇.
    pub hip_pd_nm: f64,
    /// −2 (τ_stop + τ_ext): the hip compensates the knee's stop and extension terms.
    pub hip_comp_nm: f64,
    /// Total hip torque.
    pub hip_nm: f64,
    /// Total knee torque.
    pub knee_nm: f64,
}

impl TargetTerms {
    /// The total torque.
    #[inline]
    pub fn torque(&self) -> Torque {
        Torque {
            hip_nm: self.hip_nm,
            knee_nm: self.knee_nm,
        }
    }
}

impl Default for TargetTerms {
    fn default() -> Self {
        Self {
            phase: Phase::Flex,
            knee_flex_nm: 0.0,
            knee_hold_nm: 0.0,
            knee_stop_nm: 0.0,
            knee_ext_nm: 0.0,
            hip_pd_nm: 0.0,
            hip_comp_nm: 0.0,
            hip_nm: 0.0,
            knee_nm: 0.0,
        }
    }
}

/// The target controller's torque terms in a given phase (pure;
/// `docs/spec.md#target-controller`).
///
/// With α, α̇, l from `kin` and α_thr = α_tgt + Δα_thr:
/// - τ_flex = k1 min(α̇, 0) in Phase 1;
/// - τ_hold (Phases 2–4) = −k2 Φ̇_k if Φ̇_k ≤ 0; min(0, −k2 Φ̇_k (α − α_tgt)(Φ̇_k + α̇)) if
///   Φ̇_k > 0 and Φ̇_k > −α̇; 0 otherwise;
/// - τ_stop (Phases 3–4) = −k_stp (α_thr − α)(1 − α̇/α̇_max) while α < α_thr and α̇ < α̇_max,
///   else 0;
/// - τ_ext (Phase 4) = k_ext (l0 − l);
/// - τ_h = kp (α_tgt − α) − kd α̇ − 2 (τ_stop + τ_ext).
#[inline]
pub fn target_terms(
    gains: &ControllerGains,
    phase: Phase,
    alpha_tgt_rad: f64,
    s: &State,
    kin: &Kinematics,
    full_length_m: f64,
) -> TargetTerms {
    let alpha = kin.leg_angle_rad;
    let alpha_rate = kin.leg_angle_rate_rad_s;
    let knee_rate = s.knee_velocity_rad_s;
    let alpha_thr = alpha_tgt_rad + gains.delta_alpha_thr_rad();

    let knee_flex_nm = if phase == Phase::Flex {
        gains.k1 * alpha_rate.min(0.0)
    } else {
        0.0
    };
    let knee_hold_nm = if phase >= Phase::Hold {
        if knee_rate <= 0.0 {
            -gains.k2 * knee_rate
        } else if knee_rate > -alpha_rate {
            (-gains.k2 * knee_rate * (alpha - alpha_tgt_rad) * (knee_rate + alpha_rate)).min(0.0)
        } else {
            0.0
        }
    } else {
        0.0
    };
    let knee_stop_nm =
        if phase >= Phase::Stop && alpha < alpha_thr && alpha_rate < gains.alpha_rate_max_rad_s {
            -gains.k_stp * (alpha_thr - alpha) * (1.0 - alpha_rate / gains.alpha_rate_max_rad_s)
        } else {
            0.0
        };
    let knee_ext_nm = if phase == Phase::Extend {
        gains.k_ext * (full_length_m - kin.leg_length_m)
    } else {
        0.0
    };
    let hip_pd_nm = gains.kp * (alpha_tgt_rad - alpha) - gains.kd * alpha_rate;
    let hip_comp_nm = -2.0 * (knee_stop_nm + knee_ext_nm);
    TargetTerms {
        phase,
        knee_flex_nm,
        knee_hold_nm,
        knee_stop_nm,
        knee_ext_nm,
        hip_pd_nm,
        hip_comp_nm,
        hip_nm: hip_pd_nm + hip_comp_nm,
        knee_nm: knee_flex_nm + knee_hold_nm + knee_stop_nm + knee_ext_nm,
    }
}

/// The target controller as a [`Controller`]: phase machine + [`target_terms`].
#[derive(Clone, Debug)]
pub struct TargetController {
    gains: ControllerGains,
    full_length_m: f64,
    machine: PhaseMachine,
    last: TargetTerms,
}

impl TargetController {
    /// The controller with the scenario's (validated) gains and leg length.
    pub fn new(sc: &Scenario) -> Self {
        Self {
            gains: *sc.gains(),
            full_length_m: sc.full_length_m(),
            machine: PhaseMachine::new(),
            last: TargetTerms::default(),
        }
    }

    /// The gains in use.
    pub fn gains(&self) -> &ControllerGains {
        &self.gains
    }

    /// The terms computed by the last call to `control` (all zero, Phase 1, before any).
    pub fn last_terms(&self) -> &TargetTerms {
        &self.last
    }

    /// Computes the torque for a state directly (updates the phase machine and `last_terms`).
    #[inline]
    pub fn terms(&mut self, alpha_tgt_rad: f64, s: &State, kin: &Kinematics) -> TargetTerms {
        let phase = self
            .machine
            .update(&self.gains, alpha_tgt_rad, kin, self.full_length_m);
        self.last = target_terms(
            &self.gains,
            phase,
            alpha_tgt_rad,
            s,
            kin,
            self.full_length_m,
        );
        self.last
    }
}

impl Controller for TargetController {
    fn reset(&mut self, _ic: &InitialCondition) {
        self.machine.reset();
        self.last = TargetTerms::default();
    }

    #[inline]
    fn control(&mut self, obs: &Observation<'_>) -> Result<Torque, ControlError> {
        Ok(self
            .terms(obs.alpha_tgt_rad, &obs.state, &obs.kinematics)
            .torque())
    }

    fn phase(&self) -> u8 {
        self.machine.phase().as_u8()
    }
}
