//! The disturbance flags of `grp eval` and `grp simulate`: a push, sensor noise and a changed
//! plant on top of the scenario's `[scenario.disturbance]` (`--disturbance FILE` gives that
//! table from a file of its own; each flag then overrides one of its fields).

use std::path::PathBuf;

use anyhow::Context;
use grp_jobs::policy::Guard;
use swingleg_sim::{DisturbanceConfig, PushSign, Scenario};

use super::{Code, Failure, WithCode, usage};

/// The values of `--push-sign`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SignArg {
    /// Each joint's sign at random, independently, per swing.
    Random,
    /// One random sign per swing for both joints.
    Same,
    /// Always positive (raises Φ_h, extends the knee).
    Positive,
    /// Always negative.
    Negative,
}

impl From<SignArg> for PushSign {
    fn from(s: SignArg) -> Self {
        match s {
            SignArg::Random => PushSign::Random,
            SignArg::Same => PushSign::Same,
            SignArg::Positive => PushSign::Positive,
            SignArg::Negative => PushSign::Negative,
        }
    }
}

/// Disturbance flags (`docs/disturbances.md`).
#[derive(Debug, Default, clap::Args)]
#[command(next_help_heading = "Disturbances (all controllers meet the same draws)")]
pub struct DisturbanceArgs {
    /// A TOML file holding a `[scenario.disturbance]` table's content (`[push]`, `[noise]`,
    /// `[plant_scale]`, `seed`); the flags below override its fields.
    #[arg(long, value_name = "FILE.toml")]
    pub disturbance: Option<PathBuf>,
    /// Amplitude of a torque pulse on the hip, N·m.
    #[arg(long, value_name = "NM", allow_negative_numbers = true)]
    pub push_hip_nm: Option<f64>,
    /// Amplitude of a torque pulse on the knee, N·m.
    #[arg(long, value_name = "NM", allow_negative_numbers = true)]
    pub push_knee_nm: Option<f64>,
    /// Duration of the pulse, s [default: 0.02].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub push_duration_s: Option<f64>,
    /// Window the pulse starts in, as fractions of the target controller's undisturbed swing
    /// [default: 0.1,0.6].
    #[arg(
        long,
        value_name = "LOW,HIGH",
        value_delimiter = ',',
        num_args = 2,
        allow_negative_numbers = true
    )]
    pub push_window: Option<Vec<f64>>,
    /// Sign of the pulse [default: random].
    #[arg(long, value_enum, value_name = "RULE")]
    pub push_sign: Option<SignArg>,
    /// σ of Gaussian noise on both joint angles the controller sees, rad.
    #[arg(long, value_name = "RAD", allow_negative_numbers = true)]
    pub noise_angle_rad: Option<f64>,
    /// σ of Gaussian noise on both joint velocities the controller sees, rad/s.
    #[arg(long, value_name = "RAD_S", allow_negative_numbers = true)]
    pub noise_velocity_rad_s: Option<f64>,
    /// Factor on both segment masses of the simulated plant (the controllers are not told).
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub mass_scale: Option<f64>,
    /// Factor on both segment lengths of the simulated plant.
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub length_scale: Option<f64>,
    /// Seed of the disturbance draws [default: the scenario's, 20240010 in the built-in one].
    #[arg(long, value_name = "SEED")]
    pub disturbance_seed: Option<u64>,
    /// The learned pair's input clamp: inputs above (1 + MARGIN) × their training maximum are
    /// clamped there [default: 0; inf: no clamp].
    #[arg(long, value_name = "MARGIN", allow_negative_numbers = true)]
    pub guard_input_margin: Option<f64>,
    /// The learned pair's hip torque limit, N·m [default: 500; inf: none].
    #[arg(long, value_name = "NM", allow_negative_numbers = true)]
    pub hip_torque_limit_nm: Option<f64>,
    /// The learned pair's knee torque limit, N·m [default: 250; inf: none].
    #[arg(long, value_name = "NM", allow_negative_numbers = true)]
    pub knee_torque_limit_nm: Option<f64>,
    /// Drive the leg with the bare models: no input clamp, no torque limit.
    #[arg(long, conflicts_with_all = ["guard_input_margin", "hip_torque_limit_nm", "knee_torque_limit_nm"])]
    pub no_guard: bool,
}

