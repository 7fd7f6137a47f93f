//! The benchmark scenario (`docs/spec.md#scenario`): configuration, validation and seeded
//! initial conditions.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::disturbance::DisturbanceConfig;
use crate::error::{InitialField, SimError};
use crate::gains::{ControllerGains, MAX_RATE_RAD_S};
use crate::plant::PlantParams;
use crate::state::State;

/// What varies between swings of a scenario: the target and the initial joint velocities.
/// (The initial angles belong to the [`Scenario`].)
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialCondition {
    /// Target leg angle α_tgt, rad, in (0, π).
    pub alpha_tgt_rad: f64,
    /// Initial hip velocity Φ̇_h0, rad/s.
    pub hip_velocity_rad_s: f64,
    /// Initial knee velocity Φ̇_k0, rad/s.
    pub knee_velocity_rad_s: f64,
}

impl InitialCondition {
    /// The initial condition of a swing given by hand (`grp simulate`, `grp_model.simulate`,
    /// the Python environment's `reset`), checked once for all of them: every value finite,
    /// `alpha_tgt_deg` in (0, 180) and each velocity within ±[`MAX_RATE_RAD_S`] (100 rad/s; the
    /// training ranges are −4…0 and −7…−1). The error names the quantity
    /// ([`SimError::InvalidInitialCondition`]).
    pub fn new(
        alpha_tgt_deg: f64,
        hip_velocity_rad_s: f64,
        knee_velocity_rad_s: f64,
    ) -> Result<InitialCondition, SimError> {
        let bad = |field, value, reason: String| SimError::InvalidInitialCondition {
            field,
            value,
            reason,
        };
        for (field, v) in [
            (InitialField::AlphaTgtDeg, alpha_tgt_deg),
            (InitialField::HipVelocity, hip_velocity_rad_s),
            (InitialField::KneeVelocity, knee_velocity_rad_s),
        ] {
            if !v.is_finite() {
                return Err(bad(field, v, "must be a finite number".into()));
            }
        }
        if !(alpha_tgt_deg > 0.0 && alpha_tgt_deg < 180.0) {
            return Err(bad(
                InitialField::AlphaTgtDeg,
                alpha_tgt_deg,
                "must be in (0, 180) degrees (foot in front of and below the hip; the training \
                 range is 50–85)"
                    .into(),
            ));
        }
        for (field, v) in [
            (InitialField::HipVelocity, hip_velocity_rad_s),
            (InitialField::KneeVelocity, knee_velocity_rad_s),
        ] {
            if v.abs() > MAX_RATE_RAD_S {
                return Err(bad(
                    field,
                    v,
                    format!(
                        "must be within ±{MAX_RATE_RAD_S} rad/s (the training ranges are −4 to 0 \
                         for the hip and −7 to −1 for the knee)"
                    ),
                ));
            }
        }
        Ok(InitialCondition {
            alpha_tgt_rad: alpha_tgt_deg.to_radians(),
            hip_velocity_rad_s,
            knee_velocity_rad_s,
        })
    }
}

/// Default seed of the training set (40 swings).
pub const DEFAULT_TRAIN_SEED: u64 = 20_240_001;
/// Default seed of the test set (20 swings); distinct from [`DEFAULT_TRAIN_SEED`].
pub const DEFAULT_TEST_SEED: u64 = 20_240_002;
/// Default seed of the validation set (20 swings), on which hyper-parameters are chosen;
/// distinct from the training and test seeds (and from `grp reproduce`'s default extra test
/// seed 20240003).
pub const DEFAULT_VALIDATION_SEED: u64 = 20_240_004;

/// Most steps of one swing, `t_max_s / dt_s` (the default is 1000). A swing records about
/// 121 bytes per step (time, state, torque, phase, 8 features), so one that runs to `t_max_s`
/// at this bound holds about 121 MB.
pub const MAX_STEPS_PER_SWING: usize = 1_000_000;

