//! `grp reproduce`: every experiment of the paper on one run configuration, the numbers in
//! `results.json`, a report of the paper's claims (SPEC §6) beside ours, and figures.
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
//! A layer is *active* on a swing when it has the largest π^k for at least 10 ms of it (SPEC
//! §6), counted over the whole swing (the steps need not be contiguous). A *switch* is a step
//! at which the arg-max layer differs from the previous step's. Layers are numbered 1..m in
//! `results.json` and the report, as G^1..G^m in the paper.
//!
//! The six trainings run in parallel, longest first (so the 7-layer knee does not start last),
//! each one sequential and seeded on its own: the results do not depend on the thread count.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use grp_core::{EpisodeMetrics, FitReport, Grp, GrpConfig, GrpError, LayerValues, ValidConfig};
use serde::{Deserialize, Serialize};
use swingleg_sim::{FEATURE_NAMES_ASCII, Swing, sample_initial_conditions};

use crate::config::{ConfigError, RunConfig, ValidRun};
use crate::jobs::{
    ControllerSummary, Demonstrations, EvalReport, Evaluation, JobError, Joint, all_touchdown,
    evaluate, learner_seed, train_joint,
};
use crate::model_file::ModelPair;
use crate::output::{OutputError, write_atomic};
use crate::plot::{LineFigure, Panel, PlotError, Series, grouped_bars, heatmap, line_figure};

