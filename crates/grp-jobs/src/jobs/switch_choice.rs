//! Switch detectors re-chosen by closed loop after training (`[switch_choice]` of the run,
//! [`SwitchChoice`]; `docs/reproduction.md`, "Switches chosen by closed loop").
//!
//! Calibration (`calibrate_switches`) puts each latched switch where the torque error along the
//! demonstrations is least. The landing is decided in closed loop, where a switch a few steps
//! off can change the rest of the swing; this step judges candidate switches by the landing,
//! with the torque fit bounded so that the landing alone (one number per swing, which many
//! torque histories reach) cannot pick a switch that fits the torques badly.

use crate::config::SwitchChoice;

use super::*;

/// The velocity inputs of the hip (Φ̇_h⁺, Φ̇_h⁻) and of the knee (Φ̇_k⁺, Φ̇_k⁻).
const HIP_V: [usize; 2] = [3, 4];
const KNEE_V: [usize; 2] = [6, 7];

/// One detector's choice (`train.json` → `switch_choice.detectors`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChosenDetector {
    /// The layer whose take-over the detector decides (1 … live − 1).
    pub layer: usize,
    /// The angle φ of the zero crossing chosen, degrees; null where the calibrated detector
    /// stayed.
    pub angle_deg: Option<f64>,
}

/// What the switch choice did (`train.json` → `switch_choice`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SwitchChoiceReport {
    /// Per detector, in order.
    pub detectors: Vec<ChosenDetector>,
    /// Mean imitation gap over the training swings before the choice, degrees (null unless the
    /// trained pair touched down on every one).
    pub training_gap_before_deg: Option<f64>,
    /// The same after the choice.
    pub training_gap_after_deg: Option<f64>,
    /// Torque fit along the training swings before the choice.
    pub fit_before: TorqueFit,
    /// The same after the choice.
    pub fit_after: TorqueFit,
    /// Candidate pairs tried (angles × detectors).
    pub candidates: usize,
}

/// `g` with layer k taking over at the first step where `cos φ Φ̇_h / a + sin φ Φ̇_k / b` turns
/// positive (a, b: the largest input scale of each velocity's two parts): diagonal detector
/// weights `R_ii = c_i s_i / w` (so that `w b^k = Σ c_i x_i` on the raw inputs), intercept 0.
pub fn zero_crossing_detector(g: &Grp, k: usize, phi: f64) -> Result<Grp, GrpError> {
    let s = g.input_scale();
    let scale = |v: [usize; 2]| s[v[0]].max(s[v[1]]);
    let (ch, ck) = (phi.cos() / scale(HIP_V), phi.sin() / scale(KNEE_V));
    let n = g.inputs();
    let mut r = vec![0.0; n * n];
    for (i, c) in [
        (HIP_V[0], ch),
        (HIP_V[1], -ch),
        (KNEE_V[0], ck),
        (KNEE_V[1], -ck),
    ] {
        r[i * n + i] = c * s[i] / g.config().rp_slope;
    }
    let mut g = g.clone();
    g.set_rp_weights(k, &r)?;
    g.set_rp_bias(k, 0.0)?;
    Ok(g)
}

/// A pair's torque fit along the demonstrations (open loop).
fn fit_on(demos: &Demonstrations, hip: &Grp, knee: &Grp) -> Result<TorqueFit, JobError> {
    let torques = demos
        .swings
        .par_iter()
        .map(|s| torques_along(hip, knee, s))
        .collect::<Result<Vec<_>, JobError>>()?;
    Ok(TorqueFit::of(
        demos.swings.iter().zip(&torques).map(|(s, t)| (s, &t[..])),
    ))
}

/// A pair's mean closed-loop gap over the demonstrations' initial conditions, or `None` once
/// it is sure to be no less than `limit` (a swing without touchdown, or gaps that already sum
/// to `limit` times the swings the target landed): the swings run one after the other, so a
/// candidate that cannot win stops early. [`Imitation`]'s mean, bit for bit, when it runs out.
fn gap_on(
    sc: &Scenario,
    demos: &Demonstrations,
    hip: &Grp,
    knee: &Grp,
    limit: f64,
) -> Result<Option<f64>, JobError> {
    let landed = demos
        .swings
        .iter()
        .filter(|s| s.outcome == Outcome::Touchdown)
        .count();
    // The margin keeps the sum's rounding from dropping a candidate that would tie the limit.
    let most = limit * landed as f64 * (1.0 + 1e-12);
    let (mut gaps, mut sum) = (Vec::with_capacity(demos.swings.len()), 0.0);
    for (i, target) in demos.swings.iter().enumerate() {
        let mut ctrl = LearnedController::new(hip, knee);
        // A demonstration made under a push is replayed under the same push.
        let learned = rollout_disturbed(sc, &target.initial, &mut ctrl, &target.disturbance)
            .map_err(|source| JobError::Sim {
                stage: format!("training swing {i} in closed loop (switch choice)"),
                source: Box::new(source),
            })?;
        if learned.outcome != Outcome::Touchdown {
            return Ok(None);
        }
        let gap = gap_deg(&SwingResult::of(target), &SwingResult::of(&learned));
        sum += gap.unwrap_or(0.0);
        if sum > most {
            return Ok(None);
        }
        gaps.push(gap);
    }
    Ok(Imitation::of(gaps).mean_gap_deg)
}

