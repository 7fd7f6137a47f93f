//! The jobs that join the simulator and the learner: demonstrations from the target
//! controller, training of the hip and knee models, closed-loop evaluation.
//!
//! ## Imitation and fit (`eval.json`)
//! Beside the landing error |α_end − α_tgt| of each controller, an evaluation measures how
//! closely the learned controller imitates the target controller it was trained on:
//! - the **imitation gap** of a swing, `gap = |α_end(learned) − α_end(target)|` in degrees,
//!   from the same initial condition (null unless both swings ended in touchdown);
//!   [`Imitation`] holds its mean and max over the swings where both touched down;
//! - the **fit** ([`TorqueFit`]): the open-loop torque RMSE of the models along the target
//!   controller's swings, `sqrt(Σ_swings Σ_t (τ_model(x_t) − τ_target,t)² / N)` pooled over
//!   all N steps, per joint, in N·m. The models read the recorded features of each target
//!   swing in time order from its start ([`values_along`]), so a model with temporal state
//!   sees the same history as in closed loop.
//!
//! Everything here is a pure function of its inputs and seeds; parallel parts (rayon) give
//! bit-identical results for any thread count because each swing and each model is computed
//! independently and collected in input order.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

use grp_core::{EpisodeMetrics, Grp, GrpError, LayerValues, Sequence, TrainOutcome, ValidConfig};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use swingleg_sim::{
    InitialCondition, Outcome, PhaseMachine, Scenario, SimError, Swing, TargetController,
    TargetTerms, Torque, kinematics, rollout, rollout_batch, target_terms,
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
    /// A model failed while it was evaluated along a recorded swing (open loop).
    #[error("{stage}: {source}")]
    Model {
        /// Which model along which swing.
        stage: String,
        /// The model's error.
        source: Box<GrpError>,
    },
    /// The target controller's demonstrations failed: some diverged, or none touched down.
    /// Training on them would give a model of nothing (issue 14: a scenario whose every
    /// demonstration diverged still wrote a model and exited 0).
    #[error(
        "the target controller's demonstrations failed: {diverged} of {total} swings diverged \
         and {timeouts} timed out without touchdown (first failed: swing {first}); no model can \
         be learned from them: check the scenario's plant and gains (the defaults work)"
    )]
    Demonstrations {
        /// Swings in the set.
        total: usize,
        /// Swings whose state stopped being finite.
        diverged: usize,
        /// Swings that reached `t_max_s` without touchdown.
        timeouts: usize,
        /// Index of the first failed swing.
        first: usize,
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
    /// Runs the target controller from each initial condition (in parallel). A set where any
    /// swing diverged, or none touched down, is an error ([`JobError::Demonstrations`]):
    /// nothing can be learned from it.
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
        let count = |o: Outcome| swings.iter().filter(|s| s.outcome == o).count();
        let (diverged, timeouts) = (count(Outcome::Diverged), count(Outcome::Timeout));
        if diverged > 0 || (!swings.is_empty() && timeouts == swings.len()) {
            return Err(JobError::Demonstrations {
                total: swings.len(),
                diverged,
                timeouts,
                first: swings
                    .iter()
                    .position(|s| s.outcome != Outcome::Touchdown)
                    .unwrap_or(0),
            });
        }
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

/// One model's per-layer values along a recorded swing (open loop: the swing's own features).
///
/// This is the one place where a model is evaluated step by step along a recorded swing: a
/// fresh [`LayerValues`] per swing, the swing's rows in time order from its start, so that a
/// model whose values depend on the swing's history sees the same history as in closed loop.
/// Call it once per swing; never share its state between swings.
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

/// The torques a hip and a knee model command along a recorded swing (open loop, through
/// [`values_along`]).
pub fn torques_along(hip: &Grp, knee: &Grp, swing: &Swing) -> Result<Vec<Torque>, JobError> {
    let err = |joint: &str| {
        let joint = joint.to_string();
        move |source| JobError::Model {
            stage: format!("{joint} model along a target swing"),
            source: Box::new(source),
        }
    };
    let h = values_along(hip, swing).map_err(err("hip"))?;
    let k = values_along(knee, swing).map_err(err("knee"))?;
    Ok(h.iter()
        .zip(&k)
        .map(|(h, k)| Torque {
            hip_nm: h.total,
            knee_nm: k.total,
        })
        .collect())
}

/// How closely the learned controller's landings follow the target controller's
/// (`eval.json` → `imitation`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Imitation {
    /// Mean of `gap_deg` over the swings where both controllers touched down, degrees (null
    /// when there is none).
    pub mean_gap_deg: Option<f64>,
    /// Max of `gap_deg` over those swings, degrees (null when there is none).
    pub max_gap_deg: Option<f64>,
    /// Swings where both controllers touched down.
    pub swings: usize,
}

