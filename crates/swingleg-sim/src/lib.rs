//! # swingleg-sim: the swing-leg world of the GRP project
//!
//! A planar two-segment leg swinging about a fixed hip, the target ("brain") controller that
//! places its foot at a target leg angle, and the benchmark scenario that scores any
//! controller by its landing error. This crate does no I/O: it takes and returns values.
//!
//! ## Plant (`docs/spec.md#plant`)
//!
//! Axes x forward, y up, hip at the origin, gravity g along −y. The thigh (length l_t) and
//! shank (l_s) are massless rods with point masses m_t, m_s at their midpoints; no rod
//! inertia, no friction. Defaults: m_t = 7.3 kg, m_s = 4.3 kg, l_t = l_s = 0.5 m,
//! g = 9.81 m/s² ([`PlantParams`]).
//!
//! Coordinates q = (Φ_h, Φ_k) ([`State`]): the thigh points along Φ_h − π/2 and the shank along
//! Φ_h − Φ_k + π/2, both measured clockwise from +x, so Φ_h = π hangs the thigh straight down
//! and Φ_k is the interior knee angle (π = straight). Hence
//! knee = l_t (sin Φ_h, cos Φ_h) and foot = knee − l_s (sin(Φ_h − Φ_k), cos(Φ_h − Φ_k)).
//! The leg angle (hip→foot line, downward from the forward horizontal) is α = Φ_h − Φ_k/2
//! with α̇ = Φ̇_h − Φ̇_k/2, and the leg length l = 2 l_t sin(Φ_k/2) (general segment lengths:
//! see [`kinematics`]). l0 = l_t + l_s = 1 m.
//!
//! The Lagrangian of the two point masses gives M(q) q̈ + h(q, q̇) = τ ([`accelerations`]),
//! with c = m_s l_t l_s sin Φ_k:
//!
//! ```text
//! M11 = m_t l_t²/4 + m_s (l_t² + l_s²/4 − l_t l_s cos Φ_k)
//! M12 = m_s (l_t l_s cos Φ_k / 2 − l_s²/4),     M22 = m_s l_s²/4
//! h1  = −g (m_t l_t/2 + m_s l_t) sin Φ_h + g m_s (l_s/2) sin(Φ_h − Φ_k) + c Φ̇_h Φ̇_k − (c/2) Φ̇_k²
//! h2  = −g m_s (l_s/2) sin(Φ_h − Φ_k) − (c/2) Φ̇_h²
//! ```
//!
//! (This is the list of `docs/spec.md#plant`; it was re-derived here: T = ½ q̇ᵀM q̇ from the mass
//! velocities, V = g Σ m y, h = Ċ q̇-terms from the Christoffel symbols of M plus ∂V/∂q.) The
//! torques ([`Torque`]) are conjugate to Φ_h and Φ_k, so their power is τ_h Φ̇_h + τ_k Φ̇_k and the
//! work they do equals the change of [`mechanical_energy_j`], which is computed from the Cartesian
//! mass velocities, independently of M (the tests check both). The integrator is classic RK4 with
//! the torque held over the step ([`rk4_step`]); the 2×2 system is solved by hand (det M = m_t m_s
//! l_t² l_s²/16 + m_s² l_t² l_s² sin²Φ_k/4 > 0).
//!
//! ## Target controller (`docs/spec.md#target-controller`)
//!
//! A latched phase machine ([`PhaseMachine`]): Phase 1 (flex) at the start; 1→2 when
//! l < l0 − l_clr; 2→3 when α < α_thr = α_tgt + Δα_thr; 3→4 at the first α̇ ≥ 0. Knee torque
//! is the sum of the active terms and hip torque a PD law with compensation
//! ([`target_terms`], all terms exposed in [`TargetTerms`]):
//!
//! ```text
//! τ_flex = k1 min(α̇, 0)                                               Phase 1
//! τ_hold = −k2 Φ̇_k                             if Φ̇_k ≤ 0              Phases 2–4
//!        = min(0, −k2 Φ̇_k (α − α_tgt)(Φ̇_k + α̇)) if Φ̇_k > 0, Φ̇_k > −α̇
//!        = 0                                    otherwise
//! τ_stop = −k_stp (α_thr − α)(1 − α̇/α̇_max)     if α < α_thr, α̇ < α̇_max  Phases 3–4
//! τ_ext  = k_ext (l0 − l)                                              Phase 4
//! τ_h    = kp (α_tgt − α) − kd α̇ − 2 (τ_stop + τ_ext)                  all phases
//! ```
//!
//! Gains ([`ControllerGains`], Table I): kp = 110, kd = 8.5, k1 = 23, k2 = 4, k_stp = 250,
//! α̇_max = 10 rad/s, k_ext = 200, Δα_thr = 8°, l_clr = 0.05 m. [`TargetController`] wraps it
//! as a [`Controller`].
//!
//! ## Scenario, touchdown, error (`docs/spec.md#scenario`)
//!
//! Swings start at Φ_h0 = 220°, Φ_k0 = 175° (α0 = 132.5°) with Φ̇_h0 ~ U[−4, 0] rad/s,
//! Φ̇_k0 ~ U[−7, −1] rad/s and α_tgt ~ U[50°, 85°] ([`sample_initial_conditions`]; 40
//! training and 20 test swings from two fixed seeds). The [`TouchdownDetector`] is armed at
//! the first post-step state with x_foot > 0 and α̇ ≥ 0; once armed, touchdown is the first
//! post-step state with y_foot ≤ −l_td sin α_tgt, l_td = 0.97 m. A swing ends at touchdown
//! ([`Outcome::Touchdown`]), at t_max = 1 s ([`Outcome::Timeout`]) or when the state stops
//! being finite ([`Outcome::Diverged`]). The landing error is |α_end − α_tgt| in degrees,
//! α_end the leg angle of the touchdown state ([`Swing::error_deg`]); [`Summary`] gives mean
//! and max over touchdowns and counts the other outcomes. All of it is one serde config,
//! [`ScenarioConfig`], validated once into a [`Scenario`].
//!
//! ## Features (`docs/spec.md#features`)
//!
//! x = [(α−α_tgt)⁺, (α−α_tgt)⁻, Φ_h, Φ̇_h⁺, Φ̇_h⁻, Φ_k, Φ̇_k⁺, Φ̇_k⁻] ([`features()`]),
//! x⁺ = max(x, 0), x⁻ = max(−x, 0), unnormalised (radians, rad/s).
//!
//! ## Modelling choices (where `docs/spec.md` and the paper are silent)
//!
//! - **Step order.** At step i the controller sees the state at t = i·dt (with its kinematics
//!   and features), returns one torque held over [t, t + dt]; RK4 advances; the post-step
//!   state is checked first for divergence, then for touchdown. α_end is the leg angle of
//!   that post-step state; there is no sub-step interpolation (the leg moves ≲ 0.1° per
//!   millisecond at touchdown).
//! - **Phase transitions cascade** in one step when several conditions hold at once
//!   (checked in the order 1→2, 2→3, 3→4); the phase recorded for step i is the one used for
//!   its torque.
//! - **Touchdown arming** may happen in the same step as touchdown; the initial state is not
//!   checked (the foot starts behind the hip).
//! - **Timeout**: a swing has at most ⌈t_max/dt⌉ steps (1000 by default).
//! - **Divergence**: a post-step state with a non-finite component or a joint speed above
//!   10⁶ rad/s ([`DIVERGENCE_VELOCITY_RAD_S`]) ends the swing as `diverged` (not an error);
//!   that state is dropped so records stay finite. A non-finite *torque* is an error
//!   ([`SimError::NonFiniteTorque`]) naming the step, since it is the controller's fault.
//! - **Features**: Φ_h and Φ_k are reduced to [0, 2π) so that all features are non-negative
//!   for every finite state; in a swing this changes nothing.
//! - **Leg geometry for unequal segments**: l from the law of cosines and α from the hip's
//!   triangle angle; they equal the formulas of `docs/spec.md#plant` for l_t = l_s (the
//!   default, where α = Φ_h − Φ_k/2 is used verbatim).
//! - **Sampling**: ChaCha8 seeded by `seed_from_u64`, uniforms made from 53 raw bits (no
//!   dependence on `rand`'s distribution code), order α_tgt, Φ̇_h0, Φ̇_k0 per swing; α_tgt is
//!   uniform in degrees. Default seeds 20240001 (train) and 20240002 (test).
//! - **Speed without changing the method**: [`rk4_step`] evaluates sin/cos once per step
//!   and carries them to the later RK4 stages by the addition theorem with a Taylor series in
//!   the angle increment (|δ| ≤ 0.1 rad, error below one ulp; larger increments use direct
//!   evaluation); a rollout shares them with the kinematics of the same state. The result
//!   matches a naive RK4 to ~1e-12 (tested). The 2×2 solve is hand-written (no nalgebra).
//! - **Stepping from outside**: [`Leg`] is one swing advanced one step per call with a torque
//!   the caller gives (an RL environment, a controller in another language); driven with a
//!   controller's torques it goes through the rollout's states bit for bit.
//! - **Records**: [`Swing`] also carries `t_end_s`, the time of `final_state`. [`Summary`]'s
//!   `mean_deg`/`max_deg` are `Option`s: `None` when there is no touchdown, never NaN.
//! - **Controller errors** are a boxed-error newtype, [`ControlError`], so any policy (a
//!   learned model, a Python callable) can fail without this crate knowing its error type.
//! - **Validation**: masses and lengths > 0, g ≥ 0, gains ≥ 0, α̇_max > 0,
//!   0 ≤ l_clr < l0, 0 < dt ≤ t_max, 0 < l_td ≤ l0, ranges finite with low ≤ high,
//!   α_tgt range inside (0°, 180°); a swing's α_tgt must be in (0, π) and its initial state
//!   finite.
//!
//! ## Example
//!
//! ```
//! use swingleg_sim::{rollout, Outcome, ScenarioConfig, Summary, TargetController};
//!
//! let sc = ScenarioConfig::default().validate()?;
//! let swings: Vec<_> = sc
//!     .test_set()
//!     .iter()
//!     .map(|ic| rollout(&sc, ic, &mut TargetController::new(&sc)))
//!     .collect::<Result<_, _>>()?;
//! assert!(swings.iter().all(|s| s.outcome == Outcome::Touchdown));
//! let summary = Summary::of(&swings);
//! assert!(summary.max_deg.unwrap() < 20.0);
//! # Ok::<(), swingleg_sim::SimError>(())
//! ```
#![deny(missing_docs)]

