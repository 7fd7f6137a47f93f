//! The resolved configuration of a run: the scenario, the two learners and the seeds.
//!
//! One TOML file holds all of it; `grp train` writes the resolved file next to its results so
//! that the run can be repeated with `--config`. Unknown keys are rejected with their name.

use grp_core::{GrpConfig, GrpError, ReferenceRule, ValidConfig};
use serde::{Deserialize, Serialize};
use swingleg_sim::{Scenario, ScenarioConfig, SimError};

/// The hip learner's default generator rate (`docs/reproduction.md`, the segment study).
pub const DEFAULT_HIP_MU: f64 = 3e-3;
/// The knee learner's default generator rate: the knee's laws change more within a swing and
/// its segments fit best at a rate ~3× the hip's (`docs/reproduction.md`, the segment study).
pub const DEFAULT_KNEE_MU: f64 = 1e-2;
/// Layers of each default learner: enough segments for the target controller's phases and the
/// changes of law inside them; the labels a joint does not need are never reached.
pub const DEFAULT_LAYERS: usize = 6;

/// Each learner's default `split_tolerance`: after the merge a segment is split in two where
/// that saves more than 3 % of a learner's training error, which is how the learner finds the
/// target's 3 → 4 phase change (`docs/reproduction.md`, "The split's refit length").
pub const DEFAULT_SPLIT_TOLERANCE: f64 = 0.03;
/// Each learner's default `split_refit_episodes`: refits long enough for the split to cut at
/// the 3 → 4 change at every learner seed tried (with 200, at one of five).
pub const DEFAULT_SPLIT_REFIT_EPISODES: usize = 1000;

/// Most pushed copies of each training swing (`[demonstrations] pushed_copies`).
pub const MAX_PUSHED_COPIES: usize = 64;

/// Most DAgger rounds (`[demonstrations] dagger_rounds`): each is one more training.
pub const MAX_DAGGER_ROUNDS: usize = 8;

/// Default master seed of a run (learner initial weights and episode shuffling).
pub const DEFAULT_SEED: u64 = 1;

/// Most layers a learner may have (the paper uses at most 7). A model holds `2 m n²` weights
/// and costs `O(m n²)` per sample, so a typo such as `layers = 30000` would otherwise exhaust
/// memory instead of failing with a message.
pub const MAX_LAYERS: usize = 64;
/// Most training episodes of a learner (the paper's default is 1000); the per-episode metrics
/// are kept in memory and written to `train.json`.
pub const MAX_EPISODES: usize = 1_000_000;
/// Most training or test swings of a scenario (the paper: 40 and 20); every demonstration is
/// kept in memory and logged to `train.mcap`.
pub const MAX_SWINGS: usize = 100_000;
/// Most steps the training set may hold, `train_swings × t_max_s / dt_s` (default
/// 40 × 1000 = 4·10⁴). Every demonstration is kept while the learners train: by the sizes of
/// what is held (computed, not measured) about 410 bytes a step — the swing's record (121),
/// each joint's samples (72) and each trainer's copy of them (72) — so about 2 GB at this bound
/// if every swing ran to `t_max_s`.
pub const MAX_TRAINING_STEPS: usize = 5_000_000;

/// Everything a training run depends on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Master seed: the hip and knee learners draw their initial weights and episode orders
    /// from seeds derived from it. Default 1. Any `u64`; from 2⁶³ on it is written as a string
    /// (`seed = "9223372036854775808"`), since TOML integers are signed 64-bit.
    #[serde(with = "swingleg_sim::seed")]
    #[schemars(with = "u64")]
    pub seed: u64,
    /// The swing-leg world: plant, target controller, scenario, training and test sets.
    pub scenario: ScenarioConfig,
    /// The hip learner (default: [`DEFAULT_LAYERS`] layers, μ = [`DEFAULT_HIP_MU`], otherwise
    /// `GrpConfig`'s defaults).
    pub hip: GrpConfig,
    /// The knee learner (default: [`DEFAULT_LAYERS`] layers, μ = [`DEFAULT_KNEE_MU`]).
    pub knee: GrpConfig,
    /// One segmentation for both learners (default true): when both use
    /// `reference = "segments"`, the hip and the knee are segmented, merged, split and their switches
    /// calibrated together, on both joints' errors (`grp_core::SharedTrainer`), so their layers
    /// change together, as the target controller's one phase does. They then need the same
    /// `layers`, `episodes`, `segment_every`, `segment_rounds`, `merge_tolerance`, `split_tolerance`,
    /// `split_refit_episodes`, `calibrate_switches`, `responsibility`, `rp_slope` and
    /// `input_normalisation`. No effect
    /// under the `per_step` reference; false: each joint is segmented on its own.
    pub shared_segments: bool,
    /// Switch detectors re-chosen by closed loop after training (default on; see
    /// [`SwitchChoice`]).
    pub switch_choice: SwitchChoice,
    /// What the learners are shown besides the nominal demonstrations (`[demonstrations]`;
    /// nothing by default).
    pub demonstrations: DemonstrationConfig,
}