/// Everything that defines the benchmark, as plain serde data. Defaults: `docs/spec.md#scenario`.
///
/// Degrees appear only in the fields whose names end in `_deg`; [`ScenarioConfig::validate`]
/// turns the config into a [`Scenario`] in radians.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// Plant parameters (paper values by default).
    pub plant: PlantParams,
    /// Target-controller gains (Table I by default).
    pub gains: ControllerGains,
    /// Integration step, s; > 0 and ≤ `t_max_s`. Default 0.001.
    pub dt_s: f64,
    /// Longest swing, s; a swing without touchdown by then ends as `timeout`. Default 1.0.
    pub t_max_s: f64,
    /// l_td, m: once armed, touchdown is when y_foot ≤ −l_td sin α_tgt; in (0, l0]. Default 0.97.
    pub touchdown_length_m: f64,
    /// Initial hip angle Φ_h0, degrees. Default 220.
    pub initial_hip_angle_deg: f64,
    /// Initial knee angle Φ_k0, degrees. Default 175.
    pub initial_knee_angle_deg: f64,
    /// Range of the initial hip velocity Φ̇_h0 (uniform), rad/s. Default [−4, 0].
    pub hip_velocity_range_rad_s: [f64; 2],
    /// Range of the initial knee velocity Φ̇_k0 (uniform), rad/s. Default [−7, −1].
    pub knee_velocity_range_rad_s: [f64; 2],
    /// Range of the target leg angle α_tgt (uniform in degrees), degrees, inside (0, 180).
    /// Default [50, 85].
    pub alpha_tgt_range_deg: [f64; 2],
    /// Number of training swings. Default 40.
    pub train_swings: usize,
    /// Number of test swings. Default 20.
    pub test_swings: usize,
    /// Seed of the training set. Default [`DEFAULT_TRAIN_SEED`] = 20240001.
    #[serde(with = "crate::seed")]
    #[schemars(with = "u64")]
    pub train_seed: u64,
    /// Seed of the test set. Default [`DEFAULT_TEST_SEED`] = 20240002.
    #[serde(with = "crate::seed")]
    #[schemars(with = "u64")]
    pub test_seed: u64,
    /// Number of validation swings: the set hyper-parameters are chosen on, so that the test
    /// swings only score the choice. Default 20.
    pub validation_swings: usize,
    /// Seed of the validation set; must differ from `train_seed` and `test_seed`. Default
    /// [`DEFAULT_VALIDATION_SEED`] = 20240004.
    #[serde(with = "crate::seed")]
    #[schemars(with = "u64")]
    pub validation_seed: u64,
    /// What disturbs the swings controllers are scored on: pushes, sensor noise, a changed
    /// plant (`[scenario.disturbance]`; nothing by default). Never applied to the
    /// demonstrations.
    pub disturbance: DisturbanceConfig,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        Self {
            plant: PlantParams::default(),
            gains: ControllerGains::default(),
            dt_s: 1e-3,
            t_max_s: 1.0,
            touchdown_length_m: 0.97,
            initial_hip_angle_deg: 220.0,
            initial_knee_angle_deg: 175.0,
            hip_velocity_range_rad_s: [-4.0, 0.0],
            knee_velocity_range_rad_s: [-7.0, -1.0],
            alpha_tgt_range_deg: [50.0, 85.0],
            train_swings: 40,
            test_swings: 20,
            train_seed: DEFAULT_TRAIN_SEED,
            test_seed: DEFAULT_TEST_SEED,
            validation_swings: 20,
            validation_seed: DEFAULT_VALIDATION_SEED,
            disturbance: DisturbanceConfig::default(),
        }
    }
}

fn check_range(name: &'static str, r: [f64; 2], unit: &str) -> Result<(), SimError> {
    let [low, high] = r;
    if !low.is_finite() || !high.is_finite() || low > high {
        return Err(SimError::InvalidRange {
            name,
            low,
            high,
            reason: format!("give two finite values [low, high] in {unit} with low <= high"),
        });
    }
    Ok(())
}

