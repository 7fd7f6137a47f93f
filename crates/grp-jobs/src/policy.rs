//! A trained hip model and knee model as a swing-leg controller (`docs/spec.md#evaluation`): the
//! references are removed and τ_out = Σ_k G^k π^k of each model drives its joint.

use grp_core::{Grp, GrpError, LayerValues, Policy, StepError};
use serde::{Deserialize, Serialize};
use swingleg_sim::{ControlError, Controller, Observation, Torque};

/// A model that overflows (or turns non-finite) has been driven outside the region where it
/// is defined: the swing ends as diverged. Anything else is a real error.
fn control_error(joint: &str, e: GrpError) -> ControlError {
    let msg = format!("{joint} model: {e}");
    match e {
        GrpError::Overflow { .. } | GrpError::NonFinite { .. } => ControlError::diverged(msg),
        _ => ControlError::msg(msg),
    }
}

/// The per-layer values of both models at one step, for logs.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyStep {
    /// Hip model: G^k, b^k, π^k and the total.
    pub hip: LayerValues,
    /// Knee model: G^k, b^k, π^k and the total.
    pub knee: LayerValues,
}

/// What keeps a learned pair bounded outside the states it was trained on: every input is
/// clamped at `(1 + input_margin)` times the largest value of it in the training data (each
/// model's `maxabs` input scale), so that no exponent of the unit can grow without bound, and each
/// joint's torque is clamped to its limit, as an actuator would. Inside the trained range (and
/// within the limits) the pair is unchanged, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Guard {
    /// Inputs above `(1 + input_margin) ×` their training maximum are clamped there; ≥ 0.
    /// Default [`DEFAULT_INPUT_MARGIN`].
    pub input_margin: f64,
    /// Largest hip torque magnitude, N·m. Default [`DEFAULT_HIP_TORQUE_LIMIT_NM`].
    pub hip_torque_limit_nm: f64,
    /// Largest knee torque magnitude, N·m. Default [`DEFAULT_KNEE_TORQUE_LIMIT_NM`].
    pub knee_torque_limit_nm: f64,
}

/// Default [`Guard::input_margin`] (`docs/disturbances.md`: chosen on validation swings).
pub const DEFAULT_INPUT_MARGIN: f64 = 0.0;
/// Default [`Guard::hip_torque_limit_nm`].
pub const DEFAULT_HIP_TORQUE_LIMIT_NM: f64 = 500.0;
/// Default [`Guard::knee_torque_limit_nm`].
pub const DEFAULT_KNEE_TORQUE_LIMIT_NM: f64 = 250.0;

impl Default for Guard {
    fn default() -> Self {
        Guard {
            input_margin: DEFAULT_INPUT_MARGIN,
            hip_torque_limit_nm: DEFAULT_HIP_TORQUE_LIMIT_NM,
            knee_torque_limit_nm: DEFAULT_KNEE_TORQUE_LIMIT_NM,
        }
    }
}

impl Guard {
    /// No clamp at all: the models as they are.
    pub const OFF: Guard = Guard {
        input_margin: f64::INFINITY,
        hip_torque_limit_nm: f64::INFINITY,
        knee_torque_limit_nm: f64::INFINITY,
    };

    /// Checks the fields (each ≥ 0 and not NaN; infinity turns a clamp off).
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("input_margin", self.input_margin),
            ("hip_torque_limit_nm", self.hip_torque_limit_nm),
            ("knee_torque_limit_nm", self.knee_torque_limit_nm),
        ] {
            if v.is_nan() || v < 0.0 || (name != "input_margin" && v == 0.0) {
                return Err(format!(
                    "guard.{name} = {v}: give a value > 0 (>= 0 for the margin), or inf to turn \
                     the clamp off"
                ));
            }
        }
        Ok(())
    }
}

/// Drives the leg with a learned hip and knee model in closed loop, within a [`Guard`]: the
/// project's [`Policy`] of the two models on the sensory features.
#[derive(Clone, Debug)]
pub struct LearnedController {
    policy: Policy,
    record: Option<Vec<PolicyStep>>,
}

impl LearnedController {
    /// A controller with the default [`Guard`] that keeps no per-step record.
    pub fn new(hip: &Grp, knee: &Grp) -> Self {
        Self::guarded(hip, knee, Guard::default())
    }

    /// A controller within `guard` ([`Guard::OFF`]: the bare models).
    pub fn guarded(hip: &Grp, knee: &Grp, guard: Guard) -> Self {
        LearnedController {
            policy: pair_policy(hip, knee, guard),
            record: None,
        }
    }

    /// The torque for one step's features, as the next step of the swing since the last reset:
    /// the inputs clamped, both models' forward pass, the torques limited (the one step of
    /// [`Controller::control`], also for replaying recorded features). On error, the joint
    /// whose model failed.
    pub fn step(&mut self, features: &[f64]) -> Result<Torque, Box<(&'static str, GrpError)>> {
        let joint = |e: StepError| {
            let name = match e.output {
                Some(0) => "hip",
                Some(_) => "knee",
                None => "features",
            };
            Box::new((name, *e.source))
        };
        let &[hip_nm, knee_nm] = self.policy.step(features).map_err(joint)? else {
            unreachable!("a pair policy has two outputs")
        };
        if let Some(r) = self.record.as_mut() {
            let [hip, knee] = self.policy.values() else {
                unreachable!("a pair policy has two models")
            };
            r.push(PolicyStep {
                hip: hip.clone(),
                knee: knee.clone(),
            });
        }
        Ok(Torque { hip_nm, knee_nm })
    }

