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
    InitialCondition, Outcome, PhaseMachine, Scenario, SimError, Swing, SwingDisturbance,
    TargetController, TargetTerms, Torque, kinematics, rollout, rollout_batch, rollout_disturbed,
    target_terms,
};

use crate::config::{ValidRun, derive_seed};
use crate::model_file::ModelPair;
use crate::policy::{Guard, LearnedController, PolicyStep};

mod dagger;
mod eval;
mod stages;
mod switch_choice;
pub use dagger::*;
pub use eval::*;
pub use stages::*;
pub use switch_choice::*;
#[cfg(test)]
mod tests;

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
         be learned from them: {hint}"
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
        /// What to change: `t_max_s` when every swing ran out of time, else the plant and gains.
        hint: String,
    },
    /// The switch choice cannot run on this pair ([`choose_switches`]).
    #[error("choosing the switches by closed loop: {0}")]
    SwitchChoice(String),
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
                hint: if diverged == 0 {
                    format!(
                        "every swing reached t_max_s = {} s before its foot touched down; \
                         raise `scenario.t_max_s` (default {} s)",
                        sc.t_max_s(),
                        swingleg_sim::ScenarioConfig::default().t_max_s
                    )
                } else {
                    "check the scenario's plant and gains (the defaults work)".to_string()
                },
            });
        }
        Ok(Demonstrations { swings })
    }

    /// The demonstrations a run trains on: the target controller's swings from the training
    /// set, then (`[demonstrations] pushed_copies` = K > 0) K pushed copies of each, copy c
    /// under c / K of the configured push (see [`DemonstrationConfig`]), in the order copy 1 of
    /// every swing, copy 2 of every swing, …
    ///
    /// [`DemonstrationConfig`]: crate::config::DemonstrationConfig
    pub fn for_run(run: &ValidRun) -> Result<Self, JobError> {
        let sc = &run.scenario;
        let ics = sc.training_set();
        let mut demos = Self::generate(sc, &ics)?;
        let cfg = &run.config.demonstrations;
        let k = cfg.pushed_copies;
        if k == 0 {
            return Ok(demos);
        }
        let n = ics.len();
        let pushed: Vec<Result<Swing, JobError>> = (0..k * n)
            .into_par_iter()
            .map(|j| {
                let (c, i) = (j / n + 1, j % n);
                let f = c as f64 / k as f64;
                let dist = swingleg_sim::DisturbanceConfig {
                    push: swingleg_sim::PushConfig {
                        hip_nm: f * cfg.push.hip_nm,
                        knee_nm: f * cfg.push.knee_nm,
                        ..cfg.push.clone()
                    },
                    seed: cfg.seed,
                    ..Default::default()
                }
                .draw(sc, j, demos.swings[i].len());
                rollout_disturbed(sc, &ics[i], &mut TargetController::new(sc), &dist).map_err(
                    |source| JobError::Sim {
                        stage: format!("pushed demonstration {c} of swing {i}"),
                        source: Box::new(source),
                    },
                )
            })
            .collect();
        for sw in pushed {
            let sw = sw?;
            // A push the target controller does not recover from demonstrates nothing.
            if sw.outcome == Outcome::Touchdown {
                demos.swings.push(sw);
            }
        }
        Ok(demos)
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
    /// What the switch choice did (`[switch_choice]`; `None` when it is off or training
    /// stopped early).
    pub switch_choice: Option<SwitchChoiceReport>,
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
            switch_choice: self.switch_choice.clone(),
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
    /// What the switch choice did, when the run asked for it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch_choice: Option<SwitchChoiceReport>,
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
    train_joint_observed(cfg, demos, joint, seed, observer, &no_train_stages)
}

fn train_joint_observed(
    cfg: &ValidConfig,
    demos: &Demonstrations,
    joint: Joint,
    seed: u64,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
    stages: TrainStages<'_>,
) -> Result<TrainOutcome, JobError> {
    let data = demos.sequences(joint);
    let learner = |e: grp_core::StageEvent| {
        stages(TrainEvent {
            joint: Some(joint),
            stage: TrainStage::Learner(e.stage),
            step: e.step,
        })
    };
    grp_core::train_observed(cfg, &data, seed, &mut |m| observer(joint, m), &learner).map_err(
        |source| JobError::Learn {
            joint: joint.name(),
            source: Box::new(source),
        },
    )
}

