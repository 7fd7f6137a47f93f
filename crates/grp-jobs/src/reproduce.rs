//! `grp reproduce`: every experiment of the paper on one run configuration, the numbers in
//! `results.json`, a report of the paper's claims (`docs/spec.md#claims`) beside ours, and
//! figures.
//!
//! The experiments:
//! - six learners trained on the same demonstrations (the run configuration's scenario and
//!   training set): hip with 1 and 3 layers, knee with 1, 3, 5 and 7 layers. Each takes the
//!   run configuration's learner settings for its joint with only `layers` changed, and its
//!   joint's learner seed (so hip-1 and knee-3 are the models `grp train` would give for the
//!   same configuration with those layer counts);
//! - per configuration, the torque fit over the training swings (with the predicted π and with
//!   the reference responsibilities r_RP) and the layers' responsibilities along the target
//!   controller's test swings (open loop: the model sees the features of the recorded swing);
//! - the closed-loop evaluation of hip-1 + knee-3 on the scenario's test swings and on extra
//!   test swings drawn from another seed.
//!
//! - per configuration, the agreement of the arg-max layer with the target controller's phase
//!   (1–4, [`Swing::phases`]) along the test swings ([`Modularity`], from
//!   [`grp_core::modularity`]): NMI and ARI pooled over all steps, the layer × phase
//!   contingency table, switches and active layers per swing; beside it the same numbers for
//!   partitions that know nothing of the controller ([`ModularityReference`]: 4 equal time bins
//!   per swing, and k-means with k = 4 on the standardised features, seed [`KMEANS_SEED`]);
//! - a behaviour-cloning baseline, linear least squares from the features to the torques
//!   ([`crate::baseline::LinearBc`]), fitted on the same training swings and run in closed loop
//!   on the same swings as the GRP pair;
//! - every closed-loop evaluation on the validation swings (where hyper-parameters are chosen),
//!   the test swings (which only score) and the extra test swings, each labelled with its set.
//!
//! A layer is *active* on a swing when it has the largest π^k for at least 10 ms of it
//! (`docs/spec.md#active-layers-and-switches`), counted over the whole swing (the steps need
//! not be contiguous). A *switch* is a step at which the arg-max layer differs from the
//! previous step's. Layers are numbered 1..m in
//! `results.json` and the report, as G^1..G^m in the paper.
//!
//! The six trainings run in parallel, longest first (so the 7-layer knee does not start last),
//! each one sequential and seeded on its own: the results do not depend on the thread count.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use grp_core::modularity::{self as md, ModularityError};
use grp_core::{EpisodeMetrics, FitReport, Grp, GrpConfig, GrpError, LayerValues, ValidConfig};
use serde::{Deserialize, Serialize};
use swingleg_sim::{FEATURE_NAMES_ASCII, InitialCondition, Swing, sample_initial_conditions};

use crate::baseline::{BaselineError, LinearBc};
use crate::config::{ConfigError, RunConfig, ValidRun};
use crate::jobs::{
    ControllerSummary, Demonstrations, EvalReport, Evaluation, JobError, Joint, TorqueFit,
    all_touchdown, evaluate, evaluate_with, learner_seed, train_joint, values_along,
};
use crate::model_file::ModelPair;
use crate::output::{OutputError, write_atomic};
use crate::plot::{LineFigure, Panel, PlotError, Series, grouped_bars, heatmap, line_figure};

/// The `format` tag of `results.json`.
pub const RESULTS_FORMAT: &str = "grp-reproduce-results";
/// The version of the `results.json` layout this build writes.
pub const RESULTS_FORMAT_VERSION: u32 = 2;
/// Default number of extra closed-loop test swings.
pub const DEFAULT_EXTRA_TEST_SWINGS: usize = 200;
/// Default seed of the extra test swings (the default scenario's training and test seeds are
/// 20240001 and 20240002).
pub const DEFAULT_EXTRA_TEST_SEED: u64 = 20_240_003;
/// The test swing shown in the figures and whose active layers are singled out.
pub const FIGURE_SWING: usize = 0;
/// The configurations: (joint, layers), in report order.
pub const EXPERIMENTS: [(Joint, usize); 6] = [
    (Joint::Hip, 1),
    (Joint::Hip, 3),
    (Joint::Knee, 1),
    (Joint::Knee, 3),
    (Joint::Knee, 5),
    (Joint::Knee, 7),
];
/// The layers of the closed-loop pair: (hip, knee).
pub const CLOSED_LOOP_LAYERS: (usize, usize) = (1, 3);
/// The two knee configurations whose switching times are compared.
pub const SWITCH_PAIR: (usize, usize) = (5, 7);
/// The target controller's phases 1..=4 (labels 0..4 in the modularity measures).
pub const PHASES: usize = 4;
/// Seed of the k-means reference partition.
pub const KMEANS_SEED: u64 = 20_240_012;
/// k-means++ restarts of the k-means reference partition (the least inertia is kept).
pub const KMEANS_RESTARTS: usize = 10;

/// Why `grp reproduce` failed.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// The run configuration (or a configuration derived from it) is invalid.
    #[error("invalid configuration: {0}")]
    Config(#[from] ConfigError),
    /// A learner configuration derived from the run configuration is invalid.
    #[error("configuration {name}: {source}")]
    Learner {
        /// The configuration, e.g. `knee-5`.
        name: String,
        /// What is wrong.
        source: Box<GrpError>,
    },
    /// Bad options (e.g. the extra test seed equals the test seed).
    #[error("{0}")]
    Options(String),
    /// A job (simulation, evaluation) failed, or the run was interrupted.
    #[error(transparent)]
    Job(#[from] JobError),
    /// Training was stopped (Ctrl-C) before every learner finished: the ones that did, by
    /// name, in plan order ([`Plan::learners`]), to keep.
    #[error("interrupted after {} of the learners finished", finished.len())]
    Stopped {
        /// (name, model) of each learner that trained all its episodes.
        finished: Vec<(String, Grp)>,
        /// The names of the learners that were stopped.
        stopped: Vec<String>,
    },
    /// A model failed while its responsibilities were computed along a swing.
    #[error("{name} along test swing {swing}: {source}")]
    Model {
        /// The configuration.
        name: String,
        /// The test swing.
        swing: usize,
        /// The model's error.
        source: Box<GrpError>,
    },
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// `results.json` could not be read back.
    #[error("results.json: {0}")]
    Results(String),
    /// A module–phase measure could not be computed.
    #[error("module–phase agreement: {0}")]
    Modularity(#[from] ModularityError),
    /// The behaviour-cloning baseline could not be fitted.
    #[error(transparent)]
    Baseline(#[from] BaselineError),
    /// A target swing holds a step without a phase 1..=4.
    #[error(
        "test swing {swing}, step {step}: phase {phase} is not one of the target controller's 1..=4"
    )]
    Phase {
        /// The test swing.
        swing: usize,
        /// The step.
        step: usize,
        /// The phase found.
        phase: u8,
    },
}

/// One configuration to train.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// `hip-1`, `knee-3`, …
    pub name: String,
    /// The joint it learns.
    pub joint: Joint,
    /// The learner configuration (the run's for this joint with `layers` changed), validated.
    pub config: ValidConfig,
    /// The learner seed.
    pub seed: u64,
}

/// The name of a configuration, e.g. `knee-3`.
pub fn experiment_name(joint: Joint, layers: usize) -> String {
    format!("{}-{layers}", joint.name())
}

/// Everything a reproduction depends on, validated.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The run configuration.
    pub run: ValidRun,
    /// The configurations, in [`EXPERIMENTS`] order.
    pub experiments: Vec<Experiment>,
    /// Number of extra closed-loop test swings (0 = none).
    pub extra_test_swings: usize,
    /// Seed of the extra test swings.
    pub extra_test_seed: u64,
    /// The recipes compared side by side ([`crate::recipes`]).
    pub recipes: Vec<crate::recipes::Recipe>,
}

impl Plan {
    /// Validates the run configuration and derives the six learner configurations.
    pub fn new(
        config: RunConfig,
        extra_test_swings: usize,
        extra_test_seed: u64,
    ) -> Result<Plan, ReproduceError> {
        let run = config.validate()?;
        let sc = &run.config.scenario;
        if extra_test_swings > 0
            && (extra_test_seed == sc.test_seed
                || extra_test_seed == sc.train_seed
                || (sc.validation_swings > 0 && extra_test_seed == sc.validation_seed))
        {
            return Err(ReproduceError::Options(format!(
                "--extra-test-seed {extra_test_seed} is the scenario's training, validation or \
                 test seed; choose another one so that the extra swings are new"
            )));
        }
        let experiments = EXPERIMENTS
            .iter()
            .map(|&(joint, layers)| {
                let base = match joint {
                    Joint::Hip => &run.config.hip,
                    Joint::Knee => &run.config.knee,
                };
                let cfg = GrpConfig {
                    layers,
                    ..base.clone()
                };
                let name = experiment_name(joint, layers);
                let config = cfg.validate().map_err(|source| ReproduceError::Learner {
                    name: name.clone(),
                    source: Box::new(source),
                })?;
                Ok(Experiment {
                    name,
                    joint,
                    config,
                    seed: learner_seed(run.config.seed, joint),
                })
            })
            .collect::<Result<Vec<_>, ReproduceError>>()?;
        let recipes = crate::recipes::recipes(&run.config)?;
        Ok(Plan {
            run,
            experiments,
            extra_test_swings,
            extra_test_seed,
            recipes,
        })
    }

    /// Every learner to train: the six configurations, then each recipe's hip and knee.
    pub fn learners(&self) -> Vec<&Experiment> {
        self.experiments
            .iter()
            .chain(self.recipes.iter().flat_map(|r| &r.learners))
            .collect()
    }

    /// The index of a configuration in [`Plan::experiments`].
    pub fn index(&self, joint: Joint, layers: usize) -> Option<usize> {
        self.experiments
            .iter()
            .position(|e| e.joint == joint && e.config.config().layers == layers)
    }
}

