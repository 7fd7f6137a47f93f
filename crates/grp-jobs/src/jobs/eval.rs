//! Closed-loop evaluation: the learned pair and the target controller from the same initial
//! conditions, swing by swing, summarised per controller (`eval.json`).

use super::*;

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

/// Runs the target and the learned controller (within the default [`Guard`]) from each initial
/// condition (in parallel), and the models along the target's swings for the fit.
pub fn evaluate(
    sc: &Scenario,
    hip: &Grp,
    knee: &Grp,
    ics: &[InitialCondition],
) -> Result<Evaluation, JobError> {
    evaluate_guarded(sc, hip, knee, &Guard::default(), ics)
}

/// [`evaluate`] with the learned controller within `guard`.
pub fn evaluate_guarded(
    sc: &Scenario,
    hip: &Grp,
    knee: &Grp,
    guard: &Guard,
    ics: &[InitialCondition],
) -> Result<Evaluation, JobError> {
    let runs = run_pairs(
        0,
        sc,
        ics,
        || LearnedController::guarded(hip, knee, *guard).with_record(),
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
/// per-layer record) and their prepared outputs (about 2 MB of encoded log messages per swing
/// with the full log) are held at once, whatever the swing count; a consumer that queues them
/// for a writer thread ([`crate::logs::EvalLog`]) holds as many again.
pub const EVAL_CHUNK: usize = 16;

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

/// [`evaluate_guarded`] in bounded memory: the initial conditions are taken [`EVAL_CHUNK`] at a time;
/// each chunk is simulated in parallel and `prepare(index, swing)` runs on each of its swings
/// in parallel too (e.g. to encode log messages), then `consume(index, swing, prepared)` is
/// called in input order, and the chunk is dropped. Only the per-swing summaries are kept.
/// Without `record`, the learned controller keeps no per-step record (`EvalSwing::policy` is
/// empty). The report is bit-identical to [`evaluate`]'s for any thread count and chunk size:
/// every swing is computed independently and all sums are taken in input order.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_streaming<P, E>(
    sc: &Scenario,
    hip: &Grp,
    knee: &Grp,
    guard: &Guard,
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
        let c = LearnedController::guarded(hip, knee, *guard);
        if record { c.with_record() } else { c }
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
pub(super) type PairRun<C> = (Swing, Swing, C, Vec<Torque>);

/// The work of [`evaluate`], [`evaluate_with`] and [`evaluate_streaming`], in input order;
/// `ics[0]` is swing `base` of the evaluation (for messages).
pub(super) fn run_pairs<C, F, G>(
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
            let dist = swing_disturbance(sc, i, ic).map_err(sim_err("target"))?;
            let target = rollout_disturbed(sc, ic, &mut TargetController::new(sc), &dist)
                .map_err(sim_err("target"))?;
            let torques = open_loop(&target).map_err(|e| match e {
                JobError::Model { stage, source } => JobError::Model {
                    stage: format!("evaluation swing {i}: {stage}"),
                    source,
                },
                e => e,
            })?;
            let mut ctrl = make();
            let learned =
                rollout_disturbed(sc, ic, &mut ctrl, &dist).map_err(sim_err("learned"))?;
            Ok((target, learned, ctrl, torques))
        })
        .collect()
}

/// The disturbance of evaluation swing `index` (from `ic`) under the scenario's
/// `[scenario.disturbance]`: nothing when it is off; with a push, its window is placed on the
/// target controller's undisturbed swing from `ic`, which is run for that.
pub fn swing_disturbance(
    sc: &Scenario,
    index: usize,
    ic: &InitialCondition,
) -> Result<SwingDisturbance, SimError> {
    let cfg = sc.disturbance();
    if cfg.is_none() {
        return Ok(SwingDisturbance::default());
    }
    let nominal_steps = if cfg.has_push() {
        rollout(sc, ic, &mut TargetController::new(sc))?.len()
    } else {
        0
    };
    Ok(cfg.draw(sc, index, nominal_steps))
}

/// The report of a set of runs: landing, imitation and the open-loop fit.
pub(super) fn report_of<C>(runs: &[PairRun<C>]) -> EvalReport {
    let fit = TorqueFit::of(runs.iter().map(|(t, _, _, p)| (t, p.as_slice())));
    EvalReport::of(runs.iter().map(|(t, l, ..)| (t, l)), fit)
}

/// Whether every swing of a summary ended in touchdown.
pub fn all_touchdown(s: &ControllerSummary) -> bool {
    s.timeouts == 0 && s.diverged == 0
}
