//! The jobs that join the simulator and the learner: demonstrations from the target
//! controller, training of the hip and knee models, closed-loop evaluation.
//!
//! Everything here is a pure function of its inputs and seeds; parallel parts (rayon) give
//! bit-identical results for any thread count because each swing and each model is computed
//! independently and collected in input order.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

use grp_core::{EpisodeMetrics, Grp, GrpError, Sequence, TrainOutcome, ValidConfig};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use swingleg_sim::{
    InitialCondition, Outcome, PhaseMachine, Scenario, SimError, Swing, TargetController,
    TargetTerms, kinematics, rollout, rollout_batch, target_terms,
};

use crate::config::{ValidRun, derive_seed};
use crate::model_file::ModelPair;
use crate::policy::{LearnedController, PolicyStep};

/// Which joint a model drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Joint {
    /// The hip.
    Hip,
    /// The knee.
    Knee,
}

impl Joint {
    /// `"hip"` or `"knee"`.
    pub fn name(self) -> &'static str {
        match self {
            Joint::Hip => "hip",
            Joint::Knee => "knee",
        }
    }
}

/// An error of a job, naming the stage it happened in.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// A simulation failed.
    #[error("{stage}: {source}")]
    Sim {
        /// What was being simulated.
        stage: String,
        /// The simulator's error.
        source: Box<SimError>,
    },
    /// A learner failed.
    #[error("training the {joint} model: {source}")]
    Learn {
        /// `hip` or `knee`.
        joint: &'static str,
        /// The learner's error.
        source: Box<GrpError>,
    },
    /// The run was interrupted before anything was finished.
    #[error("interrupted")]
    Interrupted,
}

/// The target controller's swings from a set of initial conditions: the training data.
#[derive(Clone, Debug)]
pub struct Demonstrations {
    /// The swings, in the order of the initial conditions.
    pub swings: Vec<Swing>,
}