impl Imitation {
    /// Mean and max of the gaps that exist.
    pub fn of(gaps: impl IntoIterator<Item = Option<f64>>) -> Self {
        let (mut sum, mut max, mut n) = (0.0, None::<f64>, 0usize);
        for g in gaps.into_iter().flatten() {
            sum += g;
            n += 1;
            max = Some(max.map_or(g, |m| m.max(g)));
        }
        Imitation {
            mean_gap_deg: (n > 0).then(|| sum / n as f64),
            max_gap_deg: max,
            swings: n,
        }
    }
}

/// The imitation gap |α_end(learned) − α_end(target)| of one swing, degrees; `None` unless
/// both touched down.
pub fn gap_deg(target: &SwingResult, learned: &SwingResult) -> Option<f64> {
    match (
        target.outcome,
        target.alpha_end_deg,
        learned.outcome,
        learned.alpha_end_deg,
    ) {
        (Outcome::Touchdown, Some(t), Outcome::Touchdown, Some(l)) => Some((l - t).abs()),
        _ => None,
    }
}

/// Open-loop torque RMSE of a controller along the target controller's swings, N·m
/// (`eval.json` → `fit`; see the module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TorqueFit {
    /// Hip torque RMSE, N·m.
    pub hip_rmse_nm: f64,
    /// Knee torque RMSE, N·m.
    pub knee_rmse_nm: f64,
}

impl TorqueFit {
    /// The RMSE of each prediction against its target swing's torques, pooled over all
    /// steps. Each prediction must have one torque per step of its swing.
    pub fn of<'a>(pairs: impl IntoIterator<Item = (&'a Swing, &'a [Torque])>) -> Self {
        let mut acc = TorqueFitSums::default();
        for (s, p) in pairs {
            acc.add(s, p);
        }
        acc.fit()
    }
}

/// The running sums of a [`TorqueFit`], added to swing by swing in order, so that a streamed
/// evaluation gives bit for bit the fit of [`TorqueFit::of`] over all its swings.
#[derive(Clone, Debug, Default)]
pub struct TorqueFitSums {
    hip: f64,
    knee: f64,
    n: usize,
}

impl TorqueFitSums {
    /// Adds one target swing and the prediction along it (one torque per step).
    pub fn add(&mut self, s: &Swing, p: &[Torque]) {
        assert_eq!(s.torques.len(), p.len(), "one torque per step");
        for (t, q) in s.torques.iter().zip(p) {
            self.hip += (q.hip_nm - t.hip_nm).powi(2);
            self.knee += (q.knee_nm - t.knee_nm).powi(2);
            self.n += 1;
        }
    }