/// Trains every learner of the plan ([`Plan::learners`]) in parallel (longest first, one
/// sequential learner per task) and returns the outcomes in that order. `observer(i, metrics)`
/// is called after each episode of learner `i`, and may stop it. Each outcome comes with the wall time
/// its training took, in seconds (for the summary; never part of the results).
pub fn train_all(
    plan: &Plan,
    demos: &Demonstrations,
    observer: &(dyn Fn(usize, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Vec<(Result<grp_core::TrainOutcome, JobError>, f64)> {
    let learners = plan.learners();
    let n = learners.len();
    let mut order: Vec<usize> = (0..n).collect();
    // Cost per sample grows with the layer count; a stable sort keeps ties in plan order.
    order.sort_by_key(|&i| std::cmp::Reverse(learners[i].config.config().layers));
    let next = AtomicUsize::new(0);
    type Slot = Mutex<Option<(Result<grp_core::TrainOutcome, JobError>, f64)>>;
    let slots: Vec<Slot> = (0..n).map(|_| Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().clamp(1, n.max(1));
    rayon::scope(|s| {
        for _ in 0..workers {
            s.spawn(|_| {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&i) = order.get(k) else { break };
                    let e = learners[i];
                    let started = std::time::Instant::now();
                    let r = train_joint(&e.config, demos, e.joint, e.seed, &|_, m| observer(i, m));
                    let secs = started.elapsed().as_secs_f64();
                    *slots[i].lock().expect("no panic while holding the lock") = Some((r, secs));
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .expect("no panic while holding the lock")
                .expect("every configuration was trained")
        })
        .collect()
}

/// The thresholds used to decide whether a claim holds (written to `results.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Criteria {
    /// A layer is active on a swing when it is the arg-max of π for at least this long, ms.
    pub active_min_ms: f64,
    /// Two switches coincide when they are at most this far apart, ms.
    pub switch_tolerance_ms: f64,
    /// The switching times coincide when at least this fraction of the switches of either
    /// model has a counterpart in the other.
    pub switch_match_min_fraction: f64,
    /// A fit "matches" (overlaps, fits well) when its RMSE is at most this fraction of the
    /// RMS of the target torque over the training swings.
    pub fit_well_max_fraction: f64,
    /// "RP ≡ 1" holds when the smallest π^1 along the test swings is at least this.
    pub rp_one_min: f64,
    /// Goal of issue 8: the learned mean landing error at most this above the target
    /// controller's own mean, degrees.
    pub target_margin_deg: f64,
}

impl Default for Criteria {
    fn default() -> Self {
        Criteria {
            active_min_ms: 10.0,
            switch_tolerance_ms: 10.0,
            switch_match_min_fraction: 0.8,
            fit_well_max_fraction: 0.1,
            rp_one_min: 0.95,
            target_margin_deg: 1.0,
        }
    }
}

/// The paper's numbers (`docs/spec.md#claims`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paper {
    /// Active layers of the 3-layer hip on a test swing.
    pub hip3_active: usize,
    /// Active layers (controllers) of the 3-layer knee.
    pub knee3_active: usize,
    /// Active layers of the 5-layer knee.
    pub knee5_active: usize,
    /// Active layers of the 7-layer knee.
    pub knee7_active: usize,
    /// Closed loop, hip-1 + knee-3, test swings: mean landing error, degrees.
    pub learned_mean_deg: f64,
    /// Closed loop: max landing error, degrees.
    pub learned_max_deg: f64,
    /// The target controller's mean landing error, degrees.
    pub target_mean_deg: f64,
    /// The target controller's max landing error, degrees.
    pub target_max_deg: f64,
    /// Test swings of the paper.
    pub test_swings: usize,
}

impl Default for Paper {
    fn default() -> Self {
        Paper {
            hip3_active: 2,
            knee3_active: 3,
            knee5_active: 4,
            knee7_active: 4,
            learned_mean_deg: 4.8,
            learned_max_deg: 9.4,
            target_mean_deg: 2.5,
            target_max_deg: 6.2,
            test_swings: 20,
        }
    }
}

/// A value per joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerJoint<T> {
    /// The hip's.
    pub hip: T,
    /// The knee's.
    pub knee: T,
}

/// The data the learners saw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataSummary {
    /// Training swings (target controller).
    pub training_swings: usize,
    /// Samples (time steps) over the training swings.
    pub training_samples: usize,
    /// Seed of the training swings.
    pub training_seed: u64,
    /// Test swings (target controller) along which responsibilities are computed.
    pub test_swings: usize,
    /// Seed of the test swings.
    pub test_seed: u64,
    /// Validation swings (closed loop only; 0 = none).
    pub validation_swings: usize,
    /// Seed of the validation swings.
    pub validation_seed: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// RMS of the target torque over the training swings, N·m.
    pub target_rms_nm: PerJoint<f64>,
    /// The test swing shown in the figures (0-based).
    pub figure_swing: usize,
}

/// Which layers are active on the test swings (layers numbered from 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActiveLayers {
    /// Per test swing, the active layers.
    pub per_swing: Vec<Vec<usize>>,
    /// Per test swing, how many layers are active.
    pub count_per_swing: Vec<usize>,
    /// The active layers on the figure swing.
    pub figure_swing: Vec<usize>,
    /// How many layers are active on the figure swing.
    pub figure_swing_count: usize,
    /// Layers active on at least one test swing.
    pub on_any_swing: Vec<usize>,
    /// `swings_by_count[c]` = test swings with exactly c active layers (c = 0..=m).
    pub swings_by_count: Vec<usize>,
    /// Time each layer is the arg-max on the figure swing, ms.
    pub figure_swing_argmax_ms: Vec<f64>,
}

/// One trained configuration's numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trained {
    /// The model file, relative to the output directory.
    pub model_file: String,
    /// The model's content hash.
    pub model_hash: String,
    /// Episodes trained.
    pub episodes: usize,
    /// γ at the end of training.
    pub gamma_final: f64,
    /// The last training episode's online metrics.
    pub last_episode: EpisodeMetrics,
    /// Fit over the training swings (no learning).
    pub fit: FitReport,
    /// `fit.rmse` divided by the RMS of the target torque.
    pub rmse_over_target_rms: f64,
    /// Fit over the target controller's test swings (open loop).
    pub test_fit: FitReport,
    /// Smallest π^k per layer along the test swings.
    pub test_responsibility_min: Vec<f64>,
    /// Active layers on the test swings.
    pub active: ActiveLayers,
    /// Per test swing, the times of the switches of the arg-max layer, s.
    pub switch_times_s: Vec<Vec<f64>>,
}

/// One configuration's entry in `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfigResult {
    /// `hip-1`, `knee-3`, …
    pub name: String,
    /// The joint.
    pub joint: Joint,
    /// Layers m.
    pub layers: usize,
    /// The learner seed.
    pub seed: u64,
    /// Why training failed (absent when it succeeded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The trained model's numbers (absent when training failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trained: Option<Trained>,
    /// The arg-max layer against the target controller's phase along the test swings
    /// (absent when training failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modularity: Option<Modularity>,
}

/// How a labeling of the test swings' steps (a model's arg-max layer, or a reference
/// partition) agrees with the target controller's phase 1–4 ([`grp_core::modularity`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Modularity {
    /// Normalised mutual information with the phase, arithmetic-mean normalisation, pooled
    /// over all steps of the test swings (1: the labels are the phases up to renaming).
    pub nmi: f64,
    /// Adjusted Rand index with the phase, pooled over all steps (1: the same partition,
    /// about 0: no better than chance).
    pub ari: f64,
    /// `contingency[k][p]`: fraction of all steps with label k + 1 and phase p + 1.
    pub contingency: Vec<Vec<f64>>,
    /// Per test swing, steps whose label differs from the previous step's.
    pub switches_per_swing: Vec<usize>,
    /// Per test swing, labels that hold for at least the active time (`criteria.active_min_ms`).
    pub active_layers_per_swing: Vec<usize>,
    /// Mean of `switches_per_swing`.
    pub mean_switches_per_swing: f64,
    /// Mean of `active_layers_per_swing`.
    pub mean_active_layers_per_swing: f64,
}

/// The module–phase numbers of partitions that know nothing of the controller, and of the
/// phases themselves: what a "good" [`Modularity`] is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModularityReference {
    /// The target controller's phases against themselves (NMI = ARI = 1): their switches and
    /// active phases per swing.
    pub phases: Modularity,
    /// Each test swing cut into [`PHASES`] equal time bins.
    pub time_bins: Modularity,
    /// k-means with k = [`PHASES`] on the standardised features of all test-swing steps.
    pub kmeans: Modularity,
    /// The k-means seed ([`KMEANS_SEED`]).
    pub kmeans_seed: u64,
    /// The k-means restarts ([`KMEANS_RESTARTS`]).
    pub kmeans_restarts: usize,
}

/// Whether the switches of two models on the same swings coincide.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SwitchComparison {
    /// The first configuration (e.g. `knee-5`).
    pub a: String,
    /// The second configuration (e.g. `knee-7`).
    pub b: String,
    /// Switch times of `a` on the figure swing, s.
    pub figure_swing_a_s: Vec<f64>,
    /// Switch times of `b` on the figure swing, s.
    pub figure_swing_b_s: Vec<f64>,
    /// Switches of `a` on the figure swing with a switch of `b` within the tolerance, and
    /// vice versa, summed.
    pub figure_swing_matched: usize,
    /// Switches of both on the figure swing.
    pub figure_swing_total: usize,
    /// Over all test swings: matched switches (both directions).
    pub matched: usize,
    /// Over all test swings: switches of both.
    pub total: usize,
    /// `matched / total` (absent when neither model switches).
    pub fraction: Option<f64>,
}

/// One closed-loop evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopSet {
    /// Which swings: `validation`, `test` or `extra`.
    pub set: String,
    /// Seed of the initial conditions.
    pub seed: u64,
    /// Number of swings.
    pub swings: usize,
    /// The summaries and per-swing results.
    pub report: EvalReport,
}

/// The closed-loop evaluations of the hip-1 + knee-3 pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoop {
    /// The hip configuration.
    pub hip: String,
    /// The knee configuration.
    pub knee: String,
    /// Content hash of the pair's model file (`models/closed_loop.json`).
    pub model_hash: String,
    /// The scenario's validation swings (absent when the scenario has none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<ClosedLoopSet>,
    /// The scenario's test swings.
    pub test: ClosedLoopSet,
    /// Extra test swings from another seed (absent when `--extra-test-swings 0`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extra: Option<ClosedLoopSet>,
}

/// The linear behaviour-cloning baseline ([`LinearBc`]) in closed loop, on the same swings as
/// the GRP pair (`report.learned` is the baseline).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearBcResults {
    /// The fitted weights (per joint: 8 feature weights, then the constant).
    pub weights: LinearBc,
    /// Torque RMSE on the training swings, N·m.
    pub training_fit: TorqueFit,
    /// On the validation swings (absent when the scenario has none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<ClosedLoopSet>,
    /// On the test swings.
    pub test: ClosedLoopSet,
    /// On the extra test swings (absent when `--extra-test-swings 0`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extra: Option<ClosedLoopSet>,
}

/// Whether a claim holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// It holds.
    Yes,
    /// It holds in part (see the result).
    Partly,
    /// It does not hold.
    No,
    /// It could not be tested (a configuration failed).
    NotTested,
}

impl Verdict {
    /// How the report writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Yes => "yes",
            Verdict::Partly => "partly",
            Verdict::No => "no",
            Verdict::NotTested => "not tested",
        }
    }
}

