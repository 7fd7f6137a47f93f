//! Swings: touchdown detection, rollouts and their summary (the controller interface is in
//! `control.rs`).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::control::{Controller, Observation};
use crate::disturbance::{NoiseStream, SwingDisturbance, observe};
use crate::error::SimError;
use crate::features::{N_FEATURES, features};
use crate::plant::{Kinematics, Trig, kinematics_trig, rk4_step_trig};
use crate::scenario::{InitialCondition, Scenario};
use crate::state::{State, Torque};

/// Joint speed (rad/s) above which a state counts as diverged even though it is finite.
pub const DIVERGENCE_VELOCITY_RAD_S: f64 = 1e6;

/// How a swing ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// The foot reached the ground after the detector was armed.
    Touchdown,
    /// No touchdown within `t_max_s`.
    Timeout,
    /// The state became non-finite or a joint speed exceeded `DIVERGENCE_VELOCITY_RAD_S`.
    Diverged,
}

impl Outcome {
    /// `"touchdown"`, `"timeout"` or `"diverged"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Touchdown => "touchdown",
            Outcome::Timeout => "timeout",
            Outcome::Diverged => "diverged",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The controller-independent touchdown rule (`docs/spec.md#touchdown`).
///
/// Armed at the first checked state with the foot in front of the hip (x_foot > 0) and the
/// leg no longer swinging forward (α̇ ≥ 0). Once armed (possibly in the same call),
/// touchdown is the first checked state with y_foot ≤ −l_td sin α_tgt. Contact before arming
/// is ignored. The rollout checks the state after every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TouchdownDetector {
    touchdown_length_m: f64,
    armed: bool,
}

impl TouchdownDetector {
    /// A disarmed detector with ground at −l_td sin α_tgt.
    pub fn new(touchdown_length_m: f64) -> Self {
        Self {
            touchdown_length_m,
            armed: false,
        }
    }

    /// A disarmed detector for the scenario's l_td.
    pub fn for_scenario(sc: &Scenario) -> Self {
        Self::new(sc.touchdown_length_m())
    }

    /// Disarms (start of a swing).
    pub fn reset(&mut self) {
        self.armed = false;
    }

    /// Ground height y_g = −l_td sin α_tgt, m.
    #[inline]
    pub fn ground_height_m(&self, alpha_tgt_rad: f64) -> f64 {
        -self.touchdown_length_m * alpha_tgt_rad.sin()
    }

    /// Checks one state; true at touchdown.
    #[inline]
    pub fn update(&mut self, kin: &Kinematics, alpha_tgt_rad: f64) -> bool {
        if !self.armed && kin.foot_x_m > 0.0 && kin.leg_angle_rate_rad_s >= 0.0 {
            self.armed = true;
        }
        self.armed && kin.foot_y_m <= self.ground_height_m(alpha_tgt_rad)
    }
}

/// The record of one swing.
///
/// `states[i]` is the state at the start of step i, at `t_s[i] = i · dt`; `torques[i]` is the
/// torque the controller commanded for step i, `phases[i]` is the controller's phase for it and
/// `features[i]` the features the controller saw: those of `states[i]`, or of `observed[i]`
/// under sensor noise. Under a push the torque held during step i is
/// `torques[i] + disturbance.push_at(i)`. `final_state` is the state after the last step (at `t_end_s`):
/// the touchdown state, or the state at `t_max` on timeout. On divergence the offending
/// state is dropped and `final_state` is the last finite, checked state (= the last entry of
/// `states`), so a record never holds a non-finite number.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Swing {
    /// The condition the swing started from.
    pub initial: InitialCondition,
    /// Start time of each step, s.
    pub t_s: Vec<f64>,
    /// State at the start of each step.
    pub states: Vec<State>,
    /// Torque held during each step.
    pub torques: Vec<Torque>,
    /// Controller phase of each step (0 for controllers without phases).
    pub phases: Vec<u8>,
    /// Features of each step's start state.
    pub features: Vec<[f64; N_FEATURES]>,
    /// State after the last step (see the type's doc for divergence).
    pub final_state: State,
    /// Time of `final_state`, s.
    pub t_end_s: f64,
    /// How the swing ended.
    pub outcome: Outcome,
    /// Leg angle α of the touchdown state, rad; `None` unless `outcome` is touchdown.
    pub alpha_end_rad: Option<f64>,
    /// What disturbed the swing (nothing for [`rollout`]).
    #[serde(default, skip_serializing_if = "SwingDisturbance::is_none")]
    pub disturbance: SwingDisturbance,
    /// The noisy state the controller saw at each step; empty without sensor noise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub observed: Vec<State>,
}

impl Swing {
    /// Landing error |α_end − α_tgt| in degrees, for touchdowns only.
    pub fn error_deg(&self) -> Option<f64> {
        self.alpha_end_rad
            .map(|a| (a - self.initial.alpha_tgt_rad).abs().to_degrees())
    }

    /// Number of steps recorded.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// True when no step was recorded (never the case for a rollout's result).
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }
}