/// A velocity range within ±[`MAX_RATE_RAD_S`] (issue 14: `[-1e300, 1e300]` was reported
/// as a non-finite initial state).
fn check_velocity_range(name: &'static str, r: [f64; 2], default: &str) -> Result<(), SimError> {
    check_range(name, r, "rad/s")?;
    let [low, high] = r;
    if low.abs() > MAX_RATE_RAD_S || high.abs() > MAX_RATE_RAD_S {
        return Err(SimError::InvalidRange {
            name,
            low,
            high,
            reason: format!(
                "initial joint velocities are physically meaningless past ±{MAX_RATE_RAD_S} rad/s; \
                 default {default}"
            ),
        });
    }
    Ok(())
}

impl ScenarioConfig {
    /// Validates every field and returns the scenario in radians.
    pub fn validate(&self) -> Result<Scenario, SimError> {
        self.plant.validate()?;
        let l0 = self.plant.full_length_m();
        self.gains.validate(l0)?;
        crate::plant::positive("dt_s", self.dt_s, "a time step in s (default 0.001)")?;
        crate::plant::positive("t_max_s", self.t_max_s, "a duration in s (default 1.0)")?;
        if self.dt_s > self.t_max_s {
            return Err(SimError::InvalidParameter {
                name: "dt_s",
                value: self.dt_s,
                reason: format!("must not exceed t_max_s = {} s", self.t_max_s),
            });
        }
        let steps = (self.t_max_s / self.dt_s - 1e-9).ceil();
        if steps > MAX_STEPS_PER_SWING as f64 {
            // Blame the one that is off: a step finer than the default, else the duration.
            let (name, value) = if self.dt_s < Self::default().dt_s {
                ("dt_s", self.dt_s)
            } else {
                ("t_max_s", self.t_max_s)
            };
            return Err(SimError::InvalidParameter {
                name,
                value,
                reason: format!(
                    "t_max_s / dt_s = {} s / {} s = {steps:e} steps per swing exceeds the bound \
                     of {MAX_STEPS_PER_SWING} (a swing's record grows with its steps): use \
                     dt_s ≥ {:e} s, or t_max_s ≤ {:e} s",
                    self.t_max_s,
                    self.dt_s,
                    self.t_max_s / MAX_STEPS_PER_SWING as f64,
                    self.dt_s * MAX_STEPS_PER_SWING as f64
                ),
            });
        }
        let l_td = self.touchdown_length_m;
        if !l_td.is_finite() || l_td <= 0.0 || l_td > l0 {
            return Err(SimError::InvalidParameter {
                name: "touchdown_length_m",
                value: l_td,
                reason: format!(
                    "must be in (0, l0] with l0 = {l0} m (the straight leg); default 0.97"
                ),
            });
        }
        for (name, v) in [
            ("initial_hip_angle_deg", self.initial_hip_angle_deg),
            ("initial_knee_angle_deg", self.initial_knee_angle_deg),
        ] {
            if !v.is_finite() {
                return Err(SimError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be a finite angle in degrees".into(),
                });
            }
            crate::plant::at_most(name, v, 720.0, "degrees (defaults 220 and 175)")?;
        }
        check_velocity_range(
            "hip_velocity_range_rad_s",
            self.hip_velocity_range_rad_s,
            "[-4, 0]",
        )?;
        check_velocity_range(
            "knee_velocity_range_rad_s",
            self.knee_velocity_range_rad_s,
            "[-7, -1]",
        )?;
        check_range("alpha_tgt_range_deg", self.alpha_tgt_range_deg, "degrees")?;
        let [alo, ahi] = self.alpha_tgt_range_deg;
        if alo <= 0.0 || ahi >= 180.0 {
            return Err(SimError::InvalidRange {
                name: "alpha_tgt_range_deg",
                low: alo,
                high: ahi,
                reason: "the target leg angle must lie strictly inside (0, 180) degrees \
                         (foot in front of and below the hip); default [50, 85]"
                    .into(),
            });
        }
        for (other, seed) in [
            ("train_seed", self.train_seed),
            ("test_seed", self.test_seed),
        ] {
            if self.validation_seed == seed {
                return Err(SimError::InvalidSeed {
                    name: "validation_seed",
                    value: self.validation_seed,
                    reason: format!(
                        "equals {other}; the validation swings must be new swings, so choose \
                         another seed (default {DEFAULT_VALIDATION_SEED})"
                    ),
                });
            }
        }
        let initial_hip_angle_rad = self.initial_hip_angle_deg.to_radians();
        let initial_knee_angle_rad = self.initial_knee_angle_deg.to_radians();
        let sc = Scenario {
            config: self.clone(),
            plant: self.plant,
            gains: self.gains,
            dt_s: self.dt_s,
            t_max_s: self.t_max_s,
            max_steps: steps as usize,
            touchdown_length_m: l_td,
            full_length_m: l0,
            initial_hip_angle_rad,
            initial_knee_angle_rad,
            alpha_tgt_range_rad: [alo.to_radians(), ahi.to_radians()],
        };
        self.disturbance.validate(&sc)?;
        Ok(sc)
    }
}

