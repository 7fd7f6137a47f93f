//! Disturbances of a swing (`docs/spec.md#disturbances`): torque pushes added to what the
//! controller commands, Gaussian noise on the state the controller sees, and a plant whose
//! masses and lengths differ from the ones the controller was built for.
//!
//! A [`DisturbanceConfig`] describes them; [`DisturbanceConfig::draw`] turns it into the
//! [`SwingDisturbance`] of one swing, from the config's seed and the swing's index only, so that
//! every controller run from the same initial condition meets the same push and the same noise
//! sequence. [`rollout_disturbed`](crate::rollout_disturbed) and [`Leg`](crate::Leg) apply it.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::plant::{Kinematics, PlantParams, kinematics};
use crate::scenario::Scenario;
use crate::state::{State, Torque};

/// Default seed of the disturbance draws.
pub const DEFAULT_DISTURBANCE_SEED: u64 = 20_240_010;
/// Largest push amplitude accepted, N·m (the target controller's own peak hip torque on the
/// default swings is about 254 N·m).
pub const MAX_PUSH_NM: f64 = 1e5;
/// Largest noise σ accepted, in rad or rad/s.
pub const MAX_NOISE: f64 = 10.0;
/// Plant scale factors must lie in `[1 / MAX_PLANT_SCALE, MAX_PLANT_SCALE]`.
pub const MAX_PLANT_SCALE: f64 = 10.0;

/// How the sign of a push is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PushSign {
    /// Each joint's sign drawn at random, independently, per swing (default).
    Random,
    /// One random sign per swing, shared by both joints.
    Same,
    /// Always positive (raises Φ_h, extends the knee).
    Positive,
    /// Always negative.
    Negative,
}

/// A torque pulse during the swing (`[scenario.disturbance.push]`). Off while both
/// amplitudes are 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PushConfig {
    /// Amplitude of the hip pulse, N·m, ≥ 0 (the sign comes from `sign`). Default 0.
    pub hip_nm: f64,
    /// Amplitude of the knee pulse, N·m, ≥ 0. Default 0.
    pub knee_nm: f64,
    /// Duration, s; rounded to whole steps (at least one). Default 0.02.
    pub duration_s: f64,
    /// The window the pulse starts in, as fractions of the target controller's undisturbed
    /// swing from the same initial condition (so that it is the same time for every
    /// controller); the start is uniform in it. Default [0.1, 0.6].
    pub start_window: [f64; 2],
    /// The sign rule. Default `random`.
    pub sign: PushSign,
}

impl Default for PushConfig {
    fn default() -> Self {
        PushConfig {
            hip_nm: 0.0,
            knee_nm: 0.0,
            duration_s: 0.02,
            start_window: [0.1, 0.6],
            sign: PushSign::Random,
        }
    }
}

/// Gaussian noise on the state the controller sees (`[scenario.disturbance.noise]`): each step,
/// each channel gets an independent N(0, σ²) draw; the features are computed from the noisy
/// state. The plant and the touchdown rule use the true state. Off while every σ is 0.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// σ of the hip angle, rad. Default 0.
    pub hip_angle_rad: f64,
    /// σ of the knee angle, rad. Default 0.
    pub knee_angle_rad: f64,
    /// σ of the hip velocity, rad/s. Default 0.
    pub hip_velocity_rad_s: f64,
    /// σ of the knee velocity, rad/s. Default 0.
    pub knee_velocity_rad_s: f64,
}

impl NoiseConfig {
    fn sigmas(&self) -> [f64; 4] {
        [
            self.hip_angle_rad,
            self.knee_angle_rad,
            self.hip_velocity_rad_s,
            self.knee_velocity_rad_s,
        ]
    }
}

/// The simulated plant's masses and lengths as multiples of the scenario's
/// (`[scenario.disturbance.plant_scale]`). The controllers are not told: they compute what
/// they see (leg length, α, features) with the scenario's plant. Default 1 for each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PlantScale {
    /// Factor on the thigh mass. Default 1.
    pub thigh_mass: f64,
    /// Factor on the shank mass. Default 1.
    pub shank_mass: f64,
    /// Factor on the thigh length. Default 1.
    pub thigh_length: f64,
    /// Factor on the shank length. Default 1.
    pub shank_length: f64,
}