/// One claim of the paper beside our result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// Short identifier, e.g. `C4`.
    pub id: String,
    /// The claim, with the paper's numbers.
    pub paper: String,
    /// Our result, formatted from the numbers in `results.json`.
    pub ours: String,
    /// Whether it holds.
    pub verdict: Verdict,
}

/// The content of `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// [`RESULTS_FORMAT`].
    pub format: String,
    /// [`RESULTS_FORMAT_VERSION`].
    pub format_version: u32,
    /// The grp version that wrote it.
    pub grp_version: String,
    /// The run configuration (the six learners differ from it only in `layers`).
    pub run_config: RunConfig,
    /// The thresholds of the verdicts.
    pub criteria: Criteria,
    /// The paper's numbers.
    pub paper: Paper,
    /// The data.
    pub data: DataSummary,
    /// The six configurations, in [`EXPERIMENTS`] order.
    pub configurations: Vec<ConfigResult>,
    /// The switching times of knee-5 and knee-7 compared (absent if either failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switching: Option<SwitchComparison>,
    /// The closed-loop evaluations (absent if hip-1 or knee-3 failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<ClosedLoop>,
    /// Module–phase numbers of reference partitions of the test swings.
    pub modularity_reference: ModularityReference,
    /// The linear behaviour-cloning baseline.
    pub linear_bc: LinearBcResults,
    /// The paper's recipe, the previous defaults and the defaults side by side
    /// ([`crate::recipes`]; empty from [`analyse`] alone).
    #[serde(default)]
    pub recipes: Vec<crate::recipes::RecipeResult>,
    /// The paper's claims beside ours.
    pub claims: Vec<Claim>,
}

impl Results {
    /// The configuration named `name`, when it trained.
    pub fn trained(&self, name: &str) -> Option<&Trained> {
        self.configurations
            .iter()
            .find(|c| c.name == name)
            .and_then(|c| c.trained.as_ref())
    }

    /// The pretty JSON of `results.json`.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("results serialise") + "\n"
    }

    /// Reads `results.json` back.
    pub fn from_json(text: &str) -> Result<Results, ReproduceError> {
        serde_json::from_str(text).map_err(|e| ReproduceError::Results(e.to_string()))
    }

    /// Names of the configurations whose training failed.
    pub fn failed(&self) -> Vec<&str> {
        self.configurations
            .iter()
            .filter(|c| c.trained.is_none())
            .map(|c| c.name.as_str())
            .collect()
    }
}

/// Everything a reproduction produced: the numbers and what the figures need.
#[derive(Clone, Debug)]
pub struct Study {
    /// The numbers.
    pub results: Results,
    /// The trained models, in plan order (`None` where training failed).
    pub models: Vec<Option<Grp>>,
    /// The target controller's test swings.
    pub test_swings: Vec<Swing>,
    /// Per configuration (plan order) and test swing, each step's layer values along the
    /// target controller's swing (empty where training failed).
    pub along: Vec<Vec<Vec<LayerValues>>>,
    /// The closed-loop hip-1 + knee-3 pair.
    pub closed_loop_pair: Option<ModelPair>,
    /// The closed-loop evaluation on the test swings.
    pub closed_loop: Option<Evaluation>,
    /// Wall time of each configuration's training, s (plan order; empty from [`analyse`]).
    pub train_seconds: Vec<f64>,
}

/// The arg-max layer (0-based; ties to the lower layer) of each step.
pub fn argmax_layers(values: &[LayerValues]) -> Vec<usize> {
    values
        .iter()
        .map(|v| {
            let mut best = 0;
            for (k, &p) in v.responsibility.iter().enumerate() {
                if p > v.responsibility[best] {
                    best = k;
                }
            }
            best
        })
        .collect()
}

/// Steps each layer is the arg-max.
fn argmax_steps(argmax: &[usize], m: usize) -> Vec<usize> {
    md::label_steps(argmax, m)
}

/// The smallest number of steps that last at least `ms` milliseconds.
pub fn min_steps(ms: f64, dt_s: f64) -> usize {
    ((ms * 1e-3 / dt_s) - 1e-9).ceil().max(1.0) as usize
}

/// Active layers (1-based) of one swing: arg-max for at least `min_steps` steps.
pub fn active_layers(argmax: &[usize], m: usize, min_steps: usize) -> Vec<usize> {
    md::active_labels(argmax, m, min_steps)
        .into_iter()
        .map(|k| k + 1)
        .collect()
}

/// The target controller's phase at each step of each swing, as labels 0..[`PHASES`].
pub fn phase_labels(swings: &[Swing]) -> Result<Vec<Vec<usize>>, ReproduceError> {
    swings
        .iter()
        .enumerate()
        .map(|(swing, s)| {
            s.phases
                .iter()
                .enumerate()
                .map(|(step, &phase)| {
                    if (1..=PHASES as u8).contains(&phase) {
                        Ok(usize::from(phase - 1))
                    } else {
                        Err(ReproduceError::Phase { swing, step, phase })
                    }
                })
                .collect()
        })
        .collect()
}

/// The agreement of per-swing labels in `0..n_labels` with per-swing phase labels
/// ([`phase_labels`]), pooled over all steps (see [`Modularity`]).
pub fn modularity_of(
    labels: &[Vec<usize>],
    n_labels: usize,
    phases: &[Vec<usize>],
    min_steps: usize,
) -> Result<Modularity, ModularityError> {
    let pooled: Vec<usize> = labels.iter().flatten().copied().collect();
    let pooled_phases: Vec<usize> = phases.iter().flatten().copied().collect();
    if labels.len() != phases.len() {
        return Err(ModularityError::LengthMismatch {
            a: labels.len(),
            b: phases.len(),
        });
    }
    let n = md::contingency(&pooled, &pooled_phases, n_labels, PHASES)?;
    let total = pooled.len().max(1) as f64;
    let switches: Vec<usize> = labels.iter().map(|l| md::switches(l)).collect();
    let active: Vec<usize> = labels
        .iter()
        .map(|l| md::active_labels(l, n_labels, min_steps).len())
        .collect();
    let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len().max(1) as f64;
    Ok(Modularity {
        nmi: md::nmi(&n),
        ari: md::ari(&n),
        contingency: n
            .iter()
            .map(|r| r.iter().map(|&c| c as f64 / total).collect())
            .collect(),
        mean_switches_per_swing: mean(&switches),
        mean_active_layers_per_swing: mean(&active),
        switches_per_swing: switches,
        active_layers_per_swing: active,
    })
}

/// The reference partitions of the test swings and their agreement with the phases.
pub fn modularity_reference(
    swings: &[Swing],
    phases: &[Vec<usize>],
    min_steps: usize,
) -> Result<ModularityReference, ModularityError> {
    let bins: Vec<Vec<usize>> = swings
        .iter()
        .map(|s| md::equal_time_bins(s.len(), PHASES))
        .collect();
    let dim = swingleg_sim::N_FEATURES;
    let mut data: Vec<f64> = swings
        .iter()
        .flat_map(|s| s.features.iter().flatten().copied())
        .collect();
    md::standardise(&mut data, dim);
    let flat = md::kmeans(&data, dim, PHASES, KMEANS_RESTARTS, KMEANS_SEED)?;
    let mut rest = flat.as_slice();
    let km: Vec<Vec<usize>> = swings
        .iter()
        .map(|s| {
            let (a, b) = rest.split_at(s.len());
            rest = b;
            a.to_vec()
        })
        .collect();
    Ok(ModularityReference {
        phases: modularity_of(phases, PHASES, phases, min_steps)?,
        time_bins: modularity_of(&bins, PHASES, phases, min_steps)?,
        kmeans: modularity_of(&km, PHASES, phases, min_steps)?,
        kmeans_seed: KMEANS_SEED,
        kmeans_restarts: KMEANS_RESTARTS,
    })
}

/// Times (s) of the steps whose arg-max layer differs from the previous step's.
pub fn switch_times(argmax: &[usize], t_s: &[f64]) -> Vec<f64> {
    (1..argmax.len())
        .filter(|&i| argmax[i] != argmax[i - 1])
        .map(|i| t_s[i])
        .collect()
}

/// Switches of `a` with a switch of `b` at most `tol_s` away.
pub fn matched_switches(a: &[f64], b: &[f64], tol_s: f64) -> usize {
    a.iter()
        .filter(|&&t| b.iter().any(|&u| (t - u).abs() <= tol_s + 1e-12))
        .count()
}