impl DisturbanceArgs {
    /// The first disturbance flag given, if any (`--suite` sets its own disturbances).
    pub fn first_given(&self) -> Option<&'static str> {
        [
            ("--disturbance", self.disturbance.is_some()),
            ("--push-hip-nm", self.push_hip_nm.is_some()),
            ("--push-knee-nm", self.push_knee_nm.is_some()),
            ("--push-duration-s", self.push_duration_s.is_some()),
            ("--push-window", self.push_window.is_some()),
            ("--push-sign", self.push_sign.is_some()),
            ("--noise-angle-rad", self.noise_angle_rad.is_some()),
            (
                "--noise-velocity-rad-s",
                self.noise_velocity_rad_s.is_some(),
            ),
            ("--mass-scale", self.mass_scale.is_some()),
            ("--length-scale", self.length_scale.is_some()),
        ]
        .into_iter()
        .find_map(|(flag, given)| given.then_some(flag))
    }

    /// The learned controller's guard the flags ask for.
    pub fn guard(&self) -> Result<Guard, Failure> {
        if self.no_guard {
            return Ok(Guard::OFF);
        }
        let d = Guard::default();
        let g = Guard {
            input_margin: self.guard_input_margin.unwrap_or(d.input_margin),
            hip_torque_limit_nm: self.hip_torque_limit_nm.unwrap_or(d.hip_torque_limit_nm),
            knee_torque_limit_nm: self.knee_torque_limit_nm.unwrap_or(d.knee_torque_limit_nm),
        };
        g.validate().map_err(usage)?;
        Ok(g)
    }

    /// `sc` with its disturbance overridden by the file and the flags given.
    pub fn apply(&self, sc: &Scenario) -> Result<Scenario, Failure> {
        let mut d = match &self.disturbance {
            Some(path) => {
                let text = grp_jobs::input::read_text(path, grp_jobs::input::Kind::Config)
                    .code(Code::BadInput)?;
                let d: DisturbanceConfig = toml::from_str(&text)
                    .with_context(|| format!("invalid disturbance file {}", path.display()))
                    .code(Code::BadInput)?;
                sc.with_disturbance(d.clone())
                    .with_context(|| format!("invalid disturbance file {}", path.display()))
                    .code(Code::BadInput)?;
                d
            }
            None => sc.disturbance().clone(),
        };
        let set = |field: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *field = v;
            }
        };
        set(&mut d.push.hip_nm, self.push_hip_nm);
        set(&mut d.push.knee_nm, self.push_knee_nm);
        set(&mut d.push.duration_s, self.push_duration_s);
        if let Some(w) = &self.push_window {
            d.push.start_window = [w[0], w[1]];
        }
        if let Some(s) = self.push_sign {
            d.push.sign = s.into();
        }
        set(&mut d.noise.hip_angle_rad, self.noise_angle_rad);
        set(&mut d.noise.knee_angle_rad, self.noise_angle_rad);
        set(&mut d.noise.hip_velocity_rad_s, self.noise_velocity_rad_s);
        set(&mut d.noise.knee_velocity_rad_s, self.noise_velocity_rad_s);
        set(&mut d.plant_scale.thigh_mass, self.mass_scale);
        set(&mut d.plant_scale.shank_mass, self.mass_scale);
        set(&mut d.plant_scale.thigh_length, self.length_scale);
        set(&mut d.plant_scale.shank_length, self.length_scale);
        if let Some(seed) = self.disturbance_seed {
            d.seed = seed;
        }
        sc.with_disturbance(d)
            .map_err(|e| usage(format!("disturbance flags: {e}")))
    }
}
