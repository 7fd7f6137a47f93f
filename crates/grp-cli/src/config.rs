//! The resolved configuration of a run: the scenario, the two learners and the seeds.
//!
//! One TOML file holds all of it; `grp train` writes the resolved file next to its results so
//! that the run can be repeated with `--config`. Unknown keys are rejected with their name.

use grp_core::{GrpConfig, GrpError, ValidConfig};
use serde::{Deserialize, Serialize};
use swingleg_sim::{Scenario, ScenarioConfig, SimError};

/// The hip learner's default generator rate: the hip torque is dominated by a PD law that a
/// single generator represents almost exactly, and it fits best at a rate ~3× the knee's
/// (`docs/reproduction.md`).
pub const DEFAULT_HIP_MU: f64 = 1e-3;

/// Default master seed of a run (learner initial weights and episode shuffling).
pub const DEFAULT_SEED: u64 = 1;

/// Everything a training run depends on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Master seed: the hip and knee learners draw their initial weights and episode orders
    /// from seeds derived from it. Default 1.
    pub seed: u64,
    /// The swing-leg world: plant, target controller, scenario, training and test sets.
    pub scenario: ScenarioConfig,
    /// The hip learner (default: 1 layer, μ = [`DEFAULT_HIP_MU`], otherwise `GrpConfig`'s defaults).
    pub hip: GrpConfig,
    /// The knee learner (default: 3 layers).
    pub knee: GrpConfig,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            seed: DEFAULT_SEED,
            scenario: ScenarioConfig::default(),
            hip: GrpConfig {
                layers: 1,
                mu: DEFAULT_HIP_MU,
                ..GrpConfig::default()
            },
            knee: GrpConfig {
                layers: 3,
                ..GrpConfig::default()
            },
        }
    }
}

/// A [`RunConfig`] whose every part has been validated.
#[derive(Clone, Debug)]
pub struct ValidRun {
    /// The configuration as given (after defaults), for writing back out.
    pub config: RunConfig,
    /// The validated scenario.
    pub scenario: Scenario,
    /// The validated hip learner configuration.
    pub hip: ValidConfig,
    /// The validated knee learner configuration.
    pub knee: ValidConfig,
}

/// A configuration error, naming the section it comes from.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The TOML text does not parse or has unknown keys / wrong types.
    #[error("{0}")]
    Parse(String),
    /// The `[scenario]` section is invalid.
    #[error("[scenario]: {0}")]
    Scenario(#[from] Box<SimError>),
    /// A learner section is invalid.
    #[error("[{section}]: {source}")]
    Learner {
        /// `hip` or `knee`.
        section: &'static str,
        /// What is wrong.
        source: Box<GrpError>,
    },
}

impl RunConfig {
    /// Parses a TOML document (unknown keys are errors that name the key and the valid ones).
    pub fn from_toml(text: &str) -> Result<RunConfig, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))
    }

    /// The configuration as TOML, every field written out.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a RunConfig always serialises to TOML")
    }

    /// Validates every section once.
    pub fn validate(&self) -> Result<ValidRun, ConfigError> {
        let scenario = self.scenario.validate().map_err(Box::new)?;
        let hip = self.hip.validate().map_err(|source| ConfigError::Learner {
            section: "hip",
            source: Box::new(source),
        })?;
        let knee = self
            .knee
            .validate()
            .map_err(|source| ConfigError::Learner {
                section: "knee",
                source: Box::new(source),
            })?;
        Ok(ValidRun {
            config: self.clone(),
            scenario,
            hip,
            knee,
        })
    }
}

/// Derives an independent seed for a named stream from the master seed (SplitMix64 of the
/// seed mixed with a hash of the name), so that adding a stream never shifts another one.
pub fn derive_seed(master: u64, stream: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in stream.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut z = master ^ h;
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
