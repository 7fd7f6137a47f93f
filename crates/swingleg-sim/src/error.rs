//! The crate's one error enum, and the error type controllers return.

use crate::state::State;

/// A quantity of an [`InitialCondition`](crate::InitialCondition), named in [`SimError::InvalidInitialCondition`] so that
/// each front end can call it by its own name (a CLI flag, a Python argument).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitialField {
    /// The target leg angle, given in degrees.
    AlphaTgtDeg,
    /// The initial hip velocity, rad/s.
    HipVelocity,
    /// The initial knee velocity, rad/s.
    KneeVelocity,
}

impl InitialField {
    /// The field's name in [`InitialCondition::new`](crate::InitialCondition::new)'s terms (`hip_velocity_rad_s`).
    pub fn name(self) -> &'static str {
        match self {
            InitialField::AlphaTgtDeg => "alpha_tgt_deg",
            InitialField::HipVelocity => "hip_velocity_rad_s",
            InitialField::KneeVelocity => "knee_velocity_rad_s",
        }
    }
}

/// An error raised by a [`Controller`](crate::Controller) while it computes a torque.
///
/// It wraps any `std::error::Error` (or a plain message), so a learned model, a Python callable
/// or a test closure can report failure without this crate knowing its error type. The rollout
/// carries it into [`SimError::Controller`] together with the step at which it happened.
///
/// A controller that can only act inside some region of the state space (a learned model whose
/// exponent would overflow far from its training data) reports leaving it with
/// [`ControlError::diverged`]: the rollout then ends the swing with outcome
/// [`Outcome::Diverged`](crate::Outcome) instead of failing.
#[derive(Debug)]
pub struct ControlError(Box<dyn std::error::Error + Send + Sync + 'static>, bool);

impl ControlError {
    /// Wraps any error (or anything convertible into a boxed error, such as a `String`).
    pub fn new<E: Into<Box<dyn std::error::Error + Send + Sync + 'static>>>(error: E) -> Self {
        Self(error.into(), false)
    }

    /// An error that is just a message.
    pub fn msg(message: impl Into<String>) -> Self {
        Self(message.into().into(), false)
    }

    /// The controller cannot act in this state (the swing has left its domain): the rollout
    /// ends the swing as diverged rather than failing.
    pub fn diverged<E: Into<Box<dyn std::error::Error + Send + Sync + 'static>>>(error: E) -> Self {
        Self(error.into(), true)
    }

    /// True for [`ControlError::diverged`].
    pub fn is_divergence(&self) -> bool {
        self.1
    }

    /// The wrapped error, e.g. to downcast it.
    pub fn inner(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.0
    }

    /// Unwraps into the boxed error.
    pub fn into_inner(self) -> Box<dyn std::error::Error + Send + Sync + 'static> {
        self.0
    }
}

impl std::fmt::Display for ControlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(&self.0, f)
    }
}

impl std::error::Error for ControlError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

impl From<String> for ControlError {
    fn from(message: String) -> Self {
        Self::msg(message)
    }
}

impl From<&str> for ControlError {
    fn from(message: &str) -> Self {
        Self::msg(message)
    }
}

/// Everything that can go wrong in this crate. Each message says how to fix the problem.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A configuration value is out of its allowed domain (non-finite, non-positive, ...).
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Dotted config path of the parameter, e.g. `plant.thigh_mass_kg`.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What is wrong and what to do about it.
        reason: String,
    },
    /// A seed of the configuration collides with another one (e.g. the validation set would
    /// repeat the training or test set).
    #[error("invalid seed `{name}` = {value}: {reason}")]
    InvalidSeed {
        /// Config name of the seed, e.g. `validation_seed`.
        name: &'static str,
        /// The rejected seed.
        value: u64,
        /// What is wrong and what to do about it.
        reason: String,
    },
    /// A `[low, high]` range in the configuration is empty, non-finite or out of its domain.
    #[error("invalid range `{name}` = [{low}, {high}]: {reason}")]
    InvalidRange {
        /// Dotted config path of the range, e.g. `alpha_tgt_range_deg`.
        name: &'static str,
        /// Lower end as given.
        low: f64,
        /// Upper end as given.
        high: f64,
        /// What is wrong and what to do about it.
        reason: String,
    },
    /// An initial condition given by hand is outside what a swing can start from
    /// ([`InitialCondition::new`](crate::InitialCondition::new)).
    #[error("initial condition `{}` = {value}: {reason}", field.name())]
    InvalidInitialCondition {
        /// The quantity at fault.
        field: InitialField,
        /// The value given.
        value: f64,
        /// What it must be.
        reason: String,
    },
    /// The initial state of a swing has a NaN or infinite component.
    #[error(
        "non-finite initial state {state:?}: give finite initial angles and velocities \
         (check the initial condition's hip_velocity_rad_s and knee_velocity_rad_s)"
    )]
    NonFiniteInitialState {
        /// The offending state.
        state: State,
    },
    /// A swing's target leg angle is not finite or not strictly between 0 and π rad.
    #[error(
        "target leg angle alpha_tgt = {alpha_tgt_rad} rad is outside (0, pi): give a finite \
         target strictly between 0 and 180 degrees (in front of and below the hip)"
    )]
    TargetOutOfRange {
        /// The rejected target, radians.
        alpha_tgt_rad: f64,
    },
    /// The controller returned an error.
    #[error("controller failed at step {step} (t = {t_s} s): {source}")]
    Controller {
        /// Step index (0-based) at which the controller was called.
        step: usize,
        /// Simulated time of that step, seconds.
        t_s: f64,
        /// The controller's error.
        #[source]
        source: ControlError,
    },
    /// The controller returned a NaN or infinite torque.
    #[error(
        "controller returned a non-finite torque at step {step} (t = {t_s} s): hip = {hip_nm} \
         N·m, knee = {knee_nm} N·m; make the controller return finite torques (or an error)"
    )]
    NonFiniteTorque {
        /// Step index (0-based).
        step: usize,
        /// Simulated time of that step, seconds.
        t_s: f64,
        /// Hip torque returned, N·m.
        hip_nm: f64,
        /// Knee torque returned, N·m.
        knee_nm: f64,
    },
}