impl Default for PlantScale {
    fn default() -> Self {
        PlantScale {
            thigh_mass: 1.0,
            shank_mass: 1.0,
            thigh_length: 1.0,
            shank_length: 1.0,
        }
    }
}

impl PlantScale {
    /// `p` with these factors applied.
    pub fn apply(&self, p: &PlantParams) -> PlantParams {
        PlantParams {
            thigh_mass_kg: p.thigh_mass_kg * self.thigh_mass,
            shank_mass_kg: p.shank_mass_kg * self.shank_mass,
            thigh_length_m: p.thigh_length_m * self.thigh_length,
            shank_length_m: p.shank_length_m * self.shank_length,
            gravity_m_s2: p.gravity_m_s2,
        }
    }

    fn is_identity(&self) -> bool {
        *self == Self::default()
    }
}

/// What disturbs the swings a controller is scored on (`[scenario.disturbance]`): a push, sensor
/// noise and a changed plant, each off by default. It applies to evaluation swings (`grp eval`,
/// `grp simulate`, the Python `evaluate` and `simulate`, the Gymnasium environment), never to
/// the demonstrations a model is trained on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceConfig {
    /// The torque pulse.
    pub push: PushConfig,
    /// The sensor noise.
    pub noise: NoiseConfig,
    /// The plant the swings run on.
    pub plant_scale: PlantScale,
    /// Seed of the draws (push start and signs, noise); swing i of a set draws from this seed
    /// and i alone. Default [`DEFAULT_DISTURBANCE_SEED`] = 20240010.
    #[serde(with = "crate::seed")]
    #[schemars(with = "u64")]
    pub seed: u64,
}

impl Default for DisturbanceConfig {
    fn default() -> Self {
        DisturbanceConfig {
            push: PushConfig::default(),
            noise: NoiseConfig::default(),
            plant_scale: PlantScale::default(),
            seed: DEFAULT_DISTURBANCE_SEED,
        }
    }
}

fn invalid(name: &'static str, value: f64, reason: impl Into<String>) -> SimError {
    SimError::InvalidParameter {
        name,
        value,
        reason: reason.into(),
    }
}

impl DisturbanceConfig {
    /// True when nothing is disturbed (the seed aside): no push, no noise, the scenario's
    /// plant.
    pub fn is_none(&self) -> bool {
        !self.has_push() && !self.has_noise() && self.plant_scale.is_identity()
    }

    /// True when a push amplitude is not 0.
    pub fn has_push(&self) -> bool {
        self.push.hip_nm != 0.0 || self.push.knee_nm != 0.0
    }

    /// True when a noise σ is not 0.
    pub fn has_noise(&self) -> bool {
        self.noise.sigmas().iter().any(|&s| s != 0.0)
    }