/// True when the state has left what the plant can reach: a value not finite, or a joint
/// faster than [`DIVERGENCE_VELOCITY_RAD_S`] (the swing then ends as diverged).
pub(crate) fn has_diverged(s: &State) -> bool {
    !s.is_finite()
        || s.hip_velocity_rad_s.abs() > DIVERGENCE_VELOCITY_RAD_S
        || s.knee_velocity_rad_s.abs() > DIVERGENCE_VELOCITY_RAD_S
}

/// Steps reserved up front in a swing's record (a default swing has at most 1000).
const PREALLOCATED_STEPS: usize = 4096;

/// Runs one swing of `sc` from `ic` with `ctrl` in the loop.
///
/// Per step i (t = i · dt): kinematics and features of the current state → `ctrl.control`
/// (once, torque held over the step; a non-finite torque is [`SimError::NonFiniteTorque`])
/// → one RK4 step → the post-step state is checked for divergence, then by the
/// [`TouchdownDetector`]. The swing ends at touchdown, after [`Scenario::max_steps`] steps
/// (timeout), or at divergence. Buffers are reserved once.
///
/// Errors: [`SimError::TargetOutOfRange`] if α_tgt is not in (0, π),
/// [`SimError::NonFiniteInitialState`], and the controller's failures.
///
/// Generic over the controller so that a concrete one is inlined into the loop (a
/// `&mut dyn Controller` works too). The loop runs under [`pulp::Arch::dispatch`]: it is
/// compiled for the CPU's best instruction set (AVX2/AVX-512 on x86-64) and computes the same
/// bits on every one (no FMA contraction, no reassociation).
pub fn rollout<C: Controller + ?Sized>(
    sc: &Scenario,
    ic: &InitialCondition,
    ctrl: &mut C,
) -> Result<Swing, SimError> {
    rollout_disturbed(sc, ic, ctrl, &SwingDisturbance::default())
}

/// [`rollout`] under a disturbance ([`DisturbanceConfig::draw`](crate::DisturbanceConfig::draw)):
/// the push is added to the commanded torque over its steps, the controller sees the state with
/// the noise of the swing's stream (one draw per step, in step order) and the kinematics of that
/// state computed with the scenario's plant, and the leg moves, and touches down, as the
/// disturbance's plant (if any) does. With a disturbance that disturbs nothing this is
/// [`rollout`], bit for bit.
pub fn rollout_disturbed<C: Controller + ?Sized>(
    sc: &Scenario,
    ic: &InitialCondition,
    ctrl: &mut C,
    dist: &SwingDisturbance,
) -> Result<Swing, SimError> {
    static ARCH: std::sync::OnceLock<pulp::Arch> = std::sync::OnceLock::new();
    // Detected once per process, not per swing.
    ARCH.get_or_init(pulp::Arch::new)
        .dispatch(Rollout { sc, ic, ctrl, dist })
}

/// One [`rollout_disturbed`] as an operation for [`pulp::Arch::dispatch`].
struct Rollout<'a, C: ?Sized> {
    sc: &'a Scenario,
    ic: &'a InitialCondition,
    ctrl: &'a mut C,
    dist: &'a SwingDisturbance,
}

impl<C: Controller + ?Sized> pulp::WithSimd for Rollout<'_, C> {
    type Output = Result<Swing, SimError>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        rollout_loop(self.sc, self.ic, self.ctrl, self.dist)
    }
}