    /// The RMSE of everything added so far.
    pub fn fit(&self) -> TorqueFit {
        let n = self.n;
        let rmse = |sq: f64| if n == 0 { 0.0 } else { (sq / n as f64).sqrt() };
        TorqueFit {
            hip_rmse_nm: rmse(self.hip),
            knee_rmse_nm: rmse(self.knee),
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
    /// Imitation gap |α_end(learned) − α_end(target)|, degrees (null unless both touched
    /// down).
    #[serde(default)]
    pub gap_deg: Option<f64>,
}

/// Landing statistics of one controller over a set of swings (`eval.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    /// Mean landing error over the touchdowns, degrees (null when there is none).
    pub mean_deg: Option<f64>,
    /// Max landing error over the touchdowns, degrees (null when there is none).
    pub max_deg: Option<f64>,
    /// Mean signed landing error α_end − α_tgt over the touchdowns, degrees (null when there
    /// is none). Negative: the leg lands before it has retracted back to α_tgt (short).
    #[serde(default)]
    pub signed_mean_deg: Option<f64>,
    /// Swings that ended in touchdown.
    pub touchdowns: usize,
    /// Swings that reached t_max without touchdown.
    pub timeouts: usize,
    /// Swings whose state stopped being finite.
    pub diverged: usize,
}

impl ControllerSummary {
    /// Mean and max over the touchdowns of (result, α_tgt in degrees) pairs; other outcomes
    /// are counted, never averaged in.
    pub fn of<'a>(results: impl IntoIterator<Item = (&'a SwingResult, f64)>) -> Self {
        let mut out = ControllerSummary {
            mean_deg: None,
            max_deg: None,
            signed_mean_deg: None,
            touchdowns: 0,
            timeouts: 0,
            diverged: 0,
        };
        let (mut sum, mut signed) = (0.0, 0.0);
        for (r, alpha_tgt_deg) in results {
            match (r.outcome, r.error_deg) {
                (Outcome::Touchdown, Some(e)) => {
                    out.touchdowns += 1;
                    sum += e;
                    signed += r.alpha_end_deg.map_or(0.0, |a| a - alpha_tgt_deg);
                    out.max_deg = Some(out.max_deg.map_or(e, |m: f64| m.max(e)));
                }
                (Outcome::Timeout, _) => out.timeouts += 1,
                _ => out.diverged += 1,
            }
        }
        if out.touchdowns > 0 {
            out.mean_deg = Some(sum / out.touchdowns as f64);
            out.signed_mean_deg = Some(signed / out.touchdowns as f64);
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
    /// The imitation gaps summarised.
    pub imitation: Imitation,
    /// The learned models' open-loop torque fit along the target controller's swings.
    pub fit: TorqueFit,
    /// Per swing, in order.
    pub swings: Vec<EvalSwingResult>,
}

impl EvalReport {
    /// The report of a set of (target, learned) swing pairs from the same initial conditions,
    /// with `fit` computed along the target swings.
    pub fn of<'a>(pairs: impl IntoIterator<Item = (&'a Swing, &'a Swing)>, fit: TorqueFit) -> Self {
        let results = pairs
            .into_iter()
            .map(|(t, l)| EvalSwingResult::of(t, l))
            .collect();
        Self::of_results(results, fit)
    }

    /// The report of per-swing results (in order) and a fit.
    pub fn of_results(results: Vec<EvalSwingResult>, fit: TorqueFit) -> Self {
        EvalReport {
            target: ControllerSummary::of(results.iter().map(|r| (&r.target, r.alpha_tgt_deg))),
            learned: ControllerSummary::of(results.iter().map(|r| (&r.learned, r.alpha_tgt_deg))),
            imitation: Imitation::of(results.iter().map(|r| r.gap_deg)),
            fit,
            swings: results,
        }
    }
}