    /// Checks every field against `sc` (the scaled plant must be a valid plant too).
    pub fn validate(&self, sc: &Scenario) -> Result<(), SimError> {
        let p = &self.push;
        for (name, v) in [
            ("disturbance.push.hip_nm", p.hip_nm),
            ("disturbance.push.knee_nm", p.knee_nm),
        ] {
            if !(v.is_finite() && (0.0..=MAX_PUSH_NM).contains(&v)) {
                return Err(invalid(
                    name,
                    v,
                    format!(
                        "an amplitude in N·m in [0, {MAX_PUSH_NM:e}]; the sign comes from \
                         disturbance.push.sign"
                    ),
                ));
            }
        }
        // A pulse longer than the swing acts over the rest of it: only the sign and finiteness
        // are checked, so that a short scenario stays valid with the default duration.
        if !(p.duration_s.is_finite() && p.duration_s > 0.0) {
            return Err(invalid(
                "disturbance.push.duration_s",
                p.duration_s,
                "a duration in s, > 0; default 0.02",
            ));
        }
        let [lo, hi] = p.start_window;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= 1.0) {
            return Err(SimError::InvalidRange {
                name: "disturbance.push.start_window",
                low: lo,
                high: hi,
                reason: "fractions of the swing with 0 <= low <= high <= 1; default [0.1, 0.6]"
                    .into(),
            });
        }
        let n = &self.noise;
        for (name, v) in [
            ("disturbance.noise.hip_angle_rad", n.hip_angle_rad),
            ("disturbance.noise.knee_angle_rad", n.knee_angle_rad),
            ("disturbance.noise.hip_velocity_rad_s", n.hip_velocity_rad_s),
            (
                "disturbance.noise.knee_velocity_rad_s",
                n.knee_velocity_rad_s,
            ),
        ] {
            if !(v.is_finite() && (0.0..=MAX_NOISE).contains(&v)) {
                return Err(invalid(
                    name,
                    v,
                    format!("a standard deviation in [0, {MAX_NOISE}]; default 0 (no noise)"),
                ));
            }
        }
        let s = &self.plant_scale;
        for (name, v) in [
            ("disturbance.plant_scale.thigh_mass", s.thigh_mass),
            ("disturbance.plant_scale.shank_mass", s.shank_mass),
            ("disturbance.plant_scale.thigh_length", s.thigh_length),
            ("disturbance.plant_scale.shank_length", s.shank_length),
        ] {
            if !(v.is_finite() && (1.0 / MAX_PLANT_SCALE..=MAX_PLANT_SCALE).contains(&v)) {
                return Err(invalid(
                    name,
                    v,
                    format!(
                        "a factor in [{}, {MAX_PLANT_SCALE}]; default 1 (the scenario's plant)",
                        1.0 / MAX_PLANT_SCALE
                    ),
                ));
            }
        }
        s.apply(sc.plant()).validate()
    }

    /// The disturbance of swing `swing` of a set, whose target controller's undisturbed swing
    /// from the same initial condition lasts `nominal_steps` steps (the push window's
    /// reference). Depends on the seed, `swing` and `nominal_steps` only.
    ///
    /// Draws, from `ChaCha8Rng::seed_from_u64(mix(seed, swing))`: the start fraction u (the start
    /// step is ⌊(lo + (hi − lo) u) · nominal_steps⌉), the hip sign, the knee sign, then the
    /// seed of the noise stream.
    pub fn draw(&self, sc: &Scenario, swing: usize, nominal_steps: usize) -> SwingDisturbance {
        let mut rng = ChaCha8Rng::seed_from_u64(mix(self.seed, swing as u64));
        let [lo, hi] = self.push.start_window;
        let start = lo + (hi - lo) * unit(&mut rng);
        let hip_sign = sign_bit(&mut rng);
        let knee_sign = sign_bit(&mut rng);
        let noise_seed = rng.next_u64();
        let (hip_sign, knee_sign) = match self.push.sign {
            PushSign::Random => (hip_sign, knee_sign),
            PushSign::Same => (hip_sign, hip_sign),
            PushSign::Positive => (1.0, 1.0),
            PushSign::Negative => (-1.0, -1.0),
        };
        let push = self.has_push().then(|| Push {
            start_step: (start * nominal_steps as f64).round() as usize,
            steps: ((self.push.duration_s / sc.dt_s()).round() as usize).max(1),
            torque: Torque {
                hip_nm: hip_sign * self.push.hip_nm,
                knee_nm: knee_sign * self.push.knee_nm,
            },
        });
        SwingDisturbance {
            push,
            noise: self.has_noise().then(|| Noise {
                sigma: self.noise.sigmas(),
                seed: noise_seed,
            }),
            plant: (!self.plant_scale.is_identity()).then(|| self.plant_scale.apply(sc.plant())),
        }
    }
}

/// SplitMix64 of the seed and the index: distinct, well-mixed streams for each swing.
fn mix(seed: u64, i: u64) -> u64 {
    let mut z = seed
        ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0x6A09_E667_F3BC_C909);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from the top 53 bits (as the scenario's draws).
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

fn sign_bit(rng: &mut ChaCha8Rng) -> f64 {
    if rng.next_u64() >> 63 == 0 { 1.0 } else { -1.0 }
}

/// One torque pulse: `torque` added to the commanded torque over steps
/// `start_step .. start_step + steps`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Push {
    /// First step of the pulse.
    pub start_step: usize,
    /// Number of steps.
    pub steps: usize,
    /// The torque added, N·m.
    pub torque: Torque,
}