// Layers, each importing only those above it in this list: state (State, Torque), error,
// plant, features, gains, scenario (with InitialCondition), disturbance, control (Observation, the
// Controller trait), then controller (the target controller), rollout and step.
mod control;
mod controller;
mod disturbance;
mod error;
mod features;
mod gains;
mod plant;
mod rollout;
mod scenario;
pub mod seed;
mod state;
mod step;

pub use control::{Controller, Observation};
pub use controller::{Phase, PhaseMachine, TargetController, TargetTerms, target_terms};
pub use disturbance::{
    DEFAULT_DISTURBANCE_SEED, DisturbanceConfig, MAX_NOISE, MAX_PLANT_SCALE, MAX_PUSH_NM, Noise,
    NoiseConfig, PlantScale, Push, PushConfig, PushSign, SwingDisturbance,
};
pub use error::{ControlError, InitialField, SimError};
pub use features::{FEATURE_NAMES, FEATURE_NAMES_ASCII, FEATURE_UNITS, N_FEATURES, features};
pub use gains::{ControllerGains, MAX_GAIN, MAX_RATE_RAD_S};
pub use plant::{
    Kinematics, MAX_GRAVITY_M_S2, MAX_LENGTH_M, MAX_MASS_KG, PlantParams, accelerations,
    kinematics, mechanical_energy_j, rk4_step,
};
pub use rollout::{
    DIVERGENCE_VELOCITY_RAD_S, Outcome, Summary, Swing, TouchdownDetector, rollout, rollout_batch,
    rollout_disturbed,
};
pub use scenario::{
    DEFAULT_TEST_SEED, DEFAULT_TRAIN_SEED, DEFAULT_VALIDATION_SEED, InitialCondition,
    MAX_STEPS_PER_SWING, Scenario, ScenarioConfig, sample_initial_conditions,
};
pub use state::{State, Torque};
pub use step::Leg;
