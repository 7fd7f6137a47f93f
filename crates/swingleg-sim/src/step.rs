//! One swing advanced step by step from outside: the same steps as [`rollout`](crate::rollout),
//! with the torque of each step given by the caller (a reinforcement-learning environment, a
//! controller living in another language).

use crate::disturbance::{NoiseStream, SwingDisturbance, observe};
use crate::error::SimError;
use crate::features::{N_FEATURES, features};
use crate::plant::{Kinematics, PlantParams, Trig, kinematics, kinematics_trig, rk4_step_trig};
use crate::rollout::{Outcome, TouchdownDetector, has_diverged};
use crate::scenario::{InitialCondition, Scenario};
use crate::state::{State, Torque};

/// One swing in progress, advanced by [`Leg::step`] with a torque chosen by the caller.
///
/// A leg driven with the torques a controller returns for [`Leg::features`] (or its state and
/// kinematics) goes through exactly the states of [`rollout`](crate::rollout) with that
/// controller, bit for bit, and ends with the same outcome, time and α_end: the step is the
/// rollout's (one RK4 step with the torque held, then the divergence check, then the
/// [`TouchdownDetector`]; at most [`Scenario::max_steps`] steps).
///
/// ```
/// use swingleg_sim::{Leg, ScenarioConfig, TargetController, Controller, rollout};
///
/// let sc = ScenarioConfig::default().validate()?;
/// let ic = sc.test_set()[0];
/// let mut leg = Leg::new(&sc, &ic)?;
/// let mut ctrl = TargetController::new(&sc);
/// while leg.outcome().is_none() {
///     let tau = ctrl.terms(ic.alpha_tgt_rad, &leg.state(), &leg.kinematics()).torque();
///     leg.step(tau)?;
/// }
/// let swing = rollout(&sc, &ic, &mut TargetController::new(&sc))?;
/// assert_eq!(leg.state(), swing.final_state);
/// assert_eq!(leg.outcome(), Some(swing.outcome));
/// # Ok::<(), swingleg_sim::SimError>(())
/// ```
///
/// [`Leg::disturbed`] runs the steps of [`rollout_disturbed`](crate::rollout_disturbed): give
/// a controller [`Leg::observed_state`], [`Leg::observed_kinematics`] and [`Leg::features`]
/// (what it would see), never the true [`Leg::state`].
#[derive(Clone, Debug)]
pub struct Leg {
    plant: PlantParams,
    seen_plant: PlantParams,
    dist: SwingDisturbance,
    noise: Option<NoiseStream>,
    seen: State,
    seen_kin: Kinematics,
    dt_s: f64,
    max_steps: usize,
    detector: TouchdownDetector,
    initial: InitialCondition,
    state: State,
    trig: Trig,
    kin: Kinematics,
    steps: usize,
    outcome: Option<Outcome>,
    alpha_end_rad: Option<f64>,
}

impl Leg {
    /// A swing of `sc` starting from `ic`, before its first step.
    ///
    /// Errors as [`rollout`](crate::rollout): [`SimError::TargetOutOfRange`] unless α_tgt is
    /// in (0, π), [`SimError::NonFiniteInitialState`].
    pub fn new(sc: &Scenario, ic: &InitialCondition) -> Result<Self, SimError> {
        Self::disturbed(sc, ic, &SwingDisturbance::default())
    }

    /// A swing of `sc` from `ic` under `dist`: the push is added to the torque given to
    /// [`Leg::step`] over its steps, [`Leg::features`] and the `observed_*` accessors give the
    /// noisy state the controller sees (drawn once per step), and the leg moves as the
    /// disturbance's plant does.
    pub fn disturbed(
        sc: &Scenario,
        ic: &InitialCondition,
        dist: &SwingDisturbance,
    ) -> Result<Self, SimError> {
        let alpha_tgt = ic.alpha_tgt_rad;
        if !(alpha_tgt.is_finite() && alpha_tgt > 0.0 && alpha_tgt < std::f64::consts::PI) {
            return Err(SimError::TargetOutOfRange {
                alpha_tgt_rad: alpha_tgt,
            });
        }
        let s = sc.initial_state(ic);
        if has_diverged(&s) {
            return Err(SimError::NonFiniteInitialState { state: s });
        }
        let seen_plant = *sc.plant();
        let plant = dist.plant.unwrap_or(seen_plant);
        let trig = Trig::of(&s);
        let kin = kinematics_trig(&plant, &s, trig);
        let mut leg = Self {
            plant,
            seen_plant,
            dist: *dist,
            noise: dist.noise.as_ref().map(NoiseStream::new),
            seen: s,
            seen_kin: kin,
            dt_s: sc.dt_s(),
            max_steps: sc.max_steps(),
            detector: TouchdownDetector::for_scenario(sc),
            initial: *ic,
            state: s,
            trig,
            kin,
            steps: 0,
            outcome: None,
            alpha_end_rad: None,
        };
        leg.observe();
        Ok(leg)
    }