/// A validated scenario, in radians. Build it with [`ScenarioConfig::validate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    config: ScenarioConfig,
    plant: PlantParams,
    gains: ControllerGains,
    dt_s: f64,
    t_max_s: f64,
    max_steps: usize,
    touchdown_length_m: f64,
    full_length_m: f64,
    initial_hip_angle_rad: f64,
    initial_knee_angle_rad: f64,
    alpha_tgt_range_rad: [f64; 2],
}

impl Default for Scenario {
    /// The default benchmark (`docs/spec.md#scenario`).
    fn default() -> Self {
        ScenarioConfig::default()
            .validate()
            .expect("the default scenario config is valid")
    }
}

impl Scenario {
    /// The config this scenario was validated from.
    pub fn config(&self) -> &ScenarioConfig {
        &self.config
    }
    /// Plant parameters.
    pub fn plant(&self) -> &PlantParams {
        &self.plant
    }
    /// Target-controller gains.
    pub fn gains(&self) -> &ControllerGains {
        &self.gains
    }
    /// Integration step, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
    /// Longest swing, s.
    pub fn t_max_s(&self) -> f64 {
        self.t_max_s
    }
    /// Number of steps in a swing that times out: ⌈t_max / dt⌉ (with a 1e-9 tolerance, so
    /// 1.0 / 0.001 gives 1000).
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }
    /// l_td, m.
    pub fn touchdown_length_m(&self) -> f64 {
        self.touchdown_length_m
    }
    /// Straight-leg length l0 = l_t + l_s, m.
    pub fn full_length_m(&self) -> f64 {
        self.full_length_m
    }
    /// Initial hip angle Φ_h0, rad.
    pub fn initial_hip_angle_rad(&self) -> f64 {
        self.initial_hip_angle_rad
    }
    /// Initial knee angle Φ_k0, rad.
    pub fn initial_knee_angle_rad(&self) -> f64 {
        self.initial_knee_angle_rad
    }
    /// Range of α_tgt, rad.
    pub fn alpha_tgt_range_rad(&self) -> [f64; 2] {
        self.alpha_tgt_range_rad
    }
    /// What disturbs the evaluation swings (`[scenario.disturbance]`).
    pub fn disturbance(&self) -> &DisturbanceConfig {
        &self.config.disturbance
    }
    /// This scenario with another (validated) disturbance.
    pub fn with_disturbance(&self, d: DisturbanceConfig) -> Result<Scenario, SimError> {
        ScenarioConfig {
            disturbance: d,
            ..self.config.clone()
        }
        .validate()
    }
    /// Range of Φ̇_h0, rad/s.
    pub fn hip_velocity_range_rad_s(&self) -> [f64; 2] {
        self.config.hip_velocity_range_rad_s
    }
    /// Range of Φ̇_k0, rad/s.
    pub fn knee_velocity_range_rad_s(&self) -> [f64; 2] {
        self.config.knee_velocity_range_rad_s
    }
    /// The state a swing with this initial condition starts from: the scenario's initial
    /// angles and the condition's velocities. (Not validated; [`rollout`](crate::rollout)
    /// checks it.)
    pub fn initial_state(&self, ic: &InitialCondition) -> State {
        State {
            hip_angle_rad: self.initial_hip_angle_rad,
            knee_angle_rad: self.initial_knee_angle_rad,
            hip_velocity_rad_s: ic.hip_velocity_rad_s,
            knee_velocity_rad_s: ic.knee_velocity_rad_s,
        }
    }
    /// The training set: `train_swings` conditions from `train_seed`.
    pub fn training_set(&self) -> Vec<InitialCondition> {
        sample_initial_conditions(self, self.config.train_swings, self.config.train_seed)
    }
    /// The test set: `test_swings` conditions from `test_seed`.
    pub fn test_set(&self) -> Vec<InitialCondition> {
        sample_initial_conditions(self, self.config.test_swings, self.config.test_seed)
    }
    /// The validation set: `validation_swings` conditions from `validation_seed`.
    pub fn validation_set(&self) -> Vec<InitialCondition> {
        sample_initial_conditions(
            self,
            self.config.validation_swings,
            self.config.validation_seed,
        )
    }
}

