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

mod plan;
pub use plan::*;

mod results;
pub use results::*;

mod analysis;
pub use analysis::*;

mod format;
pub use format::*;

mod claims;
pub use claims::*;

mod report;
pub use report::*;

mod figures;
pub use figures::*;

#[cfg(test)]
mod tests;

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
