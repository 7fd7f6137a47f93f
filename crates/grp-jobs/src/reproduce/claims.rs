//! The paper's claims (`docs/spec.md#claims`) and their verdicts on [`Results`].

use super::*;

/// "yes" when at least half the test swings have exactly `want` active layers, "partly" when
/// some do, "no" when none does.
pub(super) fn active_verdict(t: &Trained, want: usize) -> Verdict {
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
            two_decimals_or_dash(c.mean_deg),
            two_decimals_or_dash(c.max_deg),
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
                two_decimals(p.learned_mean_deg),
                two_decimals(p.learned_max_deg)
            ),
            ours: format!("learned: {}", summary(l)),
            verdict: v,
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
                    three_decimals(t.fit.mean_responsibility.first().copied().unwrap_or(0.0)),
                    three_decimals(min)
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
                    two_decimals(b.fit.rmse),
                    3,
                    two_decimals(a.fit.rmse),
                    1,
                    two_decimals(b.fit.rmse_reference),
                    two_decimals(a.fit.rmse_reference)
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
                    list(&rm, two_decimals),
                    list(&rr, two_decimals)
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
                    two_decimals(c.switch_tolerance_ms),
                    two_decimals_or_dash(s.fraction),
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
