//! What a reproduction finds, as `results.json` holds it: the criteria, the paper's numbers, and
//! per configuration the fit, the active layers, the modularity and the closed-loop results.

use super::*;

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