/// The `format` tag of `results.json`.
pub const RESULTS_FORMAT: &str = "grp-reproduce-results";
/// The version of the `results.json` layout this build writes.
pub const RESULTS_FORMAT_VERSION: u32 = 1;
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
            && (extra_test_seed == sc.test_seed || extra_test_seed == sc.train_seed)
        {
            return Err(ReproduceError::Options(format!(
                "--extra-test-seed {extra_test_seed} is the scenario's training or test seed; \
                 choose another one so that the extra swings are new"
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
        Ok(Plan {
            run,
            experiments,
            extra_test_swings,
            extra_test_seed,
        })
    }

    /// The index of a configuration in [`Plan::experiments`].
    pub fn index(&self, joint: Joint, layers: usize) -> Option<usize> {
        self.experiments
            .iter()
            .position(|e| e.joint == joint && e.config.config().layers == layers)
    }
}

/// Trains every configuration of the plan in parallel (longest first, one sequential learner
/// per task) and returns the outcomes in plan order. `observer(i, metrics)` is called after
/// each episode of configuration `i`, and may stop it. Each outcome comes with the wall time
/// its training took, in seconds (for the summary; never part of the results).
pub fn train_all(
    plan: &Plan,
    demos: &Demonstrations,
    observer: &(dyn Fn(usize, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Vec<(Result<grp_core::TrainOutcome, JobError>, f64)> {
    let n = plan.experiments.len();
    let mut order: Vec<usize> = (0..n).collect();
    // Cost per sample grows with the layer count; a stable sort keeps ties in plan order.
    order.sort_by_key(|&i| std::cmp::Reverse(plan.experiments[i].config.config().layers));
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
                    let e = &plan.experiments[i];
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

/// The paper's numbers (SPEC §6).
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
    /// Test swings (target controller) along which responsibilities are computed.
    pub test_swings: usize,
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
    /// The scenario's test swings.
    pub test: ClosedLoopSet,
    /// Extra test swings from another seed (absent when `--extra-test-swings 0`).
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

/// One model's per-layer values along a recorded swing (open loop: the swing's own features);
/// the single-model counterpart of [`crate::logs::policy_along`].
pub fn values_along(model: &Grp, swing: &Swing) -> Result<Vec<LayerValues>, GrpError> {
    let mut v = LayerValues::for_model(model);
    swing
        .features
        .iter()
        .map(|x| {
            model.forward(x, &mut v)?;
            Ok(v.clone())
        })
        .collect()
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
    let mut steps = vec![0; m];
    for &k in argmax {
        steps[k] += 1;
    }
    steps
}

/// The smallest number of steps that last at least `ms` milliseconds.
pub fn min_steps(ms: f64, dt_s: f64) -> usize {
    ((ms * 1e-3 / dt_s) - 1e-9).ceil().max(1.0) as usize
}

/// Active layers (1-based) of one swing: arg-max for at least `min_steps` steps.
pub fn active_layers(argmax: &[usize], m: usize, min_steps: usize) -> Vec<usize> {
    argmax_steps(argmax, m)
        .iter()
        .enumerate()
        .filter(|&(_, &s)| s >= min_steps)
        .map(|(k, _)| k + 1)
        .collect()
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
/// which case the whole study stops with [`JobError::Interrupted`].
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
        return Err(JobError::Interrupted.into());
    }
    let test = Demonstrations::generate(sc, &sc.test_set())?;
    let mut study = analyse(plan, &demos, test.swings, outcomes)?;
    study.train_seconds = train_seconds;
    Ok(study)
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
        test_swings: test_swings.len(),
        dt_s: sc.dt_s(),
        target_rms_nm: PerJoint {
            hip: rms(&seqs.hip),
            knee: rms(&seqs.knee),
        },
        figure_swing,
    };
    let min_active = min_steps(criteria.active_min_ms, sc.dt_s());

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
    let (closed_loop, evaluation) = match &pair {
        None => (None, None),
        Some(pair) => {
            let test_ics = sc.test_set();
            let evaluation = evaluate(sc, &pair.hip, &pair.knee, &test_ics)?;
            let extra = if plan.extra_test_swings > 0 {
                let ics =
                    sample_initial_conditions(sc, plan.extra_test_swings, plan.extra_test_seed);
                let ev = evaluate(sc, &pair.hip, &pair.knee, &ics)?;
                Some(ClosedLoopSet {
                    seed: plan.extra_test_seed,
                    swings: ics.len(),
                    report: ev.report,
                })
            } else {
                None
            };
            let cl = ClosedLoop {
                hip: experiment_name(Joint::Hip, CLOSED_LOOP_LAYERS.0),
                knee: experiment_name(Joint::Knee, CLOSED_LOOP_LAYERS.1),
                model_hash: pair.content_hash(),
                test: ClosedLoopSet {
                    seed: sc.config().test_seed,
                    swings: test_ics.len(),
                    report: evaluation.report.clone(),
                },
                extra,
            };
            (Some(cl), Some(evaluation))
        }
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
    format!(
        "{} active on test swing {} (layers {}); exactly {} active on {} of {} test swings",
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

fn closed_claims(r: &Results, set: &ClosedLoopSet, id: usize, label: &str) -> Vec<Claim> {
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
                "Closed loop, hip {} layer + knee {} layers, {label}: mean landing error {}°, max {}°, every swing lands",
                CLOSED_LOOP_LAYERS.0,
                CLOSED_LOOP_LAYERS.1,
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

/// The paper's claims (SPEC §6) beside our result, with verdicts under [`Results::criteria`].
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
    match &r.closed_loop {
        None => {
            for label in ["test swings", "extra test swings"] {
                push(format!("Closed loop, hip-1 + knee-3, {label}"), None);
            }
        }
        Some(cl) => {
            let first = out.len() + 1;
            out.extend(closed_claims(
                r,
                &cl.test,
                first,
                &format!("{} test swings", cl.test.swings),
            ));
            if let Some(extra) = &cl.extra {
                let first = out.len() + 1;
                out.extend(closed_claims(
                    r,
                    extra,
                    first,
                    &format!("{} extra test swings (seed {})", extra.swings, extra.seed),
                ));
            }
        }
    }
    out
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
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
    let _ = writeln!(s, "## Claims (SPEC §6)\n");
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

    let _ = writeln!(s, "\n## Closed loop\n");
    match &r.closed_loop {
        None => {
            let _ = writeln!(s, "Not run: hip-1 or knee-3 failed to train.");
        }
        Some(cl) => {
            let _ = writeln!(
                s,
                "{} + {}, model `models/closed_loop.json` (hash `{}`): τ = Σ_k G^k π^k of each model drives its joint.\n",
                cl.hip, cl.knee, cl.model_hash
            );
            let _ = writeln!(
                s,
                "| test set | seed | swings | target mean (°) | target max (°) | learned mean (°) | learned max (°) | learned touchdowns | timeouts | diverged |"
            );
            let _ = writeln!(
                s,
                "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
            );
            let mut row = |name: &str, set: &ClosedLoopSet| {
                let (t, l) = (&set.report.target, &set.report.learned);
                let _ = writeln!(
                    s,
                    "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    set.seed,
                    set.swings,
                    f2o(t.mean_deg),
                    f2o(t.max_deg),
                    f2o(l.mean_deg),
                    f2o(l.max_deg),
                    l.touchdowns,
                    l.timeouts,
                    l.diverged
                );
            };
            row("test", &cl.test);
            if let Some(extra) = &cl.extra {
                row("extra", extra);
            }
        }
    }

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

/// Draws the four figures into `dir` (each as SVG and PNG) and returns the files written.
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