    /// This controller, recording every step's per-layer values (see [`Self::take_record`]).
    pub fn with_record(self) -> Self {
        LearnedController {
            record: Some(Vec::new()),
            ..self
        }
    }

    /// The recorded steps since the last reset (empty when not recording).
    pub fn take_record(&mut self) -> Vec<PolicyStep> {
        self.record.as_mut().map(std::mem::take).unwrap_or_default()
    }
}

/// The [`Policy`] of a hip and a knee model on the 8 sensory features, within `guard` (checked
/// by [`Guard::validate`] where it is read; an invalid one falls back to no clamp).
pub fn pair_policy(hip: &Grp, knee: &Grp, guard: Guard) -> Policy {
    let make = |g: Guard| {
        Policy::new(
            vec![hip.clone(), knee.clone()],
            None,
            g.input_margin,
            vec![g.hip_torque_limit_nm, g.knee_torque_limit_nm],
        )
    };
    make(guard)
        .or_else(|_| make(Guard::OFF))
        .unwrap_or_else(|e| unreachable!("two models of the 8 features: {e}"))
}

impl Controller for LearnedController {
    fn reset(&mut self, _ic: &swingleg_sim::InitialCondition) {
        // Models with memory (latched responsibilities) start every swing afresh.
        self.policy.reset();
        if let Some(r) = self.record.as_mut() {
            r.clear();
        }
    }

    fn control(&mut self, obs: &Observation<'_>) -> Result<Torque, ControlError> {
        self.step(&obs.features).map_err(|b| {
            let (joint, e) = *b;
            control_error(joint, e)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swingleg_sim::{ScenarioConfig, rollout, sample_initial_conditions};

    /// Inside the trained range the guard changes nothing, bit for bit; outside it the inputs
    /// are clamped at (1 + margin) × the input scale, and the torques at their limits.
    #[test]
    fn the_guard_clamps_only_outside_the_trained_range() {
        let sc = ScenarioConfig::default().validate().unwrap();
        let cfg = grp_core::GrpConfig {
            layers: 2,
            ..grp_core::GrpConfig::default()
        }
        .validate()
        .unwrap();
        let (mut hip, mut knee) = (Grp::new(&cfg, 1), Grp::new(&cfg, 2));
        // Scales far above any feature of a swing: the clamp never acts.
        hip.set_input_scale(&[1e3; 8]).unwrap();
        knee.set_input_scale(&[1e3; 8]).unwrap();
        let ic = sample_initial_conditions(&sc, 1, 3)[0];
        let wide = Guard {
            hip_torque_limit_nm: f64::INFINITY,
            knee_torque_limit_nm: f64::INFINITY,
            ..Guard::default()
        };
        let bare = rollout(
            &sc,
            &ic,
            &mut LearnedController::guarded(&hip, &knee, Guard::OFF),
        );
        let guarded = rollout(&sc, &ic, &mut LearnedController::guarded(&hip, &knee, wide));
        assert_eq!(bare.unwrap(), guarded.unwrap());
        // Small scales: the models see the clamped features.
        hip.set_input_scale(&[0.1; 8]).unwrap();
        let x = [0.05, 0.3, 3.0, 0.0, 2.0, 2.9, 0.0, 5.0];
        let clamped: Vec<f64> = x.iter().map(|&v: &f64| v.min(0.1)).collect();
        let mut ctrl = LearnedController::guarded(&hip, &knee, wide).with_record();
        ctrl.step(&x).unwrap();
        let mut v = LayerValues::for_model(&hip);
        hip.forward(&clamped, &mut v).unwrap();
        assert_eq!(ctrl.take_record()[0].hip, v);
        // Torque limits hold whatever the models say.
        let tight = Guard {
            hip_torque_limit_nm: 1e-3,
            knee_torque_limit_nm: 2e-3,
            ..Guard::default()
        };
        let mut ctrl = LearnedController::guarded(&hip, &knee, tight);
        let swing = rollout(&sc, &ic, &mut ctrl).unwrap();
        assert!(
            swing
                .torques
                .iter()
                .all(|t| t.hip_nm.abs() <= 1e-3 && t.knee_nm.abs() <= 2e-3)
        );
        assert!(Guard::default().validate().is_ok());
        let bad = Guard {
            input_margin: -1.0,
            ..Guard::default()
        };
        assert!(bad.validate().unwrap_err().contains("guard.input_margin"));
    }

    /// The record grows with the steps run: a swing that ends early in a scenario allowing
    /// 10⁵ steps must not hold 10⁵ steps' worth of per-layer values (issue 14: the first step
    /// reserved `max_steps` records, about 0.2 MB per thousand steps).
    #[test]
    fn the_record_grows_with_the_swing_not_with_its_limit() {
        let sc = ScenarioConfig {
            t_max_s: 100.0,
            ..ScenarioConfig::default()
        }
        .validate()
        .unwrap();
        assert_eq!(sc.max_steps(), 100_000);
        let cfg = grp_core::GrpConfig::default().validate().unwrap();
        let (hip, knee) = (Grp::new(&cfg, 1), Grp::new(&cfg, 2));
        let mut ctrl = LearnedController::new(&hip, &knee).with_record();
        let ic = sample_initial_conditions(&sc, 1, 3)[0];
        let swing = rollout(&sc, &ic, &mut ctrl).unwrap();
        assert!(swing.len() < 10_000, "the swing ran {} steps", swing.len());
        let cap = ctrl.record.as_ref().unwrap().capacity();
        assert!(
            cap <= 2 * swing.len().max(4),
            "capacity {cap} for {} steps",
            swing.len()
        );
        assert_eq!(ctrl.take_record().len(), swing.len());
    }
}