/// Demonstrations with recoveries (`[demonstrations]`, the DART idea): each training swing is
/// demonstrated again `pushed_copies` times, copy c (1-based) under a push of `c / pushed_copies`
/// times the amplitudes of `push`, its start and signs drawn as in `[scenario.disturbance]`
/// (from `seed`). The labels are the target controller's own torques (the push is not in them),
/// so the learner sees how the target recovers, and the switch choice replays each copy under
/// its push. The learner is never told the phases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DemonstrationConfig {
    /// Pushed copies of each training swing (default 0: the nominal demonstrations only).
    pub pushed_copies: usize,
    /// The largest push of the copies (its window and sign rule as given).
    pub push: swingleg_sim::PushConfig,
    /// Seed of the pushes' draws. Default 20240011.
    #[serde(with = "swingleg_sim::seed")]
    #[schemars(with = "u64")]
    pub seed: u64,
    /// DAgger rounds after the first training (default 0): each round lets the pair trained so
    /// far drive the leg from every demonstration's start, under its push, has the target
    /// controller label the states it visits, and trains again from scratch on everything
    /// (`grp_jobs::jobs::dagger_swings`). Each round costs one more training.
    pub dagger_rounds: usize,
}

impl Default for DemonstrationConfig {
    fn default() -> Self {
        DemonstrationConfig {
            pushed_copies: 0,
            push: swingleg_sim::PushConfig::default(),
            seed: 20_240_011,
            dagger_rounds: 0,
        }
    }
}

/// Most angles [`SwitchChoice::angles`] may ask for: each is one closed-loop run of the training
/// swings per detector.
pub const MAX_SWITCH_ANGLES: usize = 3600;

/// After training, re-choose the switch detectors of a latched pair by closed loop
/// (`[switch_choice]`, [`crate::jobs::choose_switches`]): for each detector k = 1 … live − 1 in
/// turn, the same in both joints, the candidates are the calibrated detector and the zero
/// crossings of `cos φ Φ̇_h / a + sin φ Φ̇_k / b` for `angles` angles φ (a, b the models' input
/// scales of the two velocities); the one whose pair lands the training swings closest to where
/// the target controller lands (mean imitation gap, every swing a touchdown) is kept, among the
/// candidates whose torque fit along the training swings (each joint's RMSE) is at most
/// `fit_tolerance` worse than the trained pair's. Only the training swings are used; the
/// target's phases are not.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SwitchChoice {
    /// Re-choose the switches (default true). No effect unless both joints are on the latched
    /// responsibility rule and segmented together ([`RunConfig::chooses_switches`]).
    pub enabled: bool,
    /// Zero-crossing directions tried for each detector, φ = 360° q / angles (default 64).
    pub angles: usize,
    /// How much worse, as a fraction, each joint's torque RMSE on the training swings may get
    /// (default 0.2, chosen on validation swings; `docs/reproduction.md`).
    pub fit_tolerance: f64,
}