impl Demonstrations {
    /// Runs the target controller from each initial condition (in parallel).
    pub fn generate(sc: &Scenario, ics: &[InitialCondition]) -> Result<Self, JobError> {
        let swings = rollout_batch(sc, ics, |_| TargetController::new(sc))
            .into_iter()
            .enumerate()
            .map(|(i, r)| {
                r.map_err(|source| JobError::Sim {
                    stage: format!("demonstration swing {i}"),
                    source: Box::new(source),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Demonstrations { swings })
    }

    /// The (features, brain torque) sequences of one joint, one per swing.
    pub fn sequences(&self, joint: Joint) -> Vec<Sequence> {
        self.swings
            .iter()
            .map(|s| Sequence {
                inputs: s.features.iter().flatten().copied().collect(),
                targets: s
                    .torques
                    .iter()
                    .map(|t| match joint {
                        Joint::Hip => t.hip_nm,
                        Joint::Knee => t.knee_nm,
                    })
                    .collect(),
            })
            .collect()
    }
}

/// The seed of a joint's learner, derived from the run's master seed.
pub fn learner_seed(master: u64, joint: Joint) -> u64 {
    derive_seed(master, joint.name())
}

/// Both learners' results.
#[derive(Clone, Debug)]
pub struct TrainedPair {
    /// The models, with the scenario they were trained in.
    pub models: ModelPair,
    /// Per-episode metrics of the hip learner.
    pub hip_history: Vec<EpisodeMetrics>,
    /// Per-episode metrics of the knee learner.
    pub knee_history: Vec<EpisodeMetrics>,
    /// True when an observer asked to stop before the configured episode count.
    pub stopped_early: bool,
}

impl TrainedPair {
    /// The training report: the per-episode metrics and the models' fit on the
    /// demonstrations ([`grp_core::fit_report`]). `interrupted` is recorded as given (the CLI
    /// also counts a Ctrl-C after the last episode).
    pub fn report(
        &self,
        demos: &Demonstrations,
        interrupted: bool,
    ) -> Result<TrainReport, GrpError> {
        let joint = |j: Joint, model: &Grp, episodes: &[EpisodeMetrics]| {
            Ok(JointReport {
                episodes: episodes.to_vec(),
                fit: grp_core::fit_report(model, &demos.sequences(j))?,
            })
        };
        Ok(TrainReport {
            interrupted,
            model_hash: self.models.content_hash(),
            hip: joint(Joint::Hip, &self.models.hip, &self.hip_history)?,
            knee: joint(Joint::Knee, &self.models.knee, &self.knee_history)?,
        })
    }
}

/// `train.json`, written by `grp train` and returned by the Python `train`.
#[derive(Clone, Debug, Serialize)]
pub struct TrainReport {
    /// Training stopped before the configured episode count.
    pub interrupted: bool,
    /// [`ModelPair::content_hash`] of the trained models.
    pub model_hash: String,
    /// The hip learner.
    pub hip: JointReport,
    /// The knee learner.
    pub knee: JointReport,
}

/// One learner's part of a [`TrainReport`].
#[derive(Clone, Debug, Serialize)]
pub struct JointReport {
    /// Metrics of every episode, in order.
    pub episodes: Vec<EpisodeMetrics>,
    /// The trained model's fit over the training swings.
    pub fit: grp_core::FitReport,
}

/// Trains one joint's model on the demonstrations.
pub fn train_joint(
    cfg: &ValidConfig,
    demos: &Demonstrations,
    joint: Joint,
    seed: u64,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Result<TrainOutcome, JobError> {
    let data = demos.sequences(joint);
    grp_core::train(cfg, &data, seed, &mut |m| observer(joint, m)).map_err(|source| {
        JobError::Learn {
            joint: joint.name(),
            source: Box::new(source),
        }
    })
}

/// Trains the hip and the knee model of a run in parallel. When one learner fails, the other
/// stops at the end of its current episode (its result would be thrown away with the error).
pub fn train_pair(
    run: &ValidRun,
    demos: &Demonstrations,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Result<TrainedPair, JobError> {
    let seed = run.config.seed;
    let failed = AtomicBool::new(false);
    let stop_on_failure = |joint: Joint, m: &EpisodeMetrics| {
        if failed.load(Ordering::SeqCst) {
            ControlFlow::Break(())
        } else {
            observer(joint, m)
        }
    };
    let one = |cfg, joint| {
        let r = train_joint(
            cfg,
            demos,
            joint,
            learner_seed(seed, joint),
            &stop_on_failure,
        );
        if r.is_err() {
            failed.store(true, Ordering::SeqCst);
        }
        r
    };
    let (hip, knee) = rayon::join(|| one(&run.hip, Joint::Hip), || one(&run.knee, Joint::Knee));
    let (hip, knee) = (hip?, knee?);
    Ok(TrainedPair {
        stopped_early: hip.stopped_early || knee.stopped_early,
        models: ModelPair {
            scenario: run.config.scenario.clone(),
            hip: hip.model,
            knee: knee.model,
        },
        hip_history: hip.history,
        knee_history: knee.history,
    })
}

/// The target controller's torques and terms along a given trajectory: what the brain would
/// command in each recorded state, with its own latched phase machine. Applied to a target
/// swing this reproduces the torques that drove it; applied to a learned swing it gives the
/// reference the learned controller is compared with.
pub fn reference_terms(sc: &Scenario, swing: &Swing) -> Vec<TargetTerms> {
    let mut machine = PhaseMachine::new();
    let alpha_tgt = swing.initial.alpha_tgt_rad;
    swing
        .states
        .iter()
        .map(|s| {
            let kin = kinematics(sc.plant(), s);
            let phase = machine.update(sc.gains(), alpha_tgt, &kin, sc.full_length_m());
            target_terms(sc.gains(), phase, alpha_tgt, s, &kin, sc.full_length_m())
        })
        .collect()
}

/// One swing's outcome, as written to `eval.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SwingResult {
    /// How the swing ended.
    pub outcome: Outcome,
    /// Leg angle at touchdown, degrees (absent without touchdown).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub alpha_end_deg: Option<f64>,
    /// Landing error |α_end − α_tgt|, degrees (absent without touchdown).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub error_deg: Option<f64>,
}

impl SwingResult {
    /// The result of a simulated swing.
    pub fn of(swing: &Swing) -> Self {
        SwingResult {
            outcome: swing.outcome,
            alpha_end_deg: swing.alpha_end_rad.map(f64::to_degrees),
            error_deg: swing.error_deg(),
        }
    }
}

/// One evaluation swing in `eval.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSwingResult {
    /// Target leg angle, degrees.
    pub alpha_tgt_deg: f64,
    /// Initial hip velocity Φ̇_h0, rad/s.
    pub hip_velocity: f64,
    /// Initial knee velocity Φ̇_k0, rad/s.
    pub knee_velocity: f64,
    /// The target controller's swing.
    pub target: SwingResult,
    /// The learned controller's swing.
    pub learned: SwingResult,
}

/// Landing statistics of one controller over a set of swings (`eval.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    /// Mean landing error over the touchdowns, degrees (null when there is none).
    pub mean_deg: Option<f64>,
    /// Max landing error over the touchdowns, degrees (null when there is none).
    pub max_deg: Option<f64>,
    /// Swings that ended in touchdown.
    pub touchdowns: usize,
    /// Swings that reached t_max without touchdown.
    pub timeouts: usize,
    /// Swings whose state stopped being finite.
    pub diverged: usize,
}

impl ControllerSummary {
    /// Mean and max over the touchdowns; other outcomes are counted, never averaged in.
    pub fn of<'a>(results: impl IntoIterator<Item = &'a SwingResult>) -> Self {
        let mut out = ControllerSummary {
            mean_deg: None,
            max_deg: None,
            touchdowns: 0,
            timeouts: 0,
            diverged: 0,
        };
        let mut sum = 0.0;
        for r in results {
            match (r.outcome, r.error_deg) {
                (Outcome::Touchdown, Some(e)) => {
                    out.touchdowns += 1;
                    sum += e;
                    out.max_deg = Some(out.max_deg.map_or(e, |m: f64| m.max(e)));
                }
                (Outcome::Timeout, _) => out.timeouts += 1,
                _ => out.diverged += 1,
            }
        }
        if out.touchdowns > 0 {
            out.mean_deg = Some(sum / out.touchdowns as f64);
        }
        out
    }
}

/// The content of `eval.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// The target controller over the swings.
    pub target: ControllerSummary,
    /// The learned controller over the same initial conditions.
    pub learned: ControllerSummary,
    /// Per swing, in order.
    pub swings: Vec<EvalSwingResult>,
}