/// Trains the hip and the knee model of a run in parallel: segmented together
/// ([`train_together`]) when the run says so ([`RunConfig::segmented_together`]), otherwise
/// each on its own, and then when one learner fails, the other stops at the end of its current
/// episode (its result would be thrown away with the error). Then, when the run asks for it
/// and training ran to its end, the switches are re-chosen by closed loop
/// ([`choose_switches`]; the observer is not called during it, so a stop asked for then takes
/// effect after it).
///
/// With `[demonstrations] dagger_rounds` = R > 0, the pair is then trained R times more, each
/// time from scratch on the demonstrations and the DAgger swings of the pairs before it
/// ([`dagger_swings`]); the observer sees every round's episodes.
///
/// [`RunConfig::segmented_together`]: crate::config::RunConfig::segmented_together
pub fn train_pair(
    run: &ValidRun,
    demos: &Demonstrations,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Result<TrainedPair, JobError> {
    train_pair_observed(run, demos, observer, &no_train_stages)
}

/// [`train_pair`] with the learners' merge, split and calibration and the switch choice
/// reported to `stages` ([`TrainEvent`]; the same models, bit for bit).
pub fn train_pair_observed(
    run: &ValidRun,
    demos: &Demonstrations,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
    stages: TrainStages<'_>,
) -> Result<TrainedPair, JobError> {
    let mut pair = train_pair_once(run, demos, observer, stages)?;
    let mut all = demos.clone();
    for _ in 0..run.config.demonstrations.dagger_rounds {
        if pair.stopped_early {
            break;
        }
        let extra = dagger_swings(&run.scenario, &pair.models, demos)?;
        all.swings.extend(extra);
        pair = train_pair_once(run, &all, observer, stages)?;
    }
    Ok(pair)
}

fn train_pair_once(
    run: &ValidRun,
    demos: &Demonstrations,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
    stages: TrainStages<'_>,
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
        let r = train_joint_observed(
            cfg,
            demos,
            joint,
            learner_seed(seed, joint),
            &stop_on_failure,
            stages,
        );
        if r.is_err() {
            failed.store(true, Ordering::SeqCst);
        }
        r
    };
    let (hip, knee) = if run.config.segmented_together() {
        let learners = [
            (&run.hip, Joint::Hip, learner_seed(seed, Joint::Hip)),
            (&run.knee, Joint::Knee, learner_seed(seed, Joint::Knee)),
        ];
        let [hip, knee] = train_together_observed(learners, demos, observer, stages)?;
        (hip, knee)
    } else {
        let (hip, knee) = rayon::join(|| one(&run.hip, Joint::Hip), || one(&run.knee, Joint::Knee));
        (hip?, knee?)
    };
    let stopped_early = hip.stopped_early || knee.stopped_early;
    let mut models = ModelPair {
        scenario: run.config.scenario.clone(),
        hip: hip.model,
        knee: knee.model,
    };
    let switch_choice = if run.config.chooses_switches() && !stopped_early {
        let choice = &run.config.switch_choice;
        let step = |step| {
            stages(TrainEvent {
                joint: None,
                stage: TrainStage::SwitchChoice,
                step,
            })
        };
        let (chosen, report) =
            choose_switches_observed(&run.scenario, choice, demos, &models, &step)?;
        models = chosen;
        Some(report)
    } else {
        None
    };
    Ok(TrainedPair {
        stopped_early,
        models,
        hip_history: hip.history,
        knee_history: knee.history,
        switch_choice,
    })
}

/// Trains a hip and a knee learner segmented together (`shared_segments`,
/// [`grp_core::SharedTrainer`]): each episode runs on both in parallel, then the shared
/// segmentation follows; the switches are calibrated together at the end (when configured).
/// `observer` sees each learner's episodes and may stop both. Outcomes in the order given.
pub fn train_together(
    learners: [(&ValidConfig, Joint, u64); 2],
    demos: &Demonstrations,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Result<[TrainOutcome; 2], JobError> {
    train_together_observed(learners, demos, observer, &no_train_stages)
}

fn train_together_observed(
    learners: [(&ValidConfig, Joint, u64); 2],
    demos: &Demonstrations,
    observer: &(dyn Fn(Joint, &EpisodeMetrics) -> ControlFlow<()> + Sync),
    stages: TrainStages<'_>,
) -> Result<[TrainOutcome; 2], JobError> {
    let joints = learners.map(|(_, j, _)| j);
    let configs = learners.map(|(c, _, _)| c);
    let data = joints.map(|j| demos.sequences(j));
    let seeds = learners.map(|(_, _, s)| s);
    let shared = |e: grp_core::StageEvent| {
        stages(TrainEvent {
            joint: None,
            stage: TrainStage::Learner(e.stage),
            step: e.step,
        })
    };
    let mut episode = |m: &[EpisodeMetrics]| {
        let flow = [observer(joints[0], &m[0]), observer(joints[1], &m[1])];
        if flow.iter().any(|f| f.is_break()) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let outcomes = grp_core::train_shared_observed(&configs, &data, &seeds, &mut episode, &shared)
        .map_err(|e| JobError::Learn {
            joint: e.learner.map_or("hip and knee", |j| joints[j].name()),
            source: e.source,
        })?;
    let [a, b]: [TrainOutcome; 2] = outcomes
        .try_into()
        .unwrap_or_else(|_| unreachable!("two learners, two outcomes"));
    Ok([a, b])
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