impl Default for SwitchChoice {
    fn default() -> Self {
        SwitchChoice {
            enabled: true,
            angles: 64,
            fit_tolerance: 0.2,
        }
    }
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            seed: DEFAULT_SEED,
            scenario: ScenarioConfig::default(),
            hip: GrpConfig {
                layers: DEFAULT_LAYERS,
                mu: DEFAULT_HIP_MU,
                split_tolerance: DEFAULT_SPLIT_TOLERANCE,
                split_refit_episodes: DEFAULT_SPLIT_REFIT_EPISODES,
                ..GrpConfig::default()
            },
            knee: GrpConfig {
                layers: DEFAULT_LAYERS,
                mu: DEFAULT_KNEE_MU,
                split_tolerance: DEFAULT_SPLIT_TOLERANCE,
                split_refit_episodes: DEFAULT_SPLIT_REFIT_EPISODES,
                ..GrpConfig::default()
            },
            shared_segments: true,
            switch_choice: SwitchChoice::default(),
            demonstrations: DemonstrationConfig::default(),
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
    /// A setting that the hip and the knee segmented together must share differs.
    #[error(
        "`hip.{field}` = {hip} and `knee.{field}` = {knee} differ, but the hip and the knee are \
         segmented together (shared_segments = true, both reference = \"segments\"), which \
         needs them equal: {}",
        mismatch_fix(field)
    )]
    Mismatch {
        /// The setting's name in `[hip]` and `[knee]`, e.g. `layers`.
        field: &'static str,
        /// The hip's value.
        hip: String,
        /// The knee's value.
        knee: String,
    },
    /// A field is outside what a swing-leg run accepts (the generic checks of the learner and
    /// the scenario passed).
    #[error("`{field}` = {value}: {reason}")]
    Run {
        /// Dotted path of the field, e.g. `hip.inputs`.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed and what to do.
        reason: String,
    },
}

/// Where a TOML error points to: `line L, column C, key a.b.c`, the line and column from the
/// error's span in the text, the key path from the deserialiser (`serde_path_to_error`; toml
/// reports the span but not the key path, and a wrong type is only useful when it names the
/// field).
fn locate(text: &str, span: Option<std::ops::Range<usize>>, path: Option<String>) -> String {
    let line_col = span.clone().map(|span| {
        let start = span.start.min(text.len());
        let start = (0..=start)
            .rev()
            .find(|&i| text.is_char_boundary(i))
            .unwrap_or(0);
        let before = &text[..start];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        (
            before.matches('\n').count() + 1,
            before[line_start..].chars().count() + 1,
        )
    });
    // A syntax error has no path (the deserialiser never ran): the key written on the line,
    // under the innermost [table] header above it.
    let path = path.or_else(|| {
        let start = span.as_ref()?.start.min(text.len());
        let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
        let (key, _) = text[line_start..].lines().next()?.split_once('=')?;
        let key = key.trim().trim_matches('"');
        let table = text[..line_start]
            .lines()
            .rev()
            .map(str::trim)
            .find(|l| l.starts_with('[') && !l.starts_with("[["))
            .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
        (!key.is_empty() && !key.starts_with('['))
            .then(|| table.map_or_else(|| key.to_string(), |t| format!("{t}.{key}")))
    });
    // An error at a table header (a repeated `[hip]`): the table's key.
    let path = path.or_else(|| {
        let start = span.as_ref()?.start.min(text.len());
        let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
        let line = text[line_start..].lines().next()?.trim();
        let name = line
            .strip_prefix('[')?
            .split(']')
            .next()?
            .trim_matches('[')
            .trim();
        (!name.is_empty()).then(|| name.to_string())
    });
    match (line_col, path) {
        (Some((l, c)), Some(p)) => format!("line {l}, column {c}, key `{p}`: "),
        (Some((l, c)), None) => format!("line {l}, column {c}: "),
        (None, Some(p)) => format!("key `{p}`: "),
        (None, None) => String::new(),
    }
}

fn toml_err(text: &str, e: toml::de::Error, path: Option<String>) -> ConfigError {
    ConfigError::Parse(toml_message(text, &e, path))
}

/// A TOML error of `text` as one line: where (line, column, key) and what, without the quoted
/// source that toml's own `Display` spreads over several lines.
pub(crate) fn toml_message(text: &str, e: &toml::de::Error, path: Option<String>) -> String {
    let what = e.message().trim().replace('\n', "; ");
    // An integer past i64 (a seed ≥ 2⁶³): TOML has none, the string form is what is read.
    let hint = if what.contains("too large") {
        "; TOML integers stop at 2^63 - 1: write a seed from 9223372036854775808 on as a \
         string, e.g. seed = \"9223372036854775808\""
    } else {
        ""
    };
    format!("{}{what}{hint}", locate(text, e.span(), path))
}

/// How to fix a [`ConfigError::Mismatch`] of `field`.
fn mismatch_fix(field: &str) -> String {
    let alike = if field == "layers" {
        "give both the same number (`grp train --layers M`, `grp sweep --set \
         hip.layers+knee.layers=...`, or `layers = M` under [hip] and [knee])"
            .to_string()
    } else {
        format!("set `{field}` alike under [hip] and [knee]")
    };
    format!("{alike}, or set shared_segments = false to segment each joint on its own")
}