impl Push {
    /// The torque the pulse adds at `step` (zero outside it).
    #[inline]
    pub fn at(&self, step: usize) -> Torque {
        if step >= self.start_step && step - self.start_step < self.steps {
            self.torque
        } else {
            Torque::default()
        }
    }
}

/// Sensor noise of one swing: σ per channel (Φ_h, Φ_k, Φ̇_h, Φ̇_k) and the seed of its stream.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Noise {
    /// σ of Φ_h (rad), Φ_k (rad), Φ̇_h (rad/s), Φ̇_k (rad/s).
    pub sigma: [f64; 4],
    /// Seed of the noise stream.
    pub seed: u64,
}

/// The realised disturbance of one swing ([`DisturbanceConfig::draw`]); the default disturbs
/// nothing.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct SwingDisturbance {
    /// The pulse, if any.
    pub push: Option<Push>,
    /// The sensor noise, if any.
    pub noise: Option<Noise>,
    /// The plant the swing runs on, when it is not the scenario's.
    pub plant: Option<PlantParams>,
}

impl SwingDisturbance {
    /// True when nothing is disturbed.
    pub fn is_none(&self) -> bool {
        self.push.is_none() && self.noise.is_none() && self.plant.is_none()
    }

    /// The push torque at `step` (zero without a push).
    #[inline]
    pub fn push_at(&self, step: usize) -> Torque {
        self.push.map_or(Torque::default(), |p| p.at(step))
    }

    /// The torque held during `step` when the controller commands `tau`: `tau` plus the push
    /// (`tau` itself, bit for bit, without a push).
    #[inline]
    pub(crate) fn held(&self, step: usize, tau: Torque) -> Torque {
        match self.push {
            Some(p) => {
                let f = p.at(step);
                Torque {
                    hip_nm: tau.hip_nm + f.hip_nm,
                    knee_nm: tau.knee_nm + f.knee_nm,
                }
            }
            None => tau,
        }
    }
}

/// What a controller sees of the state `s` (kinematics `kin` on the moving plant): the next
/// noisy copy from `noise` (if any), with its kinematics on the plant the controller knows,
/// `seen_plant`; without noise `s` itself, and `kin` unless the moving plant differs.
#[inline]
pub(crate) fn observe(
    noise: Option<&mut NoiseStream>,
    seen_plant: &PlantParams,
    plant_differs: bool,
    s: &State,
    kin: Kinematics,
) -> (State, Kinematics) {
    match noise {
        Some(n) => {
            let o = n.observe(s);
            (o, kinematics(seen_plant, &o))
        }
        None if plant_differs => (*s, kinematics(seen_plant, s)),
        None => (*s, kin),
    }
}

/// The stream of noisy observations of one swing: one draw of four standard normals per
/// observed state, in step order (Box–Muller on the draws of a `ChaCha8Rng`), so every
/// controller sees the same noise at the same step.
#[derive(Clone, Debug)]
pub(crate) struct NoiseStream {
    sigma: [f64; 4],
    rng: ChaCha8Rng,
}

impl NoiseStream {
    pub(crate) fn new(n: &Noise) -> Self {
        NoiseStream {
            sigma: n.sigma,
            rng: ChaCha8Rng::seed_from_u64(n.seed),
        }
    }

    fn normal_pair(&mut self) -> (f64, f64) {
        // u1 in (0, 1]: ln never sees 0.
        let u1 = 1.0 - unit(&mut self.rng);
        let u2 = unit(&mut self.rng);
        let r = (-2.0 * u1.ln()).sqrt();
        let t = std::f64::consts::TAU * u2;
        (r * t.cos(), r * t.sin())
    }

