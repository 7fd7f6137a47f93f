//! The paper's claims (`docs/spec.md#claims`) and their verdicts on [`Results`].

use super::*;

// The verdict rules, one per kind of claim, on plain numbers (known-answer tests in
// `claims/tests.rs`); `claims` below only picks their inputs out of the results.

/// `yes` when `holds`, else `no`.
fn yes_if(holds: bool) -> Verdict {
    if holds { Verdict::Yes } else { Verdict::No }
}

/// C1, C5 (inverted), C6: a fit overlaps / fits well / matches when its RMSE is at most
/// `criteria.fit_well_max_fraction` × the RMS of the target torque.
pub(super) fn fits_well(rmse_over_target_rms: f64, c: &Criteria) -> bool {
    rmse_over_target_rms <= c.fit_well_max_fraction
}

/// C2: "RP ≡ 1" holds when the smallest π^1 along the test swings is at least
/// `criteria.rp_one_min`.
pub(super) fn rp_one_verdict(min_responsibility: f64, c: &Criteria) -> Verdict {
    yes_if(min_responsibility >= c.rp_one_min)
}

/// C3: the model with more layers fits better when its RMSE is strictly smaller.
pub(super) fn fits_better_verdict(rmse_more_layers: f64, rmse_fewer_layers: f64) -> Verdict {
    yes_if(rmse_more_layers < rmse_fewer_layers)
}

/// C4, C9, C10: "yes" when at least half the test swings have exactly `want` active layers,
/// "partly" when some do, "no" when none does.
pub(super) fn active_verdict(active: &ActiveLayers, want: usize) -> Verdict {
    let n = active.count_per_swing.len();
    let hits = active.swings_by_count.get(want).copied().unwrap_or(0);
    if n > 0 && 2 * hits >= n {
        Verdict::Yes
    } else if hits > 0 {
        Verdict::Partly
    } else {
        Verdict::No
    }
}

/// C7: the active-layer verdict, but "partly" at best when the figure swing has no switch (the
/// claim is about switching between the controllers).
pub(super) fn controllers_verdict(active: Verdict, figure_swing_switches: usize) -> Verdict {
    if figure_swing_switches == 0 && active == Verdict::Yes {
        Verdict::Partly
    } else {
        active
    }
}

/// C8: RMSEs in order of more layers: "yes" when each fits better than the one before,
/// "partly" when every one fits better than the first, "no" otherwise.
pub(super) fn more_layers_verdict(rmse: &[f64]) -> Verdict {
    if rmse.windows(2).all(|w| w[1] < w[0]) {
        Verdict::Yes
    } else if rmse
        .get(1..)
        .unwrap_or_default()
        .iter()
        .all(|&x| x < rmse[0])
    {
        Verdict::Partly
    } else {
        Verdict::No
    }
}

/// C11: the switches coincide ("yes") when at least `criteria.switch_match_min_fraction` of
/// them have a counterpart, "partly" when some do, "no" when none does or neither switches.
pub(super) fn switch_match_verdict(fraction: Option<f64>, c: &Criteria) -> Verdict {
    match fraction {
        Some(f) if f >= c.switch_match_min_fraction => Verdict::Yes,
        Some(f) if f > 0.0 => Verdict::Partly,
        _ => Verdict::No,
    }
}

/// C12, C14, C16: the landing error as the paper's: "yes" when every swing lands and the
/// learned mean and max are at most the paper's, "partly" when the mean is, "no" otherwise.
pub(super) fn landing_verdict(learned: &ControllerSummary, p: &Paper) -> Verdict {
    match (learned.mean_deg, learned.max_deg) {
        (Some(mean), Some(max))
            if all_touchdown(learned) && mean <= p.learned_mean_deg && max <= p.learned_max_deg =>
        {
            Verdict::Yes
        }
        (Some(mean), _) if mean <= p.learned_mean_deg => Verdict::Partly,
        _ => Verdict::No,
    }
}

/// C13, C15, C17: "yes" when every learned swing lands and the learned mean is at most
/// `criteria.target_margin_deg` above the target controller's, "no" otherwise.
pub(super) fn margin_verdict(
    learned: &ControllerSummary,
    target: &ControllerSummary,
    c: &Criteria,
) -> Verdict {
    match (learned.mean_deg, target.mean_deg) {
        (Some(lm), Some(tm)) => yes_if(all_touchdown(learned) && lm <= tm + c.target_margin_deg),
        _ => Verdict::No,
    }
}