fn run_err(field: &str, value: impl std::fmt::Display, reason: impl Into<String>) -> ConfigError {
    ConfigError::Run {
        field: field.to_string(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

impl RunConfig {
    /// Parses a TOML document. Errors are one line that says where (line, column and the key
    /// path, e.g. `hip.layers`) and what: an unknown key is named with the valid keys of its
    /// table, a wrong type names the type expected.
    ///
    /// The document is laid over the built-in defaults key by key, so a partial section keeps
    /// the run's defaults for that section: `[knee]` with only `mu = 1e-4` is still the 3-layer
    /// knee, `[hip]` with only `layers = 3` keeps the hip's own rate.
    pub fn from_toml(text: &str) -> Result<RunConfig, ConfigError> {
        // Parsed on its own first, for errors that point into the user's text.
        let de = toml::Deserializer::parse(text).map_err(|e| toml_err(text, e, None))?;
        serde_path_to_error::deserialize::<_, RunConfig>(de).map_err(|e| {
            let path = e.path().to_string();
            let path = (path != ".").then_some(path);
            toml_err(text, e.into_inner(), path)
        })?;
        let user: toml::Table = toml::from_str(text).map_err(|e| toml_err(text, e, None))?;
        let mut merged =
            toml::Table::try_from(RunConfig::default()).expect("defaults serialise to TOML");
        merge(&mut merged, user);
        merged
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Parse(e.to_string()))
    }

    /// The configuration as TOML, every field written out.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a RunConfig always serialises to TOML")
    }

    /// Whether the hip and the knee are segmented together: `shared_segments` and both
    /// learners on the `segments` reference.
    pub fn segmented_together(&self) -> bool {
        self.shared_segments
            && self.hip.reference == ReferenceRule::Segments
            && self.knee.reference == ReferenceRule::Segments
    }

    /// Whether the switches are re-chosen after training: `switch_choice.enabled`, and both
    /// joints latched and segmented together ([`RunConfig::segmented_together`]).
    pub fn chooses_switches(&self) -> bool {
        self.switch_choice.enabled
            && self.segmented_together()
            && [&self.hip, &self.knee]
                .iter()
                .all(|g| g.responsibility == grp_core::ResponsibilityRule::Latched)
    }

    /// Sets the learners' layers as `grp train`'s flags do (`--layers M` gives `hip` and `knee`
    /// both M; `--hip-layers` / `--knee-layers` one joint each) and keeps the result valid: when
    /// the joints are [segmented together](RunConfig::segmented_together) and now differ in
    /// layers, which one segmentation cannot give, each joint is segmented on its own instead
    /// (`shared_segments = false`, and so no switch choice). `given` names what set them (the
    /// flags, a sweep cell's keys) in the note returned then, to print on stderr; `None` when
    /// nothing but the layers changed. Without any layers given nothing changes: a file that
    /// sets unequal layers for joints segmented together is refused by
    /// [`RunConfig::validate`].
    pub fn set_layers(
        &mut self,
        hip: Option<usize>,
        knee: Option<usize>,
        given: &str,
    ) -> Option<String> {
        if let Some(m) = hip {
            self.hip.layers = m;
        }
        if let Some(m) = knee {
            self.knee.layers = m;
        }
        let given_any = hip.is_some() || knee.is_some();
        if !given_any || !self.segmented_together() || self.hip.layers == self.knee.layers {
            return None;
        }
        let choosing = self.chooses_switches();
        self.shared_segments = false;
        Some(format!(
            "{given} gives the hip {} and the knee {} layers, which one segmentation of both \
             cannot: each joint is segmented on its own (shared_segments = false{}); `--layers M` \
             (in a sweep `hip.layers+knee.layers`) gives both joints M layers and one \
             segmentation",
            self.hip.layers,
            self.knee.layers,
            if choosing {
                ", so the switches are not re-chosen by closed loop"
            } else {
                ""
            }
        ))
    }

    /// Validates every section once: the scenario and the learners on their own, then what a
    /// swing-leg run needs of them together (8 inputs, equal settings where they are segmented together, at least one swing and one episode, and
    /// sizes that fit in memory: [`MAX_LAYERS`], [`MAX_EPISODES`], [`MAX_SWINGS`],
    /// [`MAX_TRAINING_STEPS`] and `swingleg_sim::MAX_STEPS_PER_SWING`).
    pub fn validate(&self) -> Result<ValidRun, ConfigError> {
        let scenario = self.scenario.validate().map_err(Box::new)?;
        for (field, n) in [
            ("scenario.train_swings", self.scenario.train_swings),
            ("scenario.test_swings", self.scenario.test_swings),
        ] {
            if n == 0 || n > MAX_SWINGS {
                return Err(run_err(
                    field,
                    n,
                    format!(
                        "must be in 1..={MAX_SWINGS} (the paper uses 40 training and 20 test swings)"
                    ),
                ));
            }
        }
        if self.scenario.validation_swings > MAX_SWINGS {
            return Err(run_err(
                "scenario.validation_swings",
                self.scenario.validation_swings,
                format!("must be in 0..={MAX_SWINGS} (default 20; 0 = no validation set)"),
            ));
        }
        let copies = self.demonstrations.pushed_copies;
        if copies > MAX_PUSHED_COPIES {
            return Err(run_err(
                "demonstrations.pushed_copies",
                copies,
                format!("must be in 0..={MAX_PUSHED_COPIES} (default 0: no pushed copies)"),
            ));
        }
        if self.demonstrations.dagger_rounds > MAX_DAGGER_ROUNDS {
            return Err(run_err(
                "demonstrations.dagger_rounds",
                self.demonstrations.dagger_rounds,
                format!("must be in 0..={MAX_DAGGER_ROUNDS} (default 0)"),
            ));
        }
        if copies > 0 {
            swingleg_sim::DisturbanceConfig {
                push: self.demonstrations.push.clone(),
                ..Default::default()
            }
            .validate(&scenario)
            .map_err(|e| {
                ConfigError::Parse(format!(
                    "[demonstrations]: {}",
                    e.to_string()
                        .replace("disturbance.push", "demonstrations.push")
                ))
            })?;
        }
        let training_steps = self
            .scenario
            .train_swings
            .saturating_mul(copies + 1)
            .saturating_mul(self.demonstrations.dagger_rounds + 1)
            .saturating_mul(scenario.max_steps());
        if training_steps > MAX_TRAINING_STEPS {
            return Err(run_err(
                "scenario.train_swings",
                self.scenario.train_swings,
                format!(
                    "{} swings of up to {} steps (t_max_s / dt_s) each is {training_steps} steps, \
                     more than the {MAX_TRAINING_STEPS} a training set may hold: use fewer \
                     swings, a larger dt_s or a shorter t_max_s",
                    self.scenario.train_swings,
                    scenario.max_steps()
                ),
            ));
        }
        for (section, c) in [("hip", &self.hip), ("knee", &self.knee)] {
            if c.inputs != swingleg_sim::N_FEATURES {
                return Err(run_err(
                    &format!("{section}.inputs"),
                    c.inputs,
                    format!(
                        "must be {} (the swing-leg features: {}); leave it out to get the default",
                        swingleg_sim::N_FEATURES,
                        swingleg_sim::FEATURE_NAMES_ASCII.join(", ")
                    ),
                ));
            }
            if c.layers > MAX_LAYERS {
                return Err(run_err(
                    &format!("{section}.layers"),
                    c.layers,
                    format!("must be in 1..={MAX_LAYERS} (the paper uses 1 to 7)"),
                ));
            }
            if c.episodes == 0 || c.episodes > MAX_EPISODES {
                return Err(run_err(
                    &format!("{section}.episodes"),
                    c.episodes,
                    format!("must be in 1..={MAX_EPISODES} (default 1000)"),
                ));
            }
        }
        if self.segmented_together()
            && let Some((field, hip, knee)) =
                grp_core::shared_setting_mismatch(&self.hip, &self.knee)
        {
            return Err(ConfigError::Mismatch { field, hip, knee });
        }
        self.switch_choice.check()?;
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

impl SwitchChoice {
    /// Checks `angles` and `fit_tolerance`.
    pub fn check(&self) -> Result<(), ConfigError> {
        if self.angles == 0 || self.angles > MAX_SWITCH_ANGLES {
            return Err(run_err(
                "switch_choice.angles",
                self.angles,
                format!("must be in 1..={MAX_SWITCH_ANGLES} (default 64)"),
            ));
        }
        if !(self.fit_tolerance.is_finite() && self.fit_tolerance >= 0.0) {
            return Err(run_err(
                "switch_choice.fit_tolerance",
                self.fit_tolerance,
                "must be finite and at least 0 (default 0.2: each joint's training torque RMSE \
                 may get 20 % worse)",
            ));
        }
        Ok(())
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

/// Lays `over` onto `base`: tables are merged key by key, any other value replaces.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests;