/// A uniform draw in [0, 1) from the top 53 bits of one `u64`: defined here rather than
/// through `rand`'s distributions so the stream cannot change with a `rand` release.
#[inline]
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[inline]
fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    lo + (hi - lo) * unit(rng)
}

/// `n` initial conditions drawn from `seed`, portable and stable across platforms and
/// crate versions.
///
/// The generator is `ChaCha8Rng::seed_from_u64(seed)` (value-stable by `rand_chacha`'s
/// guarantee); each uniform draw is lo + (hi − lo) u with u = (next_u64 ≫ 11) · 2⁻⁵³. Per
/// swing, in order: α_tgt (uniform in degrees, then converted), Φ̇_h0, Φ̇_k0. The first k
/// conditions do not depend on n.
pub fn sample_initial_conditions(sc: &Scenario, n: usize, seed: u64) -> Vec<InitialCondition> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cfg = &sc.config;
    (0..n)
        .map(|_| {
            let alpha_tgt_deg = uniform(&mut rng, cfg.alpha_tgt_range_deg);
            let hip = uniform(&mut rng, cfg.hip_velocity_range_rad_s);
            let knee = uniform(&mut rng, cfg.knee_velocity_range_rad_s);
            InitialCondition {
                alpha_tgt_rad: alpha_tgt_deg.to_radians(),
                hip_velocity_rad_s: hip,
                knee_velocity_rad_s: knee,
            }
        })
        .collect()
}

#[cfg(test)]
mod physical_bounds {
    use super::*;

    /// Issue 14: values that passed validation but could not work are refused by name.
    #[test]
    fn meaningless_values_are_refused_by_name() {
        let check = |edit: &dyn Fn(&mut ScenarioConfig), name: &str| {
            let mut c = ScenarioConfig::default();
            edit(&mut c);
            let e = c.validate().unwrap_err().to_string();
            assert!(
                e.contains(name) && e.contains("physically meaningless"),
                "{e}"
            );
        };
        check(&|c| c.plant.gravity_m_s2 = 1e30, "plant.gravity_m_s2");
        check(&|c| c.plant.thigh_mass_kg = 1e9, "plant.thigh_mass_kg");
        check(&|c| c.plant.shank_length_m = 1e4, "plant.shank_length_m");
        check(&|c| c.gains.kp = 1e300, "gains.kp");
        check(&|c| c.gains.k_ext = 1e6, "gains.k_ext");
        check(
            &|c| c.gains.alpha_rate_max_rad_s = 1e9,
            "gains.alpha_rate_max_rad_s",
        );
        check(
            &|c| c.hip_velocity_range_rad_s = [-1e300, 1e300],
            "hip_velocity_range_rad_s",
        );
        check(
            &|c| c.knee_velocity_range_rad_s = [-101.0, -1.0],
            "knee_velocity_range_rad_s",
        );
        check(&|c| c.initial_hip_angle_deg = 1e6, "initial_hip_angle_deg");
        // At the bounds they are accepted.
        let mut c = ScenarioConfig::default();
        c.plant.gravity_m_s2 = crate::MAX_GRAVITY_M_S2;
        c.gains.kp = crate::MAX_GAIN;
        c.hip_velocity_range_rad_s = [-crate::MAX_RATE_RAD_S, crate::MAX_RATE_RAD_S];
        c.validate().unwrap();
    }
}