pub(super) fn active_text(r: &Results, t: &Trained, want: usize) -> String {
    let phases = r
        .configurations
        .iter()
        .find(|c| c.trained.as_ref().is_some_and(|x| std::ptr::eq(x, t)))
        .and_then(|c| c.modularity.as_ref())
        .map_or_else(String::new, |m| {
            format!(
                "; arg-max layer vs the target's phase: NMI {} (equal time bins {})",
                three_decimals(m.nmi),
                three_decimals(r.modularity_reference.time_bins.nmi)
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

pub(super) fn fit_text(r: &Results, t: &Trained, joint: Joint) -> String {
    let rms = match joint {
        Joint::Hip => r.data.target_rms_nm.hip,
        Joint::Knee => r.data.target_rms_nm.knee,
    };
    format!(
        "RMSE {} N·m = {} × the target's RMS {} N·m (training swings; with r_RP: {} N·m)",
        two_decimals(t.fit.rmse),
        two_decimals(t.rmse_over_target_rms),
        two_decimals(rms),
        two_decimals(t.fit.rmse_reference)
    )
}

pub(super) fn closed_claims(
    r: &Results,
    set: &ClosedLoopSet,
    id: usize,
    (pair, label): (&str, &str),
) -> Vec<Claim> {
    let p = &r.paper;
    let (l, t) = (&set.report.learned, &set.report.target);
    let summary = |c: &ControllerSummary| {
        format!(
            "mean {}°, max {}°, {}/{} touchdowns",
            two_decimals_or_dash(c.mean_deg),
            two_decimals_or_dash(c.max_deg),
            c.touchdowns,
            set.swings
        )
    };
    vec![
        Claim {
            id: format!("C{id}"),
            paper: format!(
                "Closed loop, {pair}, {label}: mean landing error {}°, max {}°, every swing lands",
                two_decimals(p.learned_mean_deg),
                two_decimals(p.learned_max_deg)
            ),
            ours: format!("learned: {}", summary(l)),
            verdict: landing_verdict(l, p),
        },
        Claim {
            id: format!("C{}", id + 1),
            paper: format!(
                "{label}: learned mean at most {}° above the target controller's (project goal; paper's target: {}°, max {}°)",
                two_decimals(r.criteria.target_margin_deg),
                two_decimals(p.target_mean_deg),
                two_decimals(p.target_max_deg)
            ),
            ours: format!("target: {}; learned: {}", summary(t), summary(l)),
            verdict: margin_verdict(l, t, &r.criteria),
        },
    ]
}

/// The claims under construction: each is numbered in the order it is pushed.
struct ClaimList<'a> {
    r: &'a Results,
    out: Vec<Claim>,
}

impl<'a> ClaimList<'a> {
    /// The configuration `joint`-`layers`, when it trained.
    fn get(&self, joint: Joint, layers: usize) -> Option<&'a Trained> {
        self.r.trained(&experiment_name(joint, layers))
    }

    /// The next claim: our result and its verdict, or "not tested" when a configuration it
    /// needs failed (`None`).
    fn push(&mut self, paper: String, res: Option<(String, Verdict)>) {
        let (ours, verdict) =
            res.unwrap_or_else(|| ("a configuration failed to train".into(), Verdict::NotTested));
        self.out.push(Claim {
            id: format!("C{}", self.out.len() + 1),
            paper,
            ours,
            verdict,
        });
    }

    /// The two rows of a closed-loop pair or set that was not evaluated, as not tested.
    fn untested(&mut self, id: usize, what: &str, why: &str) {
        for (i, claim) in [
            "landing error as the paper's",
            "learned close to the target",
        ]
        .iter()
        .enumerate()
        {
            self.out.push(Claim {
                id: format!("C{}", id + i),
                paper: format!("Closed loop, {what}: {claim}"),
                ours: why.to_string(),
                verdict: Verdict::NotTested,
            });
        }
    }
}

/// C1–C4: the hip models (1 and 3 layers), open loop.
fn hip_claims(cl: &mut ClaimList<'_>) {
    let (r, c, p) = (cl.r, &cl.r.criteria, &cl.r.paper);
    let (hip1, hip3) = (cl.get(Joint::Hip, 1), cl.get(Joint::Hip, 3));
    cl.push(
        format!("Hip, {} layer: the output overlaps the target", 1),
        hip1.map(|t| {
            (
                fit_text(r, t, Joint::Hip),
                yes_if(fits_well(t.rmse_over_target_rms, c)),
            )
        }),
    );
    cl.push(
        format!("Hip, {} layer: RP ≡ 1", 1),
        hip1.map(|t| {
            let min = t.test_responsibility_min.first().copied().unwrap_or(0.0);
            (
                format!(
                    "π^1: mean {} (training swings), min {} along the test swings",
                    three_decimals(t.fit.mean_responsibility.first().copied().unwrap_or(0.0)),
                    three_decimals(min)
                ),
                rp_one_verdict(min, c),
            )
        }),
    );
    cl.push(
        format!("Hip, {} layers fit slightly better than {}", 3, 1),
        hip1.zip(hip3).map(|(a, b)| {
            (
                format!(
                    "RMSE {} N·m ({} layers) vs {} N·m ({} layer); with r_RP: {} vs {} N·m",
                    two_decimals(b.fit.rmse),
                    3,
                    two_decimals(a.fit.rmse),
                    1,
                    two_decimals(b.fit.rmse_reference),
                    two_decimals(a.fit.rmse_reference)
                ),
                fits_better_verdict(b.fit.rmse, a.fit.rmse),
            )
        }),
    );
    cl.push(
        format!(
            "Hip, {} layers: only {} of {} layers active on a test swing",
            3, p.hip3_active, 3
        ),
        hip3.map(|t| {
            (
                active_text(r, t, p.hip3_active),
                active_verdict(&t.active, p.hip3_active),
            )
        }),
    );
}

/// C5–C10: the knee models (1, 3, 5 and 7 layers), open loop.
fn knee_claims(cl: &mut ClaimList<'_>) {
    let (r, c, p) = (cl.r, &cl.r.criteria, &cl.r.paper);
    let knee = |m| cl.get(Joint::Knee, m);
    let (knee1, knee3, knee5, knee7) = (knee(1), knee(3), knee(5), knee(7));
    cl.push(
        format!("Knee, {} layer cannot match the target", 1),
        knee1.map(|t| {
            (
                fit_text(r, t, Joint::Knee),
                yes_if(!fits_well(t.rmse_over_target_rms, c)),
            )
        }),
    );
    cl.push(
        format!("Knee, {} layers fits well", 3),
        knee3.map(|t| {
            (
                fit_text(r, t, Joint::Knee),
                yes_if(fits_well(t.rmse_over_target_rms, c)),
            )
        }),
    );
    cl.push(
        format!(
            "Knee, {} layers: {} controllers, switching between them",
            3, p.knee3_active
        ),
        knee3.map(|t| {
            let switches = t
                .switch_times_s
                .get(r.data.figure_swing)
                .map_or(0, Vec::len);
            (
                format!(
                    "{}; {} switches on test swing {}",
                    active_text(r, t, p.knee3_active),
                    switches,
                    r.data.figure_swing
                ),
                controllers_verdict(active_verdict(&t.active, p.knee3_active), switches),
            )
        }),
    );
    let knees: Option<Vec<&Trained>> = [knee1, knee3, knee5, knee7].into_iter().collect();
    cl.push(
        format!(
            "More knee layers fit better ({} → {} → {} → {} layers)",
            1, 3, 5, 7
        ),
        knees.map(|ks| {
            let rm: Vec<f64> = ks.iter().map(|t| t.fit.rmse).collect();
            let rr: Vec<f64> = ks.iter().map(|t| t.fit.rmse_reference).collect();
            (
                format!(
                    "RMSE {} N·m; with r_RP: {} N·m",
                    list(&rm, two_decimals),
                    list(&rr, two_decimals)
                ),
                more_layers_verdict(&rm),
            )
        }),
    );
    for (layers, t, want) in [(5, knee5, p.knee5_active), (7, knee7, p.knee7_active)] {
        cl.push(
            format!("Knee, {layers} layers: {want} active"),
            t.map(|t| (active_text(r, t, want), active_verdict(&t.active, want))),
        );
    }
}

/// C11: the switching times of knee-5 and knee-7 compared.
fn switching_claim(cl: &mut ClaimList<'_>) {
    let (r, c) = (cl.r, &cl.r.criteria);
    cl.push(
        format!(
            "Knee, {} and {} layers switch at the same time steps",
            SWITCH_PAIR.0, SWITCH_PAIR.1
        ),
        r.switching.as_ref().map(|s| {
            (
                format!(
                    "{} of {} switches within {} ms of a switch of the other model over the test swings ({}); on test swing {}: {} at {} s, {} at {} s",
                    s.matched,
                    s.total,
                    two_decimals(c.switch_tolerance_ms),
                    two_decimals_or_dash(s.fraction),
                    r.data.figure_swing,
                    s.a,
                    times_list(&s.figure_swing_a_s),
                    s.b,
                    times_list(&s.figure_swing_b_s)
                ),
                switch_match_verdict(s.fraction, c),
            )
        }),
    );
}

/// C12–C15: the hip-1 + knee-3 pair in closed loop, on the test swings (C12–C13) and the extra
/// test swings (C14–C15).
fn closed_loop_claims(cl: &mut ClaimList<'_>) {
    let r = cl.r;
    let pair = format!(
        "hip {} layer + knee {} layers",
        CLOSED_LOOP_LAYERS.0, CLOSED_LOOP_LAYERS.1
    );
    let Some(loops) = &r.closed_loop else {
        for (id, label) in [(12, "test swings"), (14, "extra test swings")] {
            cl.untested(
                id,
                &format!("{pair}, {label}"),
                "hip-1 or knee-3 failed to train",
            );
        }
        return;
    };
    let label = format!("{} test swings", loops.test.swings);
    cl.out
        .extend(closed_claims(r, &loops.test, 12, (&pair, &label)));
    match &loops.extra {
        Some(extra) => {
            let label = format!("{} extra test swings (seed {})", extra.swings, extra.seed);
            cl.out.extend(closed_claims(r, extra, 14, (&pair, &label)));
        }
        None => cl.untested(
            14,
            &format!("{pair}, extra test swings"),
            "no extra test swings were asked for (--extra-test-swings 0)",
        ),
    }
}

/// C16–C17: the same claims for the default recipe's pair (the model of `grp train`) on the
/// test swings.
fn default_recipe_claims(cl: &mut ClaimList<'_>) {
    let r = cl.r;
    let defaults = r.recipes.iter().find(|x| x.name == "defaults");
    let what = "the default recipe's pair";
    match defaults.and_then(|d| d.sets.iter().find(|s| s.set == "test").map(|set| (d, set))) {
        Some((d, set)) => {
            let pair = format!(
                "{what} (hip {} + knee {} layers, `grp train`'s model)",
                d.hip_layers, d.knee_layers
            );
            let label = format!("{} test swings", set.swings);
            cl.out.extend(closed_claims(r, set, 16, (&pair, &label)));
        }
        None => cl.untested(
            16,
            &format!("{what}, test swings"),
            if defaults.is_some() {
                "the default recipe failed to train"
            } else {
                "the recipes were not compared"
            },
        ),
    }
}

/// The paper's claims (`docs/spec.md#claims`) beside our result, with verdicts under
/// [`Results::criteria`]. The ids are fixed whatever ran: C1–C11 the open-loop claims, C12–C13
/// the hip-1 + knee-3 pair on the test swings, C14–C15 on the extra test swings, C16–C17 the
/// default recipe's pair on the test swings; a claim whose configuration, pair or set is
/// missing is "not tested".
pub fn claims(r: &Results) -> Vec<Claim> {
    let mut cl = ClaimList { r, out: Vec::new() };
    hip_claims(&mut cl);
    knee_claims(&mut cl);
    switching_claim(&mut cl);
    debug_assert_eq!(cl.out.len(), 11, "C1–C11 are always present");
    closed_loop_claims(&mut cl);
    default_recipe_claims(&mut cl);
    cl.out
}

#[cfg(test)]
mod tests;