/// One evaluation swing with everything needed for logs and figures.
#[derive(Clone, Debug)]
pub struct EvalSwing {
    /// The target controller's swing.
    pub target: Swing,
    /// The learned controller's swing from the same initial condition.
    pub learned: Swing,
    /// The learned models' per-layer values at each step of the learned swing.
    pub policy: Vec<PolicyStep>,
}

/// A closed-loop evaluation.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// Per swing, in the order of the initial conditions.
    pub swings: Vec<EvalSwing>,
    /// The summary written to `eval.json`.
    pub report: EvalReport,
}

/// Runs the target and the learned controller from each initial condition (in parallel).
pub fn evaluate(
    sc: &Scenario,
    hip: &Grp,
    knee: &Grp,
    ics: &[InitialCondition],
) -> Result<Evaluation, JobError> {
    let swings = ics
        .par_iter()
        .enumerate()
        .map(|(i, ic)| {
            let sim_err = |who: &'static str| {
                move |source| JobError::Sim {
                    stage: format!("evaluation swing {i} ({who} controller)"),
                    source: Box::new(source),
                }
            };
            let target =
                rollout(sc, ic, &mut TargetController::new(sc)).map_err(sim_err("target"))?;
            let mut ctrl = LearnedController::recording(hip, knee);
            let learned = rollout(sc, ic, &mut ctrl).map_err(sim_err("learned"))?;
            Ok(EvalSwing {
                target,
                learned,
                policy: ctrl.take_record(),
            })
        })
        .collect::<Result<Vec<_>, JobError>>()?;
    let results: Vec<EvalSwingResult> = swings
        .iter()
        .map(|s| EvalSwingResult {
            alpha_tgt_deg: s.target.initial.alpha_tgt_rad.to_degrees(),
            hip_velocity: s.target.initial.hip_velocity_rad_s,
            knee_velocity: s.target.initial.knee_velocity_rad_s,
            target: SwingResult::of(&s.target),
            learned: SwingResult::of(&s.learned),
        })
        .collect();
    let report = EvalReport {
        target: ControllerSummary::of(results.iter().map(|r| &r.target)),
        learned: ControllerSummary::of(results.iter().map(|r| &r.learned)),
        swings: results,
    };
    Ok(Evaluation { swings, report })
}

/// Whether every swing of a summary ended in touchdown.
pub fn all_touchdown(s: &ControllerSummary) -> bool {
    s.timeouts == 0 && s.diverged == 0
}