    /// What the controller sees of the current state: its noisy copy (one draw of the stream),
    /// and its kinematics with the scenario's plant.
    fn observe(&mut self) {
        let differs = self.plant != self.seen_plant;
        (self.seen, self.seen_kin) = observe(
            self.noise.as_mut(),
            &self.seen_plant,
            differs,
            &self.state,
            self.kin,
        );
    }

    /// The state as the controller sees it: [`Leg::state`] with the sensor noise of this step
    /// (the state itself without noise).
    pub fn observed_state(&self) -> State {
        self.seen
    }

    /// Kinematics of [`Leg::observed_state`] with the scenario's plant (what a controller that
    /// does not know of a changed plant computes).
    pub fn observed_kinematics(&self) -> Kinematics {
        self.seen_kin
    }

    /// The condition the swing started from.
    pub fn initial(&self) -> &InitialCondition {
        &self.initial
    }

    /// The current state: the start state of the next step, or the final state once the swing
    /// has ended (on divergence the last finite state, as in [`Swing`](crate::Swing)).
    pub fn state(&self) -> State {
        self.state
    }

    /// Kinematics of [`Leg::state`].
    pub fn kinematics(&self) -> Kinematics {
        self.kin
    }

    /// The eight features of [`Leg::observed_state`] (see [`features()`](crate::features())):
    /// those of [`Leg::state`] on an undisturbed leg.
    pub fn features(&self) -> [f64; N_FEATURES] {
        features(&self.seen, self.initial.alpha_tgt_rad, &self.seen_kin)
    }

    /// Steps taken (on divergence, the steps before the one that diverged).
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Time of [`Leg::state`], `steps · dt` (s); the swing's `t_end_s` once it has ended.
    pub fn t_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    /// How the swing ended, or `None` while it goes on.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    /// Leg angle of the touchdown state (rad); `None` unless the swing touched down.
    pub fn alpha_end_rad(&self) -> Option<f64> {
        self.alpha_end_rad
    }

    /// Landing error |α_end − α_tgt| in degrees, for a touchdown only (as
    /// [`Swing::error_deg`](crate::Swing::error_deg)).
    pub fn error_deg(&self) -> Option<f64> {
        self.alpha_end_rad
            .map(|a| (a - self.initial.alpha_tgt_rad).abs().to_degrees())
    }

    /// One step with `tau` (plus the push of this step, if any) held over it; returns the outcome once the swing has ended (at
    /// touchdown, divergence, or after the scenario's last step: timeout).
    ///
    /// A swing that has ended is not stepped again: the call returns its outcome and changes
    /// nothing. A non-finite torque is [`SimError::NonFiniteTorque`] (the leg is unchanged).
    #[inline]
    pub fn step(&mut self, tau: Torque) -> Result<Option<Outcome>, SimError> {
        if self.outcome.is_some() {
            return Ok(self.outcome);
        }
        if self.steps >= self.max_steps {
            // Only for a scenario without any step (not possible for a validated one).
            self.outcome = Some(Outcome::Timeout);
            return Ok(self.outcome);
        }
        if !tau.is_finite() {
            return Err(SimError::NonFiniteTorque {
                step: self.steps,
                t_s: self.t_s(),
                hip_nm: tau.hip_nm,
                knee_nm: tau.knee_nm,
            });
        }
        let held = self.dist.held(self.steps, tau);
        let next = rk4_step_trig(&self.plant, self.state, self.trig, held, self.dt_s);
        if has_diverged(&next) {
            self.outcome = Some(Outcome::Diverged);
            return Ok(self.outcome);
        }
        self.steps += 1;
        self.state = next;
        self.trig = Trig::of(&next);
        self.kin = kinematics_trig(&self.plant, &next, self.trig);
        if self.detector.update(&self.kin, self.initial.alpha_tgt_rad) {
            self.outcome = Some(Outcome::Touchdown);
            self.alpha_end_rad = Some(self.kin.leg_angle_rad);
        } else if self.steps >= self.max_steps {
            self.outcome = Some(Outcome::Timeout);
        }
        if self.outcome.is_none() {
            self.observe();
        } else {
            // An ended swing is observed no more: what is seen is the final state itself.
            self.seen = self.state;
            self.seen_kin = kinematics(&self.seen_plant, &self.state);
        }
        Ok(self.outcome)
    }
}
