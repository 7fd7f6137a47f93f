//! The controller interface: what a controller sees at one step ([`Observation`]) and the
//! [`Controller`] trait the target controller, learned models and closures implement. It sits
//! above the state, the plant's kinematics, the features and the scenario, and below the
//! controllers and the rollout.

use crate::error::ControlError;
use crate::features::N_FEATURES;
use crate::plant::Kinematics;
use crate::scenario::{InitialCondition, Scenario};
use crate::state::{State, Torque};

/// What a controller sees at one step: the state at the start of the step and what is
/// derived from it.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// Step index, 0-based.
    pub step: usize,
    /// Time at the start of the step, `step · dt`, s.
    pub t_s: f64,
    /// State at the start of the step.
    pub state: State,
    /// Kinematics of `state`.
    pub kinematics: Kinematics,
    /// The swing's target leg angle, rad.
    pub alpha_tgt_rad: f64,
    /// The features of `state` (`docs/spec.md#features`; see [`features`](crate::features())).
    pub features: [f64; N_FEATURES],
    /// The scenario being run.
    pub scenario: &'a Scenario,
}

/// A policy that drives the leg: the target controller, a learned model, a closure...
///
/// Closures `FnMut(&Observation) -> Result<Torque, ControlError>` are controllers too.
pub trait Controller {
    /// Called once at the start of every swing.
    fn reset(&mut self, ic: &InitialCondition) {
        let _ = ic;
    }
    /// The torque to hold over this step. Must be finite.
    fn control(&mut self, obs: &Observation<'_>) -> Result<Torque, ControlError>;
    /// The phase the last `control` call used (1..=4 for the target controller); 0 when the
    /// controller has no phases.
    fn phase(&self) -> u8 {
        0
    }
}

impl<F> Controller for F
where
    F: FnMut(&Observation<'_>) -> Result<Torque, ControlError>,
{
    fn control(&mut self, obs: &Observation<'_>) -> Result<Torque, ControlError> {
        self(obs)
    }
}