fn rms(data: &[grp_core::Sequence]) -> f64 {
    let (mut sq, mut n) = (0.0, 0usize);
    for s in data {
        for t in &s.targets {
            sq += t * t;
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { (sq / n as f64).sqrt() }
}

/// Runs every experiment: demonstrations, the six trainings, the analyses and the closed-loop
/// evaluations. `observer(i, metrics)` follows training configuration `i` and may stop it, in
/// which case the whole study stops with [`ReproduceError::Stopped`], which holds the models
/// of the learners that finished.
pub fn run_study(
    plan: &Plan,
    observer: &(dyn Fn(usize, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Result<Study, ReproduceError> {
    let sc = &plan.run.scenario;
    let demos = Demonstrations::generate(sc, &sc.training_set())?;
    let (outcomes, train_seconds): (Vec<_>, Vec<_>) =
        train_all(plan, &demos, observer).into_iter().unzip();
    if outcomes.iter().any(|o| {
        o.as_ref().is_ok_and(|o| o.stopped_early) || matches!(o, Err(JobError::Interrupted))
    }) {
        let (mut finished, mut stopped) = (Vec::new(), Vec::new());
        for (e, o) in plan.learners().iter().zip(outcomes) {
            match o {
                Ok(o) if !o.stopped_early => finished.push((e.name.clone(), o.model)),
                _ => stopped.push(e.name.clone()),
            }
        }
        return Err(ReproduceError::Stopped { finished, stopped });
    }
    let test = Demonstrations::generate(sc, &sc.test_set())?;
    let mut outcomes = outcomes;
    let recipe_outcomes = outcomes.split_off(plan.experiments.len());
    let mut study = analyse(plan, &demos, test.swings, outcomes)?;
    study.train_seconds = train_seconds;
    let phases = phase_labels(&study.test_swings)?;
    let cx = crate::recipes::Context {
        scenario: sc,
        sets: &closed_loop_sets(plan),
        test_swings: &study.test_swings,
        phases: &phases,
        min_steps: min_steps(study.results.criteria.active_min_ms, sc.dt_s()),
    };
    let mut it = recipe_outcomes.into_iter();
    for recipe in &plan.recipes {
        let mut next = || match it.next() {
            Some(Ok(o)) => Ok(o.model),
            Some(Err(e)) => Err(e.to_string()),
            None => Err("not trained".to_string()),
        };
        let (hip, knee) = (next(), next());
        let r = crate::recipes::evaluate(recipe, hip, knee, &cx)?;
        study.results.recipes.push(r);
    }
    study.results.claims = claims(&study.results);
    Ok(study)
}

/// The closed-loop sets of a plan: (name, seed, initial conditions) for the validation swings
/// (when the scenario has them), the test swings and the extra test swings (when asked for).
pub fn closed_loop_sets(plan: &Plan) -> Vec<(&'static str, u64, Vec<InitialCondition>)> {
    let sc = &plan.run.scenario;
    let mut sets = Vec::new();
    if sc.config().validation_swings > 0 {
        sets.push((
            "validation",
            sc.config().validation_seed,
            sc.validation_set(),
        ));
    }
    sets.push(("test", sc.config().test_seed, sc.test_set()));
    if plan.extra_test_swings > 0 {
        let ics = sample_initial_conditions(sc, plan.extra_test_swings, plan.extra_test_seed);
        sets.push(("extra", plan.extra_test_seed, ics));
    }
    sets
}

/// The analyses of [`run_study`] once the models are trained.
pub fn analyse(
    plan: &Plan,
    demos: &Demonstrations,
    test_swings: Vec<Swing>,
    outcomes: Vec<Result<grp_core::TrainOutcome, JobError>>,
) -> Result<Study, ReproduceError> {
    let sc = &plan.run.scenario;
    let criteria = Criteria::default();
    let paper = Paper::default();
    let figure_swing = FIGURE_SWING;
    let seqs = PerJoint {
        hip: demos.sequences(Joint::Hip),
        knee: demos.sequences(Joint::Knee),
    };
    let test_seqs = Demonstrations {
        swings: test_swings.clone(),
    };
    let test_seqs = PerJoint {
        hip: test_seqs.sequences(Joint::Hip),
        knee: test_seqs.sequences(Joint::Knee),
    };
    let data = DataSummary {
        training_swings: demos.swings.len(),
        training_samples: seqs.hip.iter().map(|s| s.len()).sum(),
        training_seed: sc.config().train_seed,
        test_swings: test_swings.len(),
        test_seed: sc.config().test_seed,
        validation_swings: sc.config().validation_swings,
        validation_seed: sc.config().validation_seed,
        dt_s: sc.dt_s(),
        target_rms_nm: PerJoint {
            hip: rms(&seqs.hip),
            knee: rms(&seqs.knee),
        },
        figure_swing,
    };
    let min_active = min_steps(criteria.active_min_ms, sc.dt_s());
    let phases = phase_labels(&test_swings)?;
    let modularity_reference = modularity_reference(&test_swings, &phases, min_active)?;

    let mut configurations = Vec::new();
    let mut models = Vec::new();
    let mut along_all = Vec::new();
    for (e, outcome) in plan.experiments.iter().zip(outcomes) {
        let layers = e.config.config().layers;
        let mut entry = ConfigResult {
            name: e.name.clone(),
            joint: e.joint,
            layers,
            seed: e.seed,
            error: None,
            trained: None,
            modularity: None,
        };
        let outcome = match outcome {
            Ok(o) => o,
            Err(err) => {
                entry.error = Some(err.to_string());
                configurations.push(entry);
                models.push(None);
                along_all.push(Vec::new());
                continue;
            }
        };
        let model = outcome.model;
        let (train_data, test_data, target_rms) = match e.joint {
            Joint::Hip => (&seqs.hip, &test_seqs.hip, data.target_rms_nm.hip),
            Joint::Knee => (&seqs.knee, &test_seqs.knee, data.target_rms_nm.knee),
        };
        let model_err = |swing: usize| {
            let name = e.name.clone();
            move |source| ReproduceError::Model {
                name,
                swing,
                source: Box::new(source),
            }
        };
        let fit = grp_core::fit_report(&model, train_data).map_err(model_err(0))?;
        let test_fit = grp_core::fit_report(&model, test_data).map_err(model_err(0))?;
        let along = test_swings
            .iter()
            .enumerate()
            .map(|(i, s)| values_along(&model, s).map_err(model_err(i)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut pi_min = vec![f64::INFINITY; layers];
        for v in along.iter().flatten() {
            for (m, p) in pi_min.iter_mut().zip(&v.responsibility) {
                *m = m.min(*p);
            }
        }
        let argmax: Vec<Vec<usize>> = along.iter().map(|a| argmax_layers(a)).collect();
        entry.modularity = Some(modularity_of(&argmax, layers, &phases, min_active)?);
        let per_swing: Vec<Vec<usize>> = argmax
            .iter()
            .map(|a| active_layers(a, layers, min_active))
            .collect();
        let count_per_swing: Vec<usize> = per_swing.iter().map(Vec::len).collect();
        let mut swings_by_count = vec![0; layers + 1];
        for &c in &count_per_swing {
            swings_by_count[c] += 1;
        }
        let mut on_any: Vec<usize> = per_swing.iter().flatten().copied().collect();
        on_any.sort_unstable();
        on_any.dedup();
        let figure = per_swing.get(figure_swing).cloned().unwrap_or_default();
        let figure_ms = argmax
            .get(figure_swing)
            .map(|a| {
                argmax_steps(a, layers)
                    .iter()
                    .map(|&s| s as f64 * sc.dt_s() * 1e3)
                    .collect()
            })
            .unwrap_or_default();
        let switch_times_s = argmax
            .iter()
            .zip(&test_swings)
            .map(|(a, s)| switch_times(a, &s.t_s))
            .collect();
        let last_episode =
            outcome.history.last().cloned().ok_or_else(|| {
                ReproduceError::Options(format!("{}: no episode was run", e.name))
            })?;
        entry.trained = Some(Trained {
            model_file: format!("models/{}.json", e.name),
            model_hash: model.content_hash(),
            episodes: model.episodes_trained(),
            gamma_final: model.gamma(),
            last_episode,
            rmse_over_target_rms: fit.rmse / target_rms,
            fit,
            test_fit,
            test_responsibility_min: pi_min,
            active: ActiveLayers {
                figure_swing_count: figure.len(),
                figure_swing: figure,
                count_per_swing,
                per_swing,
                on_any_swing: on_any,
                swings_by_count,
                figure_swing_argmax_ms: figure_ms,
            },
            switch_times_s,
        });
        configurations.push(entry);
        models.push(Some(model));
        along_all.push(along);
    }

    let trained_at = |joint, layers| {
        plan.index(joint, layers)
            .and_then(|i| configurations[i].trained.as_ref().map(|t| (i, t)))
    };
    let switching = match (
        trained_at(Joint::Knee, SWITCH_PAIR.0),
        trained_at(Joint::Knee, SWITCH_PAIR.1),
    ) {
        (Some((ia, a)), Some((ib, b))) => {
            let tol = criteria.switch_tolerance_ms * 1e-3;
            let (mut matched, mut total) = (0, 0);
            for (sa, sb) in a.switch_times_s.iter().zip(&b.switch_times_s) {
                matched += matched_switches(sa, sb, tol) + matched_switches(sb, sa, tol);
                total += sa.len() + sb.len();
            }
            let fa = a
                .switch_times_s
                .get(figure_swing)
                .cloned()
                .unwrap_or_default();
            let fb = b
                .switch_times_s
                .get(figure_swing)
                .cloned()
                .unwrap_or_default();
            Some(SwitchComparison {
                a: configurations[ia].name.clone(),
                b: configurations[ib].name.clone(),
                figure_swing_matched: matched_switches(&fa, &fb, tol)
                    + matched_switches(&fb, &fa, tol),
                figure_swing_total: fa.len() + fb.len(),
                figure_swing_a_s: fa,
                figure_swing_b_s: fb,
                matched,
                total,
                fraction: (total > 0).then(|| matched as f64 / total as f64),
            })
        }
        _ => None,
    };

    let (hip_i, knee_i) = (
        plan.index(Joint::Hip, CLOSED_LOOP_LAYERS.0),
        plan.index(Joint::Knee, CLOSED_LOOP_LAYERS.1),
    );
    let pair = match (
        hip_i.and_then(|i| models[i].clone()),
        knee_i.and_then(|i| models[i].clone()),
    ) {
        (Some(hip), Some(knee)) => Some(ModelPair {
            scenario: plan.run.config.scenario.clone(),
            hip,
            knee,
        }),
        _ => None,
    };
    let sets = closed_loop_sets(plan);
    let set_of = |name: &str, seed: u64, swings: usize, report: EvalReport| ClosedLoopSet {
        set: name.to_string(),
        seed,
        swings,
        report,
    };
    let (closed_loop, evaluation) = match &pair {
        None => (None, None),
        Some(pair) => {
            let (mut validation, mut test, mut extra, mut test_eval) = (None, None, None, None);
            for (name, seed, ics) in &sets {
                let ev = evaluate(sc, &pair.hip, &pair.knee, ics)?;
                let set = Some(set_of(name, *seed, ics.len(), ev.report.clone()));
                match *name {
                    "validation" => validation = set,
                    "test" => {
                        test = set;
                        test_eval = Some(ev);
                    }
                    _ => extra = set,
                }
            }
            let cl = ClosedLoop {
                hip: experiment_name(Joint::Hip, CLOSED_LOOP_LAYERS.0),
                knee: experiment_name(Joint::Knee, CLOSED_LOOP_LAYERS.1),
                model_hash: pair.content_hash(),
                validation,
                test: test.expect("the test set is always evaluated"),
                extra,
            };
            (Some(cl), test_eval)
        }
    };
    let bc = LinearBc::fit(demos)?;
    let bc_fit = demos
        .swings
        .iter()
        .map(|s| bc.torques_along(s))
        .collect::<Result<Vec<_>, _>>()?;
    let training_fit = TorqueFit::of(
        demos
            .swings
            .iter()
            .zip(&bc_fit)
            .map(|(s, p)| (s, p.as_slice())),
    );
    let (mut validation, mut test, mut extra) = (None, None, None);
    for (name, seed, ics) in &sets {
        let (_, report) = evaluate_with(sc, ics, || &bc, |s| bc.torques_along(s))?;
        let set = Some(set_of(name, *seed, ics.len(), report));
        match *name {
            "validation" => validation = set,
            "test" => test = set,
            _ => extra = set,
        }
    }
    let linear_bc = LinearBcResults {
        weights: bc.clone(),
        training_fit,
        validation,
        test: test.expect("the test set is always evaluated"),
        extra,
    };

    let mut results = Results {
        format: RESULTS_FORMAT.to_string(),
        format_version: RESULTS_FORMAT_VERSION,
        grp_version: env!("CARGO_PKG_VERSION").to_string(),
        run_config: plan.run.config.clone(),
        criteria,
        paper,
        data,
        configurations,
        switching,
        closed_loop,
        modularity_reference,
        linear_bc,
        recipes: Vec::new(),
        claims: Vec::new(),
    };
    results.claims = claims(&results);
    Ok(Study {
        results,
        models,
        test_swings,
        along: along_all,
        closed_loop_pair: pair,
        closed_loop: evaluation,
        train_seconds: Vec::new(),
    })
}

// ---------------------------------------------------------------------------------------------
// Claims and the report. Every number is formatted from `Results` with one of these helpers,
// so that the report shows exactly what `results.json` holds.

/// Two decimals (N·m, degrees, fractions).
pub fn f2(v: f64) -> String {
    format!("{v:.2}")
}

/// Three decimals (times in s, responsibilities).
pub fn f3(v: f64) -> String {
    format!("{v:.3}")
}

fn f2o(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_string(), f2)
}

fn list(v: &[f64], f: fn(f64) -> String) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.iter().map(|&x| f(x)).collect::<Vec<_>>().join(", ")
    }
}

fn layer_list(v: &[usize]) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

fn times_list(v: &[f64]) -> String {
    const SHOWN: usize = 8;
    let mut s = list(&v[..v.len().min(SHOWN)], f3);
    if v.len() > SHOWN {
        s.push_str(", …");
    }
    s
}

/// "yes" when at least half the test swings have exactly `want` active layers, "partly" when
/// some do, "no" when none does.
fn active_verdict(t: &Trained, want: usize) -> Verdict {
    let n = t.active.count_per_swing.len();
    let hits = t.active.swings_by_count.get(want).copied().unwrap_or(0);
    if n > 0 && 2 * hits >= n {
        Verdict::Yes
    } else if hits > 0 {
        Verdict::Partly
    } else {
        Verdict::No
    }
}

fn active_text(r: &Results, t: &Trained, want: usize) -> String {
    let phases = r
        .configurations
        .iter()
        .find(|c| c.trained.as_ref().is_some_and(|x| std::ptr::eq(x, t)))
        .and_then(|c| c.modularity.as_ref())
        .map_or_else(String::new, |m| {
            format!(
                "; arg-max layer vs the target's phase: NMI {} (equal time bins {})",
                f3(m.nmi),
                f3(r.modularity_reference.time_bins.nmi)
            )
        });
    format!(
        "{} active on test swing {} (layers {}); exactly {} active on {} of {} test swings{phases}",
        t.active.figure_swing_count,
        r.data.figure_swing,
        layer_list(&t.active.figure_swing),
        want,
        t.active.swings_by_count.get(want).copied().unwrap_or(0),
        t.active.count_per_swing.len()
    )
}

fn fit_text(r: &Results, t: &Trained, joint: Joint) -> String {
    let rms = match joint {
        Joint::Hip => r.data.target_rms_nm.hip,
        Joint::Knee => r.data.target_rms_nm.knee,
    };
    format!(
        "RMSE {} N·m = {} × the target's RMS {} N·m (training swings; with r_RP: {} N·m)",
        f2(t.fit.rmse),
        f2(t.rmse_over_target_rms),
        f2(rms),
        f2(t.fit.rmse_reference)
    )
}

fn closed_claims(
    r: &Results,
    set: &ClosedLoopSet,
    id: usize,
    (pair, label): (&str, &str),
) -> Vec<Claim> {
    let p = &r.paper;
    let (l, t) = (&set.report.learned, &set.report.target);
    let all = all_touchdown(l);
    let v = match (l.mean_deg, l.max_deg) {
        (Some(mean), Some(max))
            if all && mean <= p.learned_mean_deg && max <= p.learned_max_deg =>
        {
            Verdict::Yes
        }
        (Some(mean), _) if mean <= p.learned_mean_deg => Verdict::Partly,
        _ => Verdict::No,
    };
    let summary = |c: &ControllerSummary| {
        format!(
            "mean {}°, max {}°, {}/{} touchdowns",
            f2o(c.mean_deg),
            f2o(c.max_deg),
            c.touchdowns,
            set.swings
        )
    };
    let margin = match (l.mean_deg, t.mean_deg) {
        (Some(lm), Some(tm)) if all && lm <= tm + r.criteria.target_margin_deg => Verdict::Yes,
        _ => Verdict::No,
    };
    vec![
        Claim {
            id: format!("C{id}"),
            paper: format!(
                "Closed loop, {pair}, {label}: mean landing error {}°, max {}°, every swing lands",
                f2(p.learned_mean_deg),
                f2(p.learned_max_deg)
            ),
            ours: format!("learned: {}", summary(l)),
            verdict: v,
        },
        Claim {
            id: format!("C{}", id + 1),
            paper: format!(
                "{label}: learned mean at most {}° above the target controller's (project goal; paper's target: {}°, max {}°)",
                f2(r.criteria.target_margin_deg),
                f2(p.target_mean_deg),
                f2(p.target_max_deg)
            ),
            ours: format!("target: {}; learned: {}", summary(t), summary(l)),
            verdict: margin,
        },
    ]
}

/// The paper's claims (`docs/spec.md#claims`) beside our result, with verdicts under
/// [`Results::criteria`].
pub fn claims(r: &Results) -> Vec<Claim> {
    let c = &r.criteria;
    let p = &r.paper;
    let name = experiment_name;
    let get = |j, m| r.trained(&name(j, m));
    let mut out = Vec::new();
    let mut push = |paper: String, res: Option<(String, Verdict)>| {
        let (ours, verdict) =
            res.unwrap_or_else(|| ("a configuration failed to train".into(), Verdict::NotTested));
        out.push(Claim {
            id: format!("C{}", out.len() + 1),
            paper,
            ours,
            verdict,
        });
    };
    let fit_ok = |t: &Trained| t.rmse_over_target_rms <= c.fit_well_max_fraction;

    push(
        format!("Hip, {} layer: the output overlaps the target", 1),
        get(Joint::Hip, 1).map(|t| {
            (
                fit_text(r, t, Joint::Hip),
                if fit_ok(t) { Verdict::Yes } else { Verdict::No },
            )
        }),
    );
    push(
        format!("Hip, {} layer: RP ≡ 1", 1),
        get(Joint::Hip, 1).map(|t| {
            let min = t.test_responsibility_min.first().copied().unwrap_or(0.0);
            (
                format!(
                    "π^1: mean {} (training swings), min {} along the test swings",
                    f3(t.fit.mean_responsibility.first().copied().unwrap_or(0.0)),
                    f3(min)
                ),
                if min >= c.rp_one_min {
                    Verdict::Yes
                } else {
                    Verdict::No
                },
            )
        }),
    );
    push(
        format!("Hip, {} layers fit slightly better than {}", 3, 1),
        get(Joint::Hip, 1).zip(get(Joint::Hip, 3)).map(|(a, b)| {
            (
                format!(
                    "RMSE {} N·m ({} layers) vs {} N·m ({} layer); with r_RP: {} vs {} N·m",
                    f2(b.fit.rmse),
                    3,
                    f2(a.fit.rmse),
                    1,
                    f2(b.fit.rmse_reference),
                    f2(a.fit.rmse_reference)
                ),
                if b.fit.rmse < a.fit.rmse {
                    Verdict::Yes
                } else {
                    Verdict::No
                },
            )
        }),
    );
    push(
        format!(
            "Hip, {} layers: only {} of {} layers active on a test swing",
            3, p.hip3_active, 3
        ),
        get(Joint::Hip, 3).map(|t| {
            (
                active_text(r, t, p.hip3_active),
                active_verdict(t, p.hip3_active),
            )
        }),
    );
    push(
        format!("Knee, {} layer cannot match the target", 1),
        get(Joint::Knee, 1).map(|t| {
            (
                fit_text(r, t, Joint::Knee),
                if fit_ok(t) { Verdict::No } else { Verdict::Yes },
            )
        }),
    );
    push(
        format!("Knee, {} layers fits well", 3),
        get(Joint::Knee, 3).map(|t| {
            (
                fit_text(r, t, Joint::Knee),
                if fit_ok(t) { Verdict::Yes } else { Verdict::No },
            )
        }),
    );
    push(
        format!(
            "Knee, {} layers: {} controllers, switching between them",
            3, p.knee3_active
        ),
        get(Joint::Knee, 3).map(|t| {
            let switches = t
                .switch_times_s
                .get(r.data.figure_swing)
                .map_or(0, Vec::len);
            let v = active_verdict(t, p.knee3_active);
            (
                format!(
                    "{}; {} switches on test swing {}",
                    active_text(r, t, p.knee3_active),
                    switches,
                    r.data.figure_swing
                ),
                if switches == 0 && v == Verdict::Yes {
                    Verdict::Partly
                } else {
                    v
                },
            )
        }),
    );
    let knees: Vec<Option<&Trained>> = [1, 3, 5, 7].iter().map(|&m| get(Joint::Knee, m)).collect();
    push(
        format!(
            "More knee layers fit better ({} → {} → {} → {} layers)",
            1, 3, 5, 7
        ),
        knees.iter().copied().collect::<Option<Vec<_>>>().map(|ks| {
            let rm: Vec<f64> = ks.iter().map(|t| t.fit.rmse).collect();
            let rr: Vec<f64> = ks.iter().map(|t| t.fit.rmse_reference).collect();
            let monotone = rm.windows(2).all(|w| w[1] < w[0]);
            let all_better = rm[1..].iter().all(|&x| x < rm[0]);
            (
                format!(
                    "RMSE {} N·m; with r_RP: {} N·m",
                    list(&rm, f2),
                    list(&rr, f2)
                ),
                if monotone {
                    Verdict::Yes
                } else if all_better {
                    Verdict::Partly
                } else {
                    Verdict::No
                },
            )
        }),
    );
    push(
        format!("Knee, {} layers: {} active", 5, p.knee5_active),
        get(Joint::Knee, 5).map(|t| {
            (
                active_text(r, t, p.knee5_active),
                active_verdict(t, p.knee5_active),
            )
        }),
    );
    push(
        format!("Knee, {} layers: {} active", 7, p.knee7_active),
        get(Joint::Knee, 7).map(|t| {
            (
                active_text(r, t, p.knee7_active),
                active_verdict(t, p.knee7_active),
            )
        }),
    );
    push(
        format!(
            "Knee, {} and {} layers switch at the same time steps",
            SWITCH_PAIR.0, SWITCH_PAIR.1
        ),
        r.switching.as_ref().map(|s| {
            let v = match s.fraction {
                Some(f) if f >= c.switch_match_min_fraction => Verdict::Yes,
                Some(f) if f > 0.0 => Verdict::Partly,
                _ => Verdict::No,
            };
            (
                format!(
                    "{} of {} switches within {} ms of a switch of the other model over the test swings ({}); on test swing {}: {} at {} s, {} at {} s",
                    s.matched,
                    s.total,
                    f2(c.switch_tolerance_ms),
                    f2o(s.fraction),
                    r.data.figure_swing,
                    s.a,
                    times_list(&s.figure_swing_a_s),
                    s.b,
                    times_list(&s.figure_swing_b_s)
                ),
                v,
            )
        }),
    );
    // The closed-loop claims have fixed ids whatever ran: C12–C13 the hip-1 + knee-3 pair on
    // the test swings, C14–C15 on the extra test swings, C16–C17 the default recipe's pair on
    // the test swings; a pair or set that is missing gives its two rows as not tested.
    debug_assert_eq!(out.len(), 11, "C1–C11 are always present");
    let pair = format!(
        "hip {} layer + knee {} layers",
        CLOSED_LOOP_LAYERS.0, CLOSED_LOOP_LAYERS.1
    );
    let untested = |out: &mut Vec<Claim>, id: usize, what: &str, why: &str| {
        for (i, claim) in [
            "landing error as the paper's",
            "learned close to the target",
        ]
        .iter()
        .enumerate()
        {
            out.push(Claim {
                id: format!("C{}", id + i),
                paper: format!("Closed loop, {what}: {claim}"),
                ours: why.to_string(),
                verdict: Verdict::NotTested,
            });
        }
    };
    match &r.closed_loop {
        None => {
            for (id, label) in [(12, "test swings"), (14, "extra test swings")] {
                untested(
                    &mut out,
                    id,
                    &format!("{pair}, {label}"),
                    "hip-1 or knee-3 failed to train",
                );
            }
        }
        Some(cl) => {
            out.extend(closed_claims(
                r,
                &cl.test,
                12,
                (&pair, &format!("{} test swings", cl.test.swings)),
            ));
            match &cl.extra {
                Some(extra) => out.extend(closed_claims(
                    r,
                    extra,
                    14,
                    (
                        &pair,
                        &format!("{} extra test swings (seed {})", extra.swings, extra.seed),
                    ),
                )),
                None => untested(
                    &mut out,
                    14,
                    &format!("{pair}, extra test swings"),
                    "no extra test swings were asked for (--extra-test-swings 0)",
                ),
            }
        }
    }
    // The same claims for the default recipe's pair (the model of `grp train`).
    let defaults = r.recipes.iter().find(|x| x.name == "defaults");
    let what = "the default recipe's pair";
    match defaults.and_then(|d| d.sets.iter().find(|s| s.set == "test").map(|set| (d, set))) {
        Some((d, set)) => {
            let pair = format!(
                "{what} (hip {} + knee {} layers, `grp train`'s model)",
                d.hip_layers, d.knee_layers
            );
            let label = format!("{} test swings", set.swings);
            out.extend(closed_claims(r, set, 16, (&pair, &label)));
        }
        None => untested(
            &mut out,
            16,
            &format!("{what}, test swings"),
            if defaults.is_some() {
                "the default recipe failed to train"
            } else {
                "the recipes were not compared"
            },
        ),
    }
    out
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The report's module–phase section: the summary table and the contingency tables.
fn modularity_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
    let _ = writeln!(s, "\n## Modules and the target controller's phases\n");
    let _ = writeln!(
        s,
        "Along the {} test swings (open loop, as above): the arg-max layer of each model against the target controller's phase (1 flex, 2 hold, 3 stop, 4 extend), pooled over all steps. \
         NMI = normalised mutual information (arithmetic-mean normalisation; 1 = the layers are the phases up to renaming, 0 = they tell nothing of the phase); \
         ARI = adjusted Rand index (1 = the same partition, about 0 = chance). A layer is active on a swing when it is the arg-max for at least {} ms. \
         The reference rows know nothing of the controller: {} equal time bins per swing, and k-means (k = {}, seed {}, {} restarts) on the standardised features.\n",
        r.data.test_swings,
        f2(r.criteria.active_min_ms),
        PHASES,
        PHASES,
        r.modularity_reference.kmeans_seed,
        r.modularity_reference.kmeans_restarts
    );
    let _ = writeln!(
        s,
        "| labeling (test swings) | NMI | ARI | switches per swing (mean) | active per swing (mean) |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
    let row = |s: &mut String, name: &str, m: &Modularity| {
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} |",
            f3(m.nmi),
            f3(m.ari),
            f2(m.mean_switches_per_swing),
            f2(m.mean_active_layers_per_swing)
        );
    };
    let mr = &r.modularity_reference;
    row(s, "target phases (themselves)", &mr.phases);
    for c in &r.configurations {
        match &c.modularity {
            Some(m) => row(s, &c.name, m),
            None => {
                let _ = writeln!(s, "| {} | failed | failed | — | — |", c.name);
            }
        }
    }
    row(s, "reference: equal time bins", &mr.time_bins);
    row(s, "reference: k-means on the features", &mr.kmeans);
    let _ = writeln!(
        s,
        "\nFraction of all test-swing steps with a given arg-max layer and target phase (the cells of one configuration sum to 1):\n"
    );
    let _ = writeln!(
        s,
        "| configuration, layer | phase 1 | phase 2 | phase 3 | phase 4 |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
    for c in &r.configurations {
        if let Some(m) = &c.modularity {
            for (k, rowv) in m.contingency.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "| {}, layer {} | {} |",
                    c.name,
                    k + 1,
                    list_sep(rowv, " | ")
                );
            }
        }
    }
}

fn list_sep(v: &[f64], sep: &str) -> String {
    v.iter().map(|&x| f3(x)).collect::<Vec<_>>().join(sep)
}

/// The report's reading of the numbers: deviation against imitation, modules against phases.
fn meaning_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
    let _ = writeln!(s, "\n## What the numbers mean\n");
    let sets: Vec<(&str, &ClosedLoopSet)> = match &r.closed_loop {
        Some(cl) => [Some(&cl.test), cl.extra.as_ref()]
            .into_iter()
            .flatten()
            .map(|x| (x.set.as_str(), x))
            .collect(),
        None => Vec::new(),
    };
    for (name, set) in sets {
        let (t, l) = (&set.report.target, &set.report.learned);
        let short = set
            .report
            .swings
            .iter()
            .filter(|w| {
                w.target.outcome == swingleg_sim::Outcome::Touchdown
                    && w.target.alpha_end_deg.is_some_and(|a| a < w.alpha_tgt_deg)
            })
            .count();
        let better =
            all_touchdown(l) && matches!((l.mean_deg, t.mean_deg), (Some(lm), Some(tm)) if lm < tm);
        let bc = [
            r.linear_bc.test.clone(),
            r.linear_bc
                .extra
                .clone()
                .unwrap_or_else(|| r.linear_bc.test.clone()),
        ]
        .into_iter()
        .find(|b| b.set == name)
        .map(|b| b.report);
        let bc_text = bc.map_or_else(String::new, |b| {
            format!(
                " The linear behaviour-cloning baseline's mean gap on the same swings is {}° (signed mean {}°).",
                f2o(b.imitation.mean_gap_deg),
                f2o(b.learned.signed_mean_deg)
            )
        });
        if better {
            let _ = writeln!(
                s,
                "- **{name} swings: the GRP lands better than the target it imitates, by deviating from it.** The target controller lands short on {short} of {} swings: its signed mean error α_end − α_tgt is {}° (mean |error| {}°); \
                 the GRP's signed mean is {}° (mean |error| {}°). The GRP's landings differ from the target's by {}° on average (max {}°), \
                 so its smaller landing error is a departure from the demonstrated behaviour, not an imitation of it.{bc_text}",
                set.swings,
                f2o(t.signed_mean_deg),
                f2o(t.mean_deg),
                f2o(l.signed_mean_deg),
                f2o(l.mean_deg),
                f2o(set.report.imitation.mean_gap_deg),
                f2o(set.report.imitation.max_gap_deg)
            );
        } else {
            let _ = writeln!(
                s,
                "- **{name} swings:** target signed mean error {}° (short on {short} of {} swings), GRP {}° ({} of {} swings touched down); the GRP's landings differ from the target's by {}° on average (max {}°) where both touched down.{bc_text}",
                f2o(t.signed_mean_deg),
                set.swings,
                f2o(l.signed_mean_deg),
                l.touchdowns,
                set.swings,
                f2o(set.report.imitation.mean_gap_deg),
                f2o(set.report.imitation.max_gap_deg)
            );
        }
    }
    let mr = &r.modularity_reference;
    let best_ref = mr.time_bins.nmi.max(mr.kmeans.nmi);
    for c in r.configurations.iter().filter(|c| c.layers > 1) {
        let Some(m) = &c.modularity else { continue };
        let verdict = if m.nmi > best_ref {
            "agree with the target's phases better than the partitions that know nothing of the controller"
        } else {
            "agree with the target's phases no better than the partitions that know nothing of the controller, so the layers are not the controller's phases"
        };
        let _ = writeln!(
            s,
            "- **{}**: NMI {} and ARI {} against the phases (equal time bins {} / {}, k-means {} / {}): its layers {verdict}. \
             It uses {} layers per test swing on average and switches {} times per swing, where the target switches phase {} times.",
            c.name,
            f3(m.nmi),
            f3(m.ari),
            f3(mr.time_bins.nmi),
            f3(mr.time_bins.ari),
            f3(mr.kmeans.nmi),
            f3(mr.kmeans.ari),
            f2(m.mean_active_layers_per_swing),
            f2(m.mean_switches_per_swing),
            f2(mr.phases.mean_switches_per_swing)
        );
    }
    let _ = writeln!(
        s,
        "\nThe paper's claims about active layers and switching (C4, C7, C9–C11) count layers and switches only; the rows above say whether those layers mean anything: \
         a count can match the paper while the layers cut the swing differently from the controller's phases.\n"
    );
}

/// `report.md`, from the numbers of `results.json` only.
pub fn report_markdown(r: &Results) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let cfg = &r.run_config;
    let _ = writeln!(s, "# grp reproduce: the paper's claims beside ours\n");
    let _ = writeln!(
        s,
        "Written by `grp reproduce` (grp {}) from `results.json`; every number here is read from it. \
         Master seed {}, {} training swings ({} samples, dt = {} s), {} test swings; \
         hip learner: {} episodes, knee learner: {} episodes (the six configurations differ only in their number of layers).\n",
        r.grp_version,
        cfg.seed,
        r.data.training_swings,
        r.data.training_samples,
        f3(r.data.dt_s),
        r.data.test_swings,
        cfg.hip.episodes,
        cfg.knee.episodes
    );
    let d = &r.data;
    let _ = writeln!(
        s,
        "Which swings each number comes from: **training** = the {} demonstrations the learners and the linear baseline were fitted on (seed {}); \
         **validation** = {} swings (seed {}) on which hyper-parameters are to be chosen; **test** = the {} test swings (seed {}), which only score; \
         **extra** = further test swings from another seed. Every table below names its set.\n",
        d.training_swings,
        d.training_seed,
        d.validation_swings,
        d.validation_seed,
        d.test_swings,
        d.test_seed
    );
    let failed = r.failed();
    if !failed.is_empty() {
        let _ = writeln!(
            s,
            "**Training failed for {}**: see `configurations[].error` in `results.json`; claims that need them are marked *not tested*.\n",
            failed.join(", ")
        );
        for c in r.configurations.iter().filter(|c| c.error.is_some()) {
            let _ = writeln!(
                s,
                "- {}: {}",
                c.name,
                c.error.as_deref().unwrap_or_default()
            );
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## Claims (as docs/spec.md#claims states them)\n");
    let _ = writeln!(s, "| # | Claim (paper) | Our result | Holds |");
    let _ = writeln!(s, "| --- | --- | --- | --- |");
    for c in &r.claims {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            c.id,
            cell(&c.paper),
            cell(&c.ours),
            c.verdict.as_str()
        );
    }
    let k = &r.criteria;
    let _ = writeln!(
        s,
        "\nCriteria: a layer is active on a swing when its π^k is the largest for at least {} ms of it; \
         a fit overlaps / fits well / matches when its RMSE over the training swings is at most {} × the RMS of the target torque; \
         \"RP ≡ 1\" when π^1 ≥ {} all along the test swings; two switches coincide within {} ms and the switching times coincide when at least {} of the switches do; \
         an active-layer claim holds (\"yes\") when at least half the test swings have that many active layers, \"partly\" when some do. \
         Responsibilities are computed along the target controller's test swings (open loop).\n",
        f2(k.active_min_ms),
        f2(k.fit_well_max_fraction),
        f2(k.rp_one_min),
        f2(k.switch_tolerance_ms),
        f2(k.switch_match_min_fraction)
    );

    let _ = writeln!(s, "## Configurations\n");
    let _ = writeln!(
        s,
        "Open loop, the models fed the target controller's recorded swings: the RMSE columns are over the training swings, \"test RMSE\" and the active layers over the test swings.\n"
    );
    let _ = writeln!(
        s,
        "| configuration | RMSE, predicted π (N·m) | RMSE, reference r_RP (N·m) | RMSE per generator (N·m) | mean π per layer | test RMSE, predicted π (N·m) | γ final | active layers, test swing {} | test swings by number of active layers |",
        r.data.figure_swing
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for c in &r.configurations {
        match &c.trained {
            None => {
                let _ = writeln!(
                    s,
                    "| {} | failed | failed | — | — | — | — | — | — |",
                    c.name
                );
            }
            Some(t) => {
                let by_count = t
                    .active
                    .swings_by_count
                    .iter()
                    .enumerate()
                    .filter(|&(_, &n)| n > 0)
                    .map(|(a, n)| format!("{a} active: {n}"))
                    .collect::<Vec<_>>()
                    .join("; ");
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {:.3e} | {} | {} |",
                    c.name,
                    f2(t.fit.rmse),
                    f2(t.fit.rmse_reference),
                    list(&t.fit.rmse_generator, f2),
                    list(&t.fit.mean_responsibility, f3),
                    f2(t.test_fit.rmse),
                    t.gamma_final,
                    layer_list(&t.active.figure_swing),
                    by_count
                );
            }
        }
    }

    modularity_section(&mut s, r);

    let _ = writeln!(s, "\n## Closed loop\n");
    match &r.closed_loop {
        None => {
            let _ = writeln!(
                s,
                "GRP not run: hip-1 or knee-3 failed to train. The linear baseline's rows follow.\n"
            );
        }
        Some(cl) => {
            let _ = writeln!(
                s,
                "GRP = {} + {}, model `models/closed_loop.json` (hash `{}`): τ = Σ_k G^k π^k of each model drives its joint. \
                 Linear BC = linear least squares from the 8 features and a constant to both torques, fitted on the training swings (torque RMSE there: hip {} N·m, knee {} N·m).\n",
                cl.hip,
                cl.knee,
                cl.model_hash,
                f2(r.linear_bc.training_fit.hip_rmse_nm),
                f2(r.linear_bc.training_fit.knee_rmse_nm)
            );
        }
    }
    let _ = writeln!(
        s,
        "Landing error |α_end − α_tgt| (mean, max over touchdowns); signed mean α_end − α_tgt (negative: the leg lands before it has retracted back to α_tgt, short); \
         imitation gap |α_end(controller) − α_end(target)| over the swings where both touched down; \
         fit = open-loop torque RMSE of the controller along the target controller's swings of the same set.\n"
    );
    let _ = writeln!(
        s,
        "| set | seed | swings | controller | mean (°) | max (°) | signed mean (°) | touchdowns | timeouts | diverged | gap mean (°) | gap max (°) | fit hip (N·m) | fit knee (N·m) |"
    );
    let _ = writeln!(
        s,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    let mut row = |set: &ClosedLoopSet, who: &str, c: &ControllerSummary, learned: bool| {
        let rep = &set.report;
        let (gm, gx, fh, fk) = if learned {
            (
                f2o(rep.imitation.mean_gap_deg),
                f2o(rep.imitation.max_gap_deg),
                f2(rep.fit.hip_rmse_nm),
                f2(rep.fit.knee_rmse_nm),
            )
        } else {
            ("—".into(), "—".into(), "—".into(), "—".into())
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {who} | {} | {} | {} | {} | {} | {} | {gm} | {gx} | {fh} | {fk} |",
            set.set,
            set.seed,
            set.swings,
            f2o(c.mean_deg),
            f2o(c.max_deg),
            f2o(c.signed_mean_deg),
            c.touchdowns,
            c.timeouts,
            c.diverged
        );
    };
    let bc = &r.linear_bc;
    let grp_sets: Vec<Option<&ClosedLoopSet>> = match &r.closed_loop {
        Some(cl) => vec![cl.validation.as_ref(), Some(&cl.test), cl.extra.as_ref()],
        None => vec![None, None, None],
    };
    let bc_sets = [bc.validation.as_ref(), Some(&bc.test), bc.extra.as_ref()];
    for (g, b) in grp_sets.into_iter().zip(bc_sets) {
        if let Some(b) = b {
            row(b, "target", &b.report.target, false);
        }
        if let Some(g) = g {
            row(g, "GRP", &g.report.learned, true);
        }
        if let Some(b) = b {
            row(b, "linear BC", &b.report.learned, true);
        }
    }
    meaning_section(&mut s, r);
    s.push('\n');
    crate::recipes::report_section(&mut s, &r.recipes);

    let _ = writeln!(s, "\n## Figures\n");
    let fs = r.data.figure_swing;
    let figs = [
        (
            "fig4_hip",
            format!(
                "Analogue of Fig. 4: hip torque on test swing {fs}, target vs learned, and each layer's π^k, for 1 and 3 layers. \
                 \"Learned\" is the model output Σ_k G^k π^k evaluated along the target controller's swing (open loop), as in the paper's figures."
            ),
        ),
        (
            "fig5_knee",
            format!(
                "Analogue of Fig. 5: knee torque on test swing {fs}, target vs learned (open loop, as above), and each layer's π^k, for 1, 3, 5 and 7 layers."
            ),
        ),
        (
            "fig6_weights",
            format!(
                "Analogue of Fig. 6: the generator weights W_ij of the knee-3 model's first responsible layer (largest π at the start of test swing {fs}); \
                 row i is the term of input i (W_ii its linear coefficient), column j the input in its exponent. Weights act on the model's normalised inputs."
            ),
        ),
        (
            "modularity",
            format!(
                "Test swing {fs}: the target controller's phase (1 flex, 2 hold, 3 stop, 4 extend) and, open loop along the same swing, each multi-layer model's arg-max layer (the layer with the largest π^k). \
                 Modules that were the controller's phases would switch where the phase does."
            ),
        ),
        (
            "landing_error",
            "Closed-loop landing error per test swing, target vs learned controller (hip-1 + knee-3), with the paper's learned mean as a reference line; a missing bar is a swing without touchdown.".to_string(),
        ),
    ];
    for (stem, caption) in figs {
        let _ = writeln!(
            s,
            "![{stem}]({stem}.svg)\n\n{caption} ([PNG]({stem}.png))\n"
        );
    }
    s
}

// ---------------------------------------------------------------------------------------------
// Figures.

fn torque_panels(study: &Study, plan: &Plan, joint: Joint, swing: usize) -> Vec<Panel> {
    let s = &study.test_swings[swing];
    let target: Vec<f64> = s
        .torques
        .iter()
        .map(|t| match joint {
            Joint::Hip => t.hip_nm,
            Joint::Knee => t.knee_nm,
        })
        .collect();
    let mut panels = Vec::new();
    for (i, e) in plan.experiments.iter().enumerate() {
        if e.joint != joint {
            continue;
        }
        let m = e.config.config().layers;
        let plural = if m == 1 { "layer" } else { "layers" };
        let Some(along) = study.along[i].get(swing) else {
            panels.push(Panel {
                title: format!("{}, {m} {plural}: training failed", joint.name()),
                y_label: "torque (N·m)".into(),
                series: Vec::new(),
                y_range: None,
            });
            continue;
        };
        panels.push(Panel {
            title: format!("{}, {m} {plural}: torque", joint.name()),
            y_label: "torque (N·m)".into(),
            series: vec![
                Series::new("target", s.t_s.clone(), target.clone()),
                Series::new(
                    "learned (open loop)",
                    s.t_s.clone(),
                    along.iter().map(|v| v.total).collect(),
                )
                .dashed(),
            ],
            y_range: None,
        });
        panels.push(Panel {
            title: format!("{}, {m} {plural}: responsibilities", joint.name()),
            y_label: "π^k".into(),
            series: (0..m)
                .map(|k| {
                    Series::new(
                        format!("π^{}", k + 1),
                        s.t_s.clone(),
                        along.iter().map(|v| v.responsibility[k]).collect(),
                    )
                })
                .collect(),
            y_range: Some((-0.05, 1.05)),
        });
    }
    panels
}

/// Draws the five figures into `dir` (each as SVG and PNG) and returns the files written.
pub fn write_figures(
    dir: &Path,
    plan: &Plan,
    study: &Study,
) -> Result<Vec<PathBuf>, ReproduceError> {
    let mut written = Vec::new();
    let r = &study.results;
    let fs = r.data.figure_swing;
    if !study.test_swings.is_empty() {
        for (joint, stem, fig) in [
            (Joint::Hip, "fig4_hip", "Fig. 4"),
            (Joint::Knee, "fig5_knee", "Fig. 5"),
        ] {
            let f = LineFigure {
                title: format!(
                    "{fig}: {}, test swing {fs}; learned = Σ G^k π^k (open loop)",
                    joint.name()
                ),
                x_label: "time (s)".into(),
                panels: torque_panels(study, plan, joint, fs),
            };
            written.extend(line_figure(&f, &dir.join(stem))?);
        }
    }
    // The target's phase and each multi-layer model's arg-max layer on the figure swing.
    if let Some(sw) = study.test_swings.get(fs) {
        let mut panels = vec![Panel {
            title: "target controller: phase (1 flex, 2 hold, 3 stop, 4 extend)".into(),
            y_label: "phase".into(),
            series: vec![Series::new(
                "phase",
                sw.t_s.clone(),
                sw.phases.iter().map(|&p| f64::from(p)).collect(),
            )],
            y_range: Some((0.5, PHASES as f64 + 0.5)),
        }];
        for (i, e) in plan.experiments.iter().enumerate() {
            let m = e.config.config().layers;
            if m < 2 {
                continue;
            }
            let series = match study.along[i].get(fs) {
                Some(along) => vec![Series::new(
                    "arg-max layer",
                    sw.t_s.clone(),
                    argmax_layers(along)
                        .iter()
                        .map(|&k| (k + 1) as f64)
                        .collect(),
                )],
                None => Vec::new(),
            };
            let nmi = study.results.configurations[i]
                .modularity
                .as_ref()
                .map_or_else(
                    || "training failed".to_string(),
                    |md| format!("NMI {}", f3(md.nmi)),
                );
            panels.push(Panel {
                title: format!("{}: arg-max layer ({nmi} over the test swings)", e.name),
                y_label: "layer".into(),
                series,
                y_range: Some((0.5, m as f64 + 0.5)),
            });
        }
        let f = LineFigure {
            title: format!(
                "Test swing {fs}: target phase and each model's arg-max layer (open loop)"
            ),
            x_label: "time (s)".into(),
            panels,
        };
        written.extend(line_figure(&f, &dir.join("modularity"))?);
    }
    // Fig. 6: the knee-3 model's first responsible layer.
    let knee3 = plan.index(Joint::Knee, CLOSED_LOOP_LAYERS.1);
    let labels: Vec<&str> = FEATURE_NAMES_ASCII.to_vec();
    match knee3.and_then(|i| study.models[i].as_ref().map(|m| (i, m))) {
        Some((i, model)) if model.inputs() == labels.len() => {
            let first = study.along[i]
                .get(fs)
                .and_then(|a| a.first())
                .map(|v| argmax_layers(std::slice::from_ref(v))[0])
                .unwrap_or(0);
            let title = format!(
                "Fig. 6 analogue: knee-{} generator {} weights W_ij (row i, column j)",
                CLOSED_LOOP_LAYERS.1,
                first + 1
            );
            written.extend(heatmap(
                &title,
                &labels,
                &labels,
                &model.generator_weights(first),
                &dir.join("fig6_weights"),
            )?);
        }
        _ => {
            written.extend(line_figure(
                &LineFigure {
                    title: "Fig. 6 analogue: knee-3 model not available (training failed)".into(),
                    x_label: String::new(),
                    panels: Vec::new(),
                },
                &dir.join("fig6_weights"),
            )?);
        }
    }
    // Landing error per test swing.
    let (cats, groups, refs) = match &r.closed_loop {
        Some(cl) => {
            let sw = &cl.test.report.swings;
            let nan = |e: Option<f64>| e.unwrap_or(f64::NAN);
            let mut refs = vec![(
                format!("paper: learned mean {}°", f2(r.paper.learned_mean_deg)),
                r.paper.learned_mean_deg,
            )];
            if let Some(m) = cl.test.report.learned.mean_deg {
                refs.push((format!("ours: learned mean {}°", f2(m)), m));
            }
            (
                (0..sw.len()).map(|i| i.to_string()).collect::<Vec<_>>(),
                vec![
                    (
                        "target controller".to_string(),
                        sw.iter().map(|s| nan(s.target.error_deg)).collect(),
                    ),
                    (
                        format!("learned ({} + {})", cl.hip, cl.knee),
                        sw.iter().map(|s| nan(s.learned.error_deg)).collect(),
                    ),
                ],
                refs,
            )
        }
        None => (Vec::new(), Vec::new(), Vec::new()),
    };
    written.extend(grouped_bars(
        "Closed-loop landing error per test swing (no bar: no touchdown)",
        "landing error |α_end − α_tgt| (°)",
        &cats,
        &groups,
        &refs,
        &dir.join("landing_error"),
    )?);
    Ok(written)
}

/// Writes `results.json`, `report.md` (rendered from `results.json` as read back), the models
/// and the figures into `dir`.
pub fn write_outputs(dir: &Path, plan: &Plan, study: &Study) -> Result<(), ReproduceError> {
    let json = study.results.to_json();
    let models = dir.join("models");
    std::fs::create_dir_all(&models).map_err(|source| OutputError::Io {
        path: models.clone(),
        source,
    })?;
    for (c, m) in study.results.configurations.iter().zip(&study.models) {
        if let (Some(t), Some(m)) = (&c.trained, m) {
            write_atomic(&dir.join(&t.model_file), m.to_json().as_bytes())?;
        }
    }
    if let Some(pair) = &study.closed_loop_pair {
        write_atomic(&models.join("closed_loop.json"), pair.to_json().as_bytes())?;
    }
    write_atomic(
        &dir.join("config.toml"),
        plan.run.config.to_toml().as_bytes(),
    )?;
    write_atomic(&dir.join("results.json"), json.as_bytes())?;
    let back = Results::from_json(&json)?;
    write_atomic(&dir.join("report.md"), report_markdown(&back).as_bytes())?;
    write_figures(dir, plan, study)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 14: a stop (Ctrl-C) keeps the learners that had finished, by name.
    #[test]
    fn a_stopped_study_returns_the_learners_that_finished() {
        let mut cfg = crate::config::RunConfig::default();
        cfg.scenario.train_swings = 4;
        cfg.hip.episodes = 2;
        cfg.knee.episodes = 2;
        let plan = Plan::new(cfg, 0, DEFAULT_EXTRA_TEST_SEED).unwrap();
        let names: Vec<String> = plan.learners().iter().map(|e| e.name.clone()).collect();
        let keep = plan
            .learners()
            .iter()
            .position(|e| e.name == "hip-1")
            .unwrap();
        let observer = |i: usize, _: &EpisodeMetrics| {
            if i == keep {
                ControlFlow::Continue(())
            } else {
                ControlFlow::Break(())
            }
        };
        match run_study(&plan, &observer) {
            Err(ReproduceError::Stopped { finished, stopped }) => {
                let kept: Vec<&str> = finished.iter().map(|(n, _)| n.as_str()).collect();
                assert_eq!(kept, ["hip-1"]);
                assert_eq!(finished[0].1.episodes_trained(), 2);
                assert_eq!(stopped.len(), names.len() - 1);
                assert!(!stopped.contains(&"hip-1".to_string()));
            }
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("not stopped"),
        }
    }

    fn values(pi: &[&[f64]]) -> Vec<LayerValues> {
        pi.iter()
            .map(|p| {
                let mut v = LayerValues::new(p.len());
                v.responsibility = p.to_vec();
                v
            })
            .collect()
    }

    #[test]
    fn argmax_takes_the_largest_responsibility_and_the_lower_layer_on_ties() {
        let v = values(&[
            &[0.1, 0.7, 0.2],
            &[0.5, 0.5, 0.0],
            &[0.0, 0.2, 0.9],
            &[0.3, 0.3, 0.3],
        ]);
        assert_eq!(argmax_layers(&v), vec![1, 0, 2, 0]);
        assert!(argmax_layers(&[]).is_empty());
    }

    #[test]
    fn active_layers_need_the_minimum_time_contiguous_or_not() {
        // 10 ms at dt = 1 ms is 10 steps; a float tolerance keeps 0.01 / 0.001 at 10.
        assert_eq!(min_steps(10.0, 1e-3), 10);
        assert_eq!(min_steps(10.0, 3e-3), 4);
        assert_eq!(min_steps(0.0, 1e-3), 1);
        let mut a = vec![0; 6];
        a.extend([1; 4]);
        a.extend([0; 4]);
        a.extend([2; 9]);
        // layer 1: 10 steps in two runs; layer 2: 4; layer 3: 9.
        assert_eq!(active_layers(&a, 3, 10), vec![1]);
        assert_eq!(active_layers(&a, 3, 9), vec![1, 3]);
        assert_eq!(active_layers(&a, 4, 1), vec![1, 2, 3]);
    }

    #[test]
    fn switches_are_where_the_argmax_changes() {
        let a = [0, 0, 1, 1, 0, 2];
        let t = [0.0, 0.001, 0.002, 0.003, 0.004, 0.005];
        assert_eq!(switch_times(&a, &t), vec![0.002, 0.004, 0.005]);
        assert!(switch_times(&[1, 1, 1], &t[..3]).is_empty());
        // Matching within a tolerance, counted from the first list's side.
        assert_eq!(matched_switches(&[0.1, 0.2, 0.5], &[0.105, 0.3], 0.01), 1);
        assert_eq!(matched_switches(&[0.1, 0.2], &[0.11, 0.19], 0.01), 2);
        assert_eq!(matched_switches(&[0.1], &[], 0.01), 0);
    }

    #[test]
    fn modularity_of_labels_against_phases() {
        // Two swings; the second labeling is the phases renamed, the third ignores them.
        let phases = vec![vec![0, 0, 1, 1, 2, 3], vec![0, 1, 1, 2, 2, 3]];
        let renamed: Vec<Vec<usize>> = phases
            .iter()
            .map(|s| s.iter().map(|&p| 3 - p).collect())
            .collect();
        let m = modularity_of(&renamed, 4, &phases, 2).unwrap();
        assert!((m.nmi - 1.0).abs() < 1e-12 && (m.ari - 1.0).abs() < 1e-12);
        assert_eq!(m.switches_per_swing, vec![3, 3]);
        assert_eq!(m.active_layers_per_swing, vec![2, 2]);
        assert_eq!(m.mean_active_layers_per_swing, 2.0);
        assert_eq!(m.contingency[3][0], 3.0 / 12.0);
        let one = vec![vec![0; 6], vec![0; 6]];
        let m = modularity_of(&one, 1, &phases, 2).unwrap();
        assert_eq!((m.nmi, m.ari), (0.0, 0.0));
        assert_eq!(m.mean_switches_per_swing, 0.0);
        assert!(modularity_of(&one[..1], 1, &phases, 2).is_err());
        assert!(modularity_of(&renamed, 3, &phases, 2).is_err());
    }

    #[test]
    fn phases_outside_one_to_four_are_refused() {
        let sc = swingleg_sim::Scenario::default();
        let mut sw = Demonstrations::generate(&sc, &sc.test_set()[..1])
            .unwrap()
            .swings;
        let labels = phase_labels(&sw).unwrap();
        assert_eq!(labels[0][0], 0, "a swing starts in phase 1 (flex)");
        assert_eq!(
            *labels[0].last().unwrap(),
            3,
            "and ends in phase 4 (extend)"
        );
        sw[0].phases[5] = 0;
        let e = phase_labels(&sw).unwrap_err().to_string();
        assert!(e.contains("step 5") && e.contains("1..=4"), "{e}");
    }
}