    /// `s` as the controller sees it at the next step. A channel with σ = 0 is passed through
    /// unchanged (bit for bit).
    pub(crate) fn observe(&mut self, s: &State) -> State {
        let (a, b) = self.normal_pair();
        let (c, d) = self.normal_pair();
        let add = |x: f64, sigma: f64, z: f64| if sigma == 0.0 { x } else { x + sigma * z };
        State {
            hip_angle_rad: add(s.hip_angle_rad, self.sigma[0], a),
            knee_angle_rad: add(s.knee_angle_rad, self.sigma[1], b),
            hip_velocity_rad_s: add(s.hip_velocity_rad_s, self.sigma[2], c),
            knee_velocity_rad_s: add(s.knee_velocity_rad_s, self.sigma[3], d),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_depend_on_seed_and_swing_only() {
        let sc = Scenario::default();
        let cfg = DisturbanceConfig {
            push: PushConfig {
                hip_nm: 100.0,
                knee_nm: 25.0,
                ..PushConfig::default()
            },
            noise: NoiseConfig {
                hip_angle_rad: 0.01,
                ..NoiseConfig::default()
            },
            ..DisturbanceConfig::default()
        };
        cfg.validate(&sc).unwrap();
        let a: Vec<_> = (0..50).map(|i| cfg.draw(&sc, i, 400)).collect();
        let b: Vec<_> = (0..50).map(|i| cfg.draw(&sc, i, 400)).collect();
        assert_eq!(a, b);
        // Starts inside the window, 20 steps long, both signs seen on each joint.
        for d in &a {
            let p = d.push.unwrap();
            assert!((40..=240).contains(&p.start_step), "{p:?}");
            assert_eq!(p.steps, 20);
            assert_eq!(p.torque.hip_nm.abs(), 100.0);
            assert_eq!(p.torque.knee_nm.abs(), 25.0);
        }
        for joint in [|t: Torque| t.hip_nm, |t: Torque| t.knee_nm] {
            let pos = a
                .iter()
                .filter(|d| joint(d.push.unwrap().torque) > 0.0)
                .count();
            assert!((10..=40).contains(&pos), "{pos} positive of 50");
        }
        let other = DisturbanceConfig {
            seed: 7,
            ..cfg.clone()
        };
        assert_ne!(other.draw(&sc, 0, 400), a[0]);
        assert_ne!(a[0], a[1]);
    }

    #[test]
    fn a_push_acts_over_its_steps_only() {
        let p = Push {
            start_step: 10,
            steps: 3,
            torque: Torque {
                hip_nm: 5.0,
                knee_nm: -2.0,
            },
        };
        let on: Vec<usize> = (0..20).filter(|&i| p.at(i) != Torque::default()).collect();
        assert_eq!(on, vec![10, 11, 12]);
    }

    #[test]
    fn the_noise_stream_is_standard_normal() {
        let mut s = NoiseStream::new(&Noise {
            sigma: [1.0; 4],
            seed: 3,
        });
        let zero = State {
            hip_angle_rad: 0.0,
            knee_angle_rad: 0.0,
            hip_velocity_rad_s: 0.0,
            knee_velocity_rad_s: 0.0,
        };
        let n = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let o = s.observe(&zero);
            for x in [
                o.hip_angle_rad,
                o.knee_angle_rad,
                o.hip_velocity_rad_s,
                o.knee_velocity_rad_s,
            ] {
                sum += x;
                sq += x * x;
            }
        }
        let m = sum / (4 * n) as f64;
        let var = sq / (4 * n) as f64 - m * m;
        assert!(m.abs() < 0.02, "mean {m}");
        assert!((var - 1.0).abs() < 0.03, "variance {var}");
    }

    #[test]
    fn bad_values_are_refused_by_name() {
        let sc = Scenario::default();
        let check = |edit: &dyn Fn(&mut DisturbanceConfig), name: &str| {
            let mut c = DisturbanceConfig::default();
            edit(&mut c);
            let e = c.validate(&sc).unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        };
        check(&|c| c.push.hip_nm = -1.0, "disturbance.push.hip_nm");
        check(&|c| c.push.knee_nm = f64::NAN, "disturbance.push.knee_nm");
        check(&|c| c.push.duration_s = 0.0, "disturbance.push.duration_s");
        check(
            &|c| c.push.start_window = [0.7, 0.2],
            "disturbance.push.start_window",
        );
        check(
            &|c| c.noise.knee_velocity_rad_s = -0.1,
            "disturbance.noise.knee_velocity_rad_s",
        );
        check(
            &|c| c.plant_scale.thigh_mass = 0.0,
            "disturbance.plant_scale.thigh_mass",
        );
        assert!(DisturbanceConfig::default().is_none());
    }
}