/// Re-chooses the switch detectors of a trained latched pair (see [`SwitchChoice`]) on the
/// demonstrations it was trained on: detectors k = 1 … live − 1 one after the other, the same
/// in both joints, each kept calibrated unless a zero crossing lands the training swings
/// strictly closer while each joint's training torque RMSE stays within `1 + fit_tolerance`
/// times the trained pair's. The candidates of one detector run in parallel, each dropped as
/// soon as it cannot win (outside the fit bound, a swing without touchdown, or gaps that
/// already sum to more than the best mean allows); the result does not depend on the thread
/// count. `choice.enabled` is not consulted; a pair that is not latched, or whose joints
/// differ in layers, is refused ([`JobError::SwitchChoice`]).
pub fn choose_switches(
    sc: &Scenario,
    choice: &SwitchChoice,
    demos: &Demonstrations,
    pair: &ModelPair,
) -> Result<(ModelPair, SwitchChoiceReport), JobError> {
    choose_switches_observed(sc, choice, demos, pair, &|_| {})
}

/// [`choose_switches`] reporting its progress to `step`: started with its candidates
/// (detectors × angles), advanced by one per candidate judged, finished with the detectors
/// re-chosen (the same result).
pub fn choose_switches_observed(
    sc: &Scenario,
    choice: &SwitchChoice,
    demos: &Demonstrations,
    pair: &ModelPair,
    step: &(dyn Fn(grp_core::StageStep) + Sync),
) -> Result<(ModelPair, SwitchChoiceReport), JobError> {
    use grp_core::StageStep;
    let (hip, knee) = (&pair.hip, &pair.knee);
    let latched = |g: &Grp| g.config().responsibility == grp_core::ResponsibilityRule::Latched;
    if !(latched(hip) && latched(knee)) || hip.layers() != knee.layers() {
        return Err(JobError::SwitchChoice(format!(
            "it needs a hip and a knee model with the latched responsibility rule and as many \
             layers, trained segmented together; these have {} and {} layers and the {} and {} \
             rules",
            hip.layers(),
            knee.layers(),
            serde_json::to_string(&hip.config().responsibility).unwrap_or_default(),
            serde_json::to_string(&knee.config().responsibility).unwrap_or_default(),
        )));
    }
    let model_err = |source| JobError::Model {
        stage: "a candidate switch detector".into(),
        source: Box::new(source),
    };
    let work = (pair.knee.live_layers().saturating_sub(1) * choice.angles) as u64;
    step(StageStep::Started { work: Some(work) });
    let fit_before = fit_on(demos, hip, knee)?;
    let before = gap_on(sc, demos, hip, knee, f64::INFINITY)?.unwrap_or(f64::INFINITY);
    let bound = 1.0 + choice.fit_tolerance;
    let within = |f: &TorqueFit| {
        f.hip_rmse_nm <= bound * fit_before.hip_rmse_nm
            && f.knee_rmse_nm <= bound * fit_before.knee_rmse_nm
    };
    let (mut best, mut fit_after, mut chosen) = (before, fit_before.clone(), pair.clone());
    let mut detectors = Vec::new();
    let mut candidates = 0;
    for k in 1..pair.knee.live_layers() {
        let angle = |q: usize| 360.0 * q as f64 / choice.angles as f64;
        // Each candidate is dropped as soon as it cannot beat the best before this detector:
        // outside the fit bound (open loop, cheap), or landing no closer.
        let limit = best;
        let scored = (0..choice.angles)
            .into_par_iter()
            .map(|q| {
                let phi = angle(q).to_radians();
                let hip = zero_crossing_detector(&chosen.hip, k, phi).map_err(model_err)?;
                let knee = zero_crossing_detector(&chosen.knee, k, phi).map_err(model_err)?;
                let fit = fit_on(demos, &hip, &knee)?;
                let judged = if within(&fit) {
                    gap_on(sc, demos, &hip, &knee, limit)?.map(|gap| (gap, fit, hip, knee))
                } else {
                    None
                };
                step(StageStep::Advanced { by: 1 });
                Ok(judged)
            })
            .collect::<Result<Vec<_>, JobError>>()?;
        candidates += scored.len();
        let mut pick = None;
        for (q, c) in scored.into_iter().enumerate() {
            if let Some((gap, fit, hip, knee)) = c
                && gap < best
            {
                (best, fit_after, pick) = (gap, fit, Some((angle(q), hip, knee)));
            }
        }
        detectors.push(ChosenDetector {
            layer: k,
            angle_deg: pick.as_ref().map(|p| p.0),
        });
        if let Some((_, hip, knee)) = pick {
            (chosen.hip, chosen.knee) = (hip, knee);
        }
    }
    step(StageStep::Finished {
        changed: detectors.iter().filter(|d| d.angle_deg.is_some()).count(),
    });
    let finite = |g: f64| g.is_finite().then_some(g);
    Ok((
        chosen,
        SwitchChoiceReport {
            detectors,
            training_gap_before_deg: finite(before),
            training_gap_after_deg: finite(best),
            fit_before,
            fit_after,
            candidates,
        },
    ))
}