impl EvalSwingResult {
    /// The result of a (target, learned) swing pair from the same initial condition.
    pub fn of(t: &Swing, l: &Swing) -> Self {
        let (target, learned) = (SwingResult::of(t), SwingResult::of(l));
        EvalSwingResult {
            alpha_tgt_deg: t.initial.alpha_tgt_rad.to_degrees(),
            hip_velocity: t.initial.hip_velocity_rad_s,
            knee_velocity: t.initial.knee_velocity_rad_s,
            gap_deg: gap_deg(&target, &learned),
            target,
            learned,
        }
    }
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

/// Runs the target and the learned controller from each initial condition (in parallel), and
/// the models along the target's swings for the fit.
pub fn evaluate(
    sc: &Scenario,
    hip: &Grp,
    knee: &Grp,
    ics: &[InitialCondition],
) -> Result<Evaluation, JobError> {
    let runs = run_pairs(
        0,
        sc,
        ics,
        || LearnedController::recording(hip, knee),
        |s| torques_along(hip, knee, s),
    )?;
    let report = report_of(&runs);
    let swings = runs
        .into_iter()
        .map(|(target, learned, mut ctrl, _)| EvalSwing {
            target,
            learned,
            policy: ctrl.take_record(),
        })
        .collect();
    Ok(Evaluation { swings, report })
}

/// Swings per chunk of [`evaluate_streaming`]: each chunk is simulated in parallel, then handed
/// on in order and dropped, so at most this many [`EvalSwing`]s (about 0.5 MB each with their
/// per-layer record) and their prepared outputs are held at once, whatever the swing count.
pub const EVAL_CHUNK: usize = 64;

/// An error of [`evaluate_streaming`]: of the evaluation, or of its consumer.
#[derive(Debug, thiserror::Error)]
pub enum StreamError<E> {
    /// The evaluation failed.
    #[error(transparent)]
    Job(#[from] JobError),
    /// The consumer failed (e.g. writing the log).
    #[error(transparent)]
    Sink(E),
}

/// [`evaluate`] in bounded memory: the initial conditions are taken [`EVAL_CHUNK`] at a time;
/// each chunk is simulated in parallel and `prepare(index, swing)` runs on each of its swings
/// in parallel too (e.g. to encode log messages), then `consume(index, swing, prepared)` is
/// called in input order, and the chunk is dropped. Only the per-swing summaries are kept.
/// Without `record`, the learned controller keeps no per-step record (`EvalSwing::policy` is
/// empty). The report is bit-identical to [`evaluate`]'s for any thread count and chunk size:
/// every swing is computed independently and all sums are taken in input order.
pub fn evaluate_streaming<P, E>(
    sc: &Scenario,
    hip: &Grp,
    knee: &Grp,
    ics: &[InitialCondition],
    record: bool,
    prepare: impl Fn(usize, &EvalSwing) -> Result<P, E> + Sync,
    mut consume: impl FnMut(usize, EvalSwing, P) -> Result<(), E>,
) -> Result<EvalReport, StreamError<E>>
where
    P: Send,
    E: Send,
{
    let mut results = Vec::with_capacity(ics.len());
    let mut fit = TorqueFitSums::default();
    let make = || {
        if record {
            LearnedController::recording(hip, knee)
        } else {
            LearnedController::new(hip, knee)
        }
    };
    for (c, chunk) in ics.chunks(EVAL_CHUNK).enumerate() {
        let base = c * EVAL_CHUNK;
        let runs = run_pairs(base, sc, chunk, make, |s| torques_along(hip, knee, s))?;
        let prepared: Vec<(EvalSwing, Vec<Torque>, Result<P, E>)> = runs
            .into_par_iter()
            .enumerate()
            .map(|(i, (target, learned, mut ctrl, torques))| {
                let swing = EvalSwing {
                    target,
                    learned,
                    policy: ctrl.take_record(),
                };
                let p = prepare(base + i, &swing);
                (swing, torques, p)
            })
            .collect();
        for (i, (swing, torques, p)) in prepared.into_iter().enumerate() {
            fit.add(&swing.target, &torques);
            results.push(EvalSwingResult::of(&swing.target, &swing.learned));
            let p = p.map_err(StreamError::Sink)?;
            consume(base + i, swing, p).map_err(StreamError::Sink)?;
        }
    }
    Ok(EvalReport::of_results(results, fit.fit()))
}

/// The closed-loop evaluation of any controller against the target controller: from each
/// initial condition (in parallel), the target's swing, `open_loop(target swing)` (the
/// controller's torques along it, for the fit; evaluate a model with temporal state through
/// [`values_along`]) and the swing of a fresh `make()` controller. Returns the swing pairs
/// (target, learned) and the report.
pub fn evaluate_with<C, F, G>(
    sc: &Scenario,
    ics: &[InitialCondition],
    make: F,
    open_loop: G,
) -> Result<(Vec<(Swing, Swing)>, EvalReport), JobError>
where
    C: swingleg_sim::Controller + Send,
    F: Fn() -> C + Sync,
    G: Fn(&Swing) -> Result<Vec<Torque>, JobError> + Sync,
{
    let runs = run_pairs(0, sc, ics, make, open_loop)?;
    let report = report_of(&runs);
    Ok((runs.into_iter().map(|(t, l, ..)| (t, l)).collect(), report))
}

/// One run of [`evaluate_with`]: the target's swing, the controller's swing, the controller
/// after it, and the controller's open-loop torques along the target's swing.
type PairRun<C> = (Swing, Swing, C, Vec<Torque>);

/// The work of [`evaluate`], [`evaluate_with`] and [`evaluate_streaming`], in input order;
/// `ics[0]` is swing `base` of the evaluation (for messages).
fn run_pairs<C, F, G>(
    base: usize,
    sc: &Scenario,
    ics: &[InitialCondition],
    make: F,
    open_loop: G,
) -> Result<Vec<PairRun<C>>, JobError>
where
    C: swingleg_sim::Controller + Send,
    F: Fn() -> C + Sync,
    G: Fn(&Swing) -> Result<Vec<Torque>, JobError> + Sync,
{
    ics.par_iter()
        .enumerate()
        .map(|(i, ic)| {
            let i = base + i;
            let sim_err = |who: &'static str| {
                move |source| JobError::Sim {
                    stage: format!("evaluation swing {i} ({who} controller)"),
                    source: Box::new(source),
                }
            };
            let target =
                rollout(sc, ic, &mut TargetController::new(sc)).map_err(sim_err("target"))?;
            let torques = open_loop(&target).map_err(|e| match e {
                JobError::Model { stage, source } => JobError::Model {
                    stage: format!("evaluation swing {i}: {stage}"),
                    source,
                },
                e => e,
            })?;
            let mut ctrl = make();
            let learned = rollout(sc, ic, &mut ctrl).map_err(sim_err("learned"))?;
            Ok((target, learned, ctrl, torques))
        })
        .collect()
}

/// The report of a set of runs: landing, imitation and the open-loop fit.
fn report_of<C>(runs: &[PairRun<C>]) -> EvalReport {
    let fit = TorqueFit::of(runs.iter().map(|(t, _, _, p)| (t, p.as_slice())));
    EvalReport::of(runs.iter().map(|(t, l, ..)| (t, l)), fit)
}

/// Whether every swing of a summary ended in touchdown.
pub fn all_touchdown(s: &ControllerSummary) -> bool {
    s.timeouts == 0 && s.diverged == 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RunConfig;
    use swingleg_sim::sample_initial_conditions;

    /// A quickly trained pair (few swings, few episodes): good enough to land some swings and
    /// miss others, which is what the bookkeeping below must handle.
    fn small_pair() -> (Scenario, ModelPair) {
        let mut cfg = RunConfig::default();
        cfg.scenario.train_swings = 10;
        cfg.hip.episodes = 30;
        cfg.knee.episodes = 30;
        let run = cfg.validate().unwrap();
        let demos = Demonstrations::generate(&run.scenario, &run.scenario.training_set()).unwrap();
        let trained = train_pair(&run, &demos, &|_, _| ControlFlow::Continue(())).unwrap();
        (run.scenario, trained.models)
    }

    #[test]
    fn gap_and_fit_match_separately_simulated_target_swings() {
        let (sc, pair) = small_pair();
        let ics = sample_initial_conditions(&sc, 6, 99);
        let ev = evaluate(&sc, &pair.hip, &pair.knee, &ics).unwrap();
        let r = &ev.report;
        let (mut gaps, mut sq, mut n) = (Vec::new(), [0.0f64; 2], 0usize);
        for (i, ic) in ics.iter().enumerate() {
            // The target's swing simulated on its own, the learned one likewise.
            let target = rollout(&sc, ic, &mut TargetController::new(&sc)).unwrap();
            let learned = rollout(&sc, ic, &mut LearnedController::new(&pair.hip, &pair.knee));
            let learned = learned.unwrap();
            let want = match (target.alpha_end_rad, learned.alpha_end_rad) {
                (Some(t), Some(l)) => Some((l - t).abs().to_degrees()),
                _ => None,
            };
            let got = r.swings[i].gap_deg;
            match (want, got) {
                (Some(w), Some(g)) => assert!((w - g).abs() < 1e-9, "swing {i}: {w} vs {g}"),
                (None, None) => {}
                _ => panic!("swing {i}: gap {got:?}, expected {want:?}"),
            }
            gaps.extend(want);
            // The fit: each model fed the target swing's features from a fresh state.
            let (mut vh, mut vk) = (
                LayerValues::for_model(&pair.hip),
                LayerValues::for_model(&pair.knee),
            );
            for (x, t) in target.features.iter().zip(&target.torques) {
                pair.hip.forward(x, &mut vh).unwrap();
                pair.knee.forward(x, &mut vk).unwrap();
                sq[0] += (vh.total - t.hip_nm).powi(2);
                sq[1] += (vk.total - t.knee_nm).powi(2);
                n += 1;
            }
        }
        assert_eq!(r.imitation.swings, gaps.len());
        assert!(!gaps.is_empty(), "no swing with two touchdowns: {r:?}");
        let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
        let max = gaps.iter().copied().fold(f64::MIN, f64::max);
        assert!((r.imitation.mean_gap_deg.unwrap() - mean).abs() < 1e-9);
        assert!((r.imitation.max_gap_deg.unwrap() - max).abs() < 1e-9);
        let hip = (sq[0] / n as f64).sqrt();
        let knee = (sq[1] / n as f64).sqrt();
        assert!((r.fit.hip_rmse_nm - hip).abs() < 1e-9 * (1.0 + hip));
        assert!((r.fit.knee_rmse_nm - knee).abs() < 1e-9 * (1.0 + knee));
        assert!(r.fit.knee_rmse_nm > 0.0);
    }

    /// Streaming in chunks gives the report of the whole evaluation bit for bit, hands the
    /// swings on in order, and records the layers only when asked.
    #[test]
    fn a_streamed_evaluation_is_the_evaluation() {
        let (sc, pair) = small_pair();
        let n = EVAL_CHUNK + 7;
        let ics = sample_initial_conditions(&sc, n, 5);
        let whole = evaluate(&sc, &pair.hip, &pair.knee, &ics).unwrap();
        for record in [true, false] {
            let mut seen = Vec::new();
            let report = evaluate_streaming(
                &sc,
                &pair.hip,
                &pair.knee,
                &ics,
                record,
                |i, s| Ok::<_, ()>((i, s.policy.len())),
                |i, s, (j, steps)| {
                    assert_eq!(i, j);
                    assert_eq!(steps, if record { s.learned.len() } else { 0 });
                    assert_eq!(s.target, whole.swings[i].target);
                    assert_eq!(s.learned, whole.swings[i].learned);
                    seen.push(i);
                    Ok(())
                },
            )
            .unwrap();
            assert_eq!(seen, (0..n).collect::<Vec<_>>());
            assert_eq!(report, whole.report);
            assert_eq!(
                serde_json::to_string(&report).unwrap(),
                serde_json::to_string(&whole.report).unwrap()
            );
        }
        // A consumer's error stops the evaluation and is returned as such.
        let r = evaluate_streaming(
            &sc,
            &pair.hip,
            &pair.knee,
            &ics,
            false,
            |_, _| Ok(()),
            |i, _, ()| {
                if i == 3 { Err("disk full") } else { Ok(()) }
            },
        );
        assert!(matches!(r, Err(StreamError::Sink("disk full"))));
    }

    /// Issue 14: a scenario where the target controller cannot land is an error, not a
    /// training set.
    #[test]
    fn failed_demonstrations_are_an_error() {
        // 10 ms swings: the foot cannot reach the ground, every demonstration times out.
        let cfg = swingleg_sim::ScenarioConfig {
            t_max_s: 0.01,
            ..Default::default()
        };
        let sc = cfg.validate().unwrap();
        let ics = sample_initial_conditions(&sc, 4, 1);
        let e = Demonstrations::generate(&sc, &ics).unwrap_err();
        assert!(
            matches!(e, JobError::Demonstrations { total: 4, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("demonstrations failed"), "{e}");
        let sc = swingleg_sim::ScenarioConfig::default().validate().unwrap();
        assert!(Demonstrations::generate(&sc, &sample_initial_conditions(&sc, 4, 1)).is_ok());
    }

    #[test]
    fn the_gap_needs_two_touchdowns() {
        let td = |a: f64| SwingResult {
            outcome: Outcome::Touchdown,
            alpha_end_deg: Some(a),
            error_deg: Some(0.0),
        };
        let timeout = SwingResult {
            outcome: Outcome::Timeout,
            alpha_end_deg: None,
            error_deg: None,
        };
        assert_eq!(gap_deg(&td(60.0), &td(62.5)), Some(2.5));
        assert_eq!(gap_deg(&td(62.5), &td(60.0)), Some(2.5));
        assert_eq!(gap_deg(&td(60.0), &timeout), None);
        assert_eq!(gap_deg(&timeout, &td(60.0)), None);
        let im = Imitation::of([Some(1.0), None, Some(3.0)]);
        assert_eq!(
            im,
            Imitation {
                mean_gap_deg: Some(2.0),
                max_gap_deg: Some(3.0),
                swings: 2
            }
        );
        assert_eq!(Imitation::of([None]).mean_gap_deg, None);
    }
}