#[inline(always)]
fn rollout_loop<C: Controller + ?Sized>(
    sc: &Scenario,
    ic: &InitialCondition,
    ctrl: &mut C,
    dist: &SwingDisturbance,
) -> Result<Swing, SimError> {
    let alpha_tgt = ic.alpha_tgt_rad;
    if !(alpha_tgt.is_finite() && alpha_tgt > 0.0 && alpha_tgt < std::f64::consts::PI) {
        return Err(SimError::TargetOutOfRange {
            alpha_tgt_rad: alpha_tgt,
        });
    }
    let mut s = sc.initial_state(ic);
    if has_diverged(&s) {
        return Err(SimError::NonFiniteInitialState { state: s });
    }
    // The controller's model of the leg, and the leg that moves.
    let p_seen = *sc.plant();
    let p = dist.plant.unwrap_or(p_seen);
    let mut noise = dist.noise.as_ref().map(NoiseStream::new);
    let mut observed = Vec::new();
    let dt = sc.dt_s();
    let n_max = sc.max_steps();
    let mut detector = TouchdownDetector::for_scenario(sc);

    // The record grows with the steps done, not with the bound (a swing usually touches down
    // long before `t_max_s`); a default swing fits in the first reservation.
    let reserve = n_max.min(PREALLOCATED_STEPS);
    let mut t_s = Vec::with_capacity(reserve);
    let mut states = Vec::with_capacity(reserve);
    let mut torques = Vec::with_capacity(reserve);
    let mut phases = Vec::with_capacity(reserve);
    let mut feats = Vec::with_capacity(reserve);

    ctrl.reset(ic);
    // sin/cos of the current state, shared by its kinematics and its RK4 step.
    let mut trig = Trig::of(&s);
    let mut kin = kinematics_trig(&p, &s, trig);
    let mut outcome = Outcome::Timeout;
    let mut alpha_end = None;
    let mut final_state = s;
    let mut steps_done = 0;
    for step in 0..n_max {
        let t = step as f64 * dt;
        let (seen, seen_kin) = observe(noise.as_mut(), &p_seen, dist.plant.is_some(), &s, kin);
        if noise.is_some() {
            observed.push(seen);
        }
        let x = features(&seen, alpha_tgt, &seen_kin);
        let obs = Observation {
            step,
            t_s: t,
            state: seen,
            kinematics: seen_kin,
            alpha_tgt_rad: alpha_tgt,
            features: x,
            scenario: sc,
        };
        let tau = match ctrl.control(&obs) {
            Ok(tau) => tau,
            Err(e) if e.is_divergence() => {
                outcome = Outcome::Diverged;
                break;
            }
            Err(source) => {
                return Err(SimError::Controller {
                    step,
                    t_s: t,
                    source,
                });
            }
        };
        if !tau.is_finite() {
            return Err(SimError::NonFiniteTorque {
                step,
                t_s: t,
                hip_nm: tau.hip_nm,
                knee_nm: tau.knee_nm,
            });
        }
        t_s.push(t);
        states.push(s);
        torques.push(tau);
        phases.push(ctrl.phase());
        feats.push(x);

        let next = rk4_step_trig(&p, s, trig, dist.held(step, tau), dt);
        steps_done = step + 1;
        if has_diverged(&next) {
            outcome = Outcome::Diverged;
            final_state = s;
            steps_done = step;
            break;
        }
        s = next;
        final_state = s;
        trig = Trig::of(&s);
        kin = kinematics_trig(&p, &s, trig);
        if detector.update(&kin, alpha_tgt) {
            outcome = Outcome::Touchdown;
            alpha_end = Some(kin.leg_angle_rad);
            break;
        }
    }
    // A swing cut short by its controller's divergence observed one state it did not record.
    observed.truncate(states.len());
    Ok(Swing {
        initial: *ic,
        t_s,
        states,
        torques,
        phases,
        features: feats,
        final_state,
        t_end_s: steps_done as f64 * dt,
        outcome,
        alpha_end_rad: alpha_end,
        disturbance: *dist,
        observed,
    })
}

/// Runs one swing per initial condition in parallel (rayon), with a fresh controller
/// `make(i)` for condition i. Results are in input order and bit-identical for any number of
/// threads: swings share nothing and each is computed sequentially.
pub fn rollout_batch<C, F>(
    sc: &Scenario,
    ics: &[InitialCondition],
    make: F,
) -> Vec<Result<Swing, SimError>>
where
    C: Controller,
    F: Fn(usize) -> C + Sync,
{
    ics.par_iter()
        .enumerate()
        .map(|(i, ic)| {
            let mut ctrl = make(i);
            rollout(sc, ic, &mut ctrl)
        })
        .collect()
}

/// Landing accuracy over a set of swings. Errors are over touchdowns only; other outcomes
/// are counted, never averaged in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Mean landing error over touchdowns, degrees; `None` without touchdowns.
    pub mean_deg: Option<f64>,
    /// Largest landing error over touchdowns, degrees; `None` without touchdowns.
    pub max_deg: Option<f64>,
    /// Number of touchdowns.
    pub touchdowns: usize,
    /// Number of timeouts.
    pub timeouts: usize,
    /// Number of diverged swings.
    pub diverged: usize,
}

impl Summary {
    /// Summarises the swings.
    pub fn of(swings: &[Swing]) -> Self {
        let mut sum = 0.0;
        let mut max: Option<f64> = None;
        let (mut touchdowns, mut timeouts, mut diverged) = (0, 0, 0);
        for sw in swings {
            match sw.outcome {
                Outcome::Touchdown => touchdowns += 1,
                Outcome::Timeout => timeouts += 1,
                Outcome::Diverged => diverged += 1,
            }
            if let Some(e) = sw.error_deg() {
                sum += e;
                max = Some(max.map_or(e, |m: f64| m.max(e)));
            }
        }
        Self {
            mean_deg: (touchdowns > 0).then(|| sum / touchdowns as f64),
            max_deg: max,
            touchdowns,
            timeouts,
            diverged,
        }
    }

    /// Number of swings summarised.
    pub fn total(&self) -> usize {
        self.touchdowns + self.timeouts + self.diverged
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.mean_deg, self.max_deg) {
            (Some(mean), Some(max)) => write!(f, "mean {mean:.3}° max {max:.3}°")?,
            _ => f.write_str("no touchdowns")?,
        }
        write!(
            f,
            " over {} touchdowns ({} timeouts, {} diverged)",
            self.touchdowns, self.timeouts, self.diverged
        )
    }
}
