//! A trained hip model and knee model as a swing-leg controller (`docs/spec.md#evaluation`): the
//! references are removed and τ_out = Σ_k G^k π^k of each model drives its joint.

use grp_core::{Grp, GrpError, LayerValues};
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

/// Drives the leg with a learned hip and knee model in closed loop.
#[derive(Clone, Debug)]
pub struct LearnedController<'m> {
    hip: &'m Grp,
    knee: &'m Grp,
    current: PolicyStep,
    record: Option<Vec<PolicyStep>>,
}

impl<'m> LearnedController<'m> {
    /// A controller that keeps no per-step record.
    pub fn new(hip: &'m Grp, knee: &'m Grp) -> Self {
        LearnedController {
            hip,
            knee,
            current: PolicyStep {
                hip: LayerValues::for_model(hip),
                knee: LayerValues::for_model(knee),
            },
            record: None,
        }
    }

    /// A controller that records every step's per-layer values (see [`Self::take_record`]).
    pub fn recording(hip: &'m Grp, knee: &'m Grp) -> Self {
        LearnedController {
            record: Some(Vec::new()),
            ..Self::new(hip, knee)
        }
    }

    /// The recorded steps since the last reset (empty when not recording).
    pub fn take_record(&mut self) -> Vec<PolicyStep> {
        self.record.as_mut().map(std::mem::take).unwrap_or_default()
    }
}

impl Controller for LearnedController<'_> {
    fn reset(&mut self, _ic: &swingleg_sim::InitialCondition) {
        // Models with memory (latched responsibilities) start every swing afresh.
        self.current.hip.reset();
        self.current.knee.reset();
        if let Some(r) = self.record.as_mut() {
            r.clear();
        }
    }

    fn control(&mut self, obs: &Observation<'_>) -> Result<Torque, ControlError> {
        self.hip
            .forward(&obs.features, &mut self.current.hip)
            .map_err(|e| control_error("hip", e))?;
        self.knee
            .forward(&obs.features, &mut self.current.knee)
            .map_err(|e| control_error("knee", e))?;
        if let Some(r) = self.record.as_mut() {
            r.push(self.current.clone());
        }
        Ok(Torque {
            hip_nm: self.current.hip.total,
            knee_nm: self.current.knee.total,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swingleg_sim::{ScenarioConfig, rollout, sample_initial_conditions};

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
        let mut ctrl = LearnedController::recording(&hip, &knee);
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
