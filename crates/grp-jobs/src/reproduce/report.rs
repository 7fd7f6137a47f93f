//! `report.md`: the claims, the tables and what they mean, formatted from [`Results`].

use super::*;

pub(super) fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The report's module–phase section: the summary table and the contingency tables.
pub(super) fn modularity_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
    let _ = writeln!(s, "\n## Modules and the target controller's phases\n");
    let _ = writeln!(
        s,
        "Along the {} test swings (open loop, as above): the arg-max layer of each model against the target controller's phase (1 flex, 2 hold, 3 stop, 4 extend), pooled over all steps. \
         NMI = normalised mutual information (arithmetic-mean normalisation; 1 = the layers are the phases up to renaming, 0 = they tell nothing of the phase); \
         ARI = adjusted Rand index (1 = the same partition, about 0 = chance). A layer is active on a swing when it is the arg-max for at least {} ms. \
         The reference rows know nothing of the controller: {} equal time bins per swing, and k-means (k = {}, seed {}, {} restarts) on the standardised features.\n",
        r.data.test_swings,
        two_decimals(r.criteria.active_min_ms),
        PHASES,
        PHASES,
        r.modularity_reference.kmeans_seed,
        r.modularity_reference.kmeans_restarts
    );
    let _ = writeln!(
        s,
        "| labeling (test swings) | NMI | ARI | switches per swing (mean) | active per swing (mean) |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
    let row = |s: &mut String, name: &str, m: &Modularity| {
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} |",
            three_decimals(m.nmi),
            three_decimals(m.ari),
            two_decimals(m.mean_switches_per_swing),
            two_decimals(m.mean_active_layers_per_swing)
        );
    };
    let mr = &r.modularity_reference;
    row(s, "target phases (themselves)", &mr.phases);
    for c in &r.configurations {
        match &c.modularity {
            Some(m) => row(s, &c.name, m),
            None => {
                let _ = writeln!(s, "| {} | failed | failed | — | — |", c.name);
            }
        }
    }
    row(s, "reference: equal time bins", &mr.time_bins);
    row(s, "reference: k-means on the features", &mr.kmeans);
    let _ = writeln!(
        s,
        "\nFraction of all test-swing steps with a given arg-max layer and target phase (the cells of one configuration sum to 1):\n"
    );
    let _ = writeln!(
        s,
        "| configuration, layer | phase 1 | phase 2 | phase 3 | phase 4 |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
    for c in &r.configurations {
        if let Some(m) = &c.modularity {
            for (k, rowv) in m.contingency.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "| {}, layer {} | {} |",
                    c.name,
                    k + 1,
                    list_sep(rowv, " | ")
                );
            }
        }
    }
}

pub(super) fn list_sep(v: &[f64], sep: &str) -> String {
    v.iter()
        .map(|&x| three_decimals(x))
        .collect::<Vec<_>>()
        .join(sep)
}

/// The report's reading of the numbers: deviation against imitation, modules against phases.
pub(super) fn meaning_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
    let _ = writeln!(s, "\n## What the numbers mean\n");
    let sets: Vec<(&str, &ClosedLoopSet)> = match &r.closed_loop {
        Some(cl) => [Some(&cl.test), cl.extra.as_ref()]
            .into_iter()
            .flatten()
            .map(|x| (x.set.as_str(), x))
            .collect(),
        None => Vec::new(),
    };
    for (name, set) in sets {
        let (t, l) = (&set.report.target, &set.report.learned);
        let short = set
            .report
            .swings
            .iter()
            .filter(|w| {
                w.target.outcome == swingleg_sim::Outcome::Touchdown
                    && w.target.alpha_end_deg.is_some_and(|a| a < w.alpha_tgt_deg)
            })
            .count();
        let better =
            all_touchdown(l) && matches!((l.mean_deg, t.mean_deg), (Some(lm), Some(tm)) if lm < tm);
        let bc = [
            r.linear_bc.test.clone(),
            r.linear_bc
                .extra
                .clone()
                .unwrap_or_else(|| r.linear_bc.test.clone()),
        ]
        .into_iter()
        .find(|b| b.set == name)
        .map(|b| b.report);
        let bc_text = bc.map_or_else(String::new, |b| {
            format!(
                " The linear behaviour-cloning baseline's mean gap on the same swings is {}° (signed mean {}°).",
                two_decimals_or_dash(b.imitation.mean_gap_deg),
                two_decimals_or_dash(b.learned.signed_mean_deg)
            )
        });
        if better {
            let _ = writeln!(
                s,
                "- **{name} swings: the GRP lands better than the target it imitates, by deviating from it.** The target controller lands short on {short} of {} swings: its signed mean error α_end − α_tgt is {}° (mean |error| {}°); \
                 the GRP's signed mean is {}° (mean |error| {}°). The GRP's landings differ from the target's by {}° on average (max {}°), \
                 so its smaller landing error is a departure from the demonstrated behaviour, not an imitation of it.{bc_text}",
                set.swings,
                two_decimals_or_dash(t.signed_mean_deg),
                two_decimals_or_dash(t.mean_deg),
                two_decimals_or_dash(l.signed_mean_deg),
                two_decimals_or_dash(l.mean_deg),
                two_decimals_or_dash(set.report.imitation.mean_gap_deg),
                two_decimals_or_dash(set.report.imitation.max_gap_deg)
            );
        } else {
            let _ = writeln!(
                s,
                "- **{name} swings:** target signed mean error {}° (short on {short} of {} swings), GRP {}° ({} of {} swings touched down); the GRP's landings differ from the target's by {}° on average (max {}°) where both touched down.{bc_text}",
                two_decimals_or_dash(t.signed_mean_deg),
                set.swings,
                two_decimals_or_dash(l.signed_mean_deg),
                l.touchdowns,
                set.swings,
                two_decimals_or_dash(set.report.imitation.mean_gap_deg),
                two_decimals_or_dash(set.report.imitation.max_gap_deg)
            );
        }
    }
    let mr = &r.modularity_reference;
    let best_ref = mr.time_bins.nmi.max(mr.kmeans.nmi);
    for c in r.configurations.iter().filter(|c| c.layers > 1) {
        let Some(m) = &c.modularity else { continue };
        let verdict = if m.nmi > best_ref {
            "agree with the target's phases better than the partitions that know nothing of the controller"
        } else {
            "agree with the target's phases no better than the partitions that know nothing of the controller, so the layers are not the controller's phases"
        };
        let _ = writeln!(
            s,
            "- **{}**: NMI {} and ARI {} against the phases (equal time bins {} / {}, k-means {} / {}): its layers {verdict}. \
             It uses {} layers per test swing on average and switches {} times per swing, where the target switches phase {} times.",
            c.name,
            three_decimals(m.nmi),
            three_decimals(m.ari),
            three_decimals(mr.time_bins.nmi),
            three_decimals(mr.time_bins.ari),
            three_decimals(mr.kmeans.nmi),
            three_decimals(mr.kmeans.ari),
            two_decimals(m.mean_active_layers_per_swing),
            two_decimals(m.mean_switches_per_swing),
            two_decimals(mr.phases.mean_switches_per_swing)
        );
    }
    let _ = writeln!(
        s,
        "\nThe paper's claims about active layers and switching (C4, C7, C9–C11) count layers and switches only; the rows above say whether those layers mean anything: \
         a count can match the paper while the layers cut the swing differently from the controller's phases.\n"
    );
}

/// The title, what the run was, which swings each number comes from, and what failed.
fn intro_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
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
        three_decimals(r.data.dt_s),
        r.data.test_swings,
        cfg.hip.episodes,
        cfg.knee.episodes
    );
    let d = &r.data;
    let _ = writeln!(
        s,
        "Which swings each number comes from: **training** = the {} demonstrations the learners and the linear baseline were fitted on (seed {}); \
         **validation** = {} swings (seed {}) on which hyper-parameters are to be chosen; **test** = the {} test swings (seed {}), which only score; \
         **extra** = further test swings from another seed. Every table below names its set.\n",
        d.training_swings,
        d.training_seed,
        d.validation_swings,
        d.validation_seed,
        d.test_swings,
        d.test_seed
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
}

/// The claims table and the criteria of its verdicts.
fn claims_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
    let _ = writeln!(s, "## Claims (as docs/spec.md#claims states them)\n");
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
        two_decimals(k.active_min_ms),
        two_decimals(k.fit_well_max_fraction),
        two_decimals(k.rp_one_min),
        two_decimals(k.switch_tolerance_ms),
        two_decimals(k.switch_match_min_fraction)
    );
}

/// The open-loop table, one row per configuration.
fn configurations_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
    let _ = writeln!(s, "## Configurations\n");
    let _ = writeln!(
        s,
        "Open loop, the models fed the target controller's recorded swings: the RMSE columns are over the training swings, \"test RMSE\" and the active layers over the test swings.\n"
    );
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
                    two_decimals(t.fit.rmse),
                    two_decimals(t.fit.rmse_reference),
                    list(&t.fit.rmse_generator, two_decimals),
                    list(&t.fit.mean_responsibility, three_decimals),
                    two_decimals(t.test_fit.rmse),
                    t.gamma_final,
                    layer_list(&t.active.figure_swing),
                    by_count
                );
            }
        }
    }
}

/// The closed-loop table: the target controller, the GRP pair and the linear baseline per set.
fn closed_loop_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
    let _ = writeln!(s, "\n## Closed loop\n");
    match &r.closed_loop {
        None => {
            let _ = writeln!(
                s,
                "GRP not run: hip-1 or knee-3 failed to train. The linear baseline's rows follow.\n"
            );
        }
        Some(cl) => {
            let _ = writeln!(
                s,
                "GRP = {} + {}, model `models/closed_loop.json` (hash `{}`): τ = Σ_k G^k π^k of each model drives its joint. \
                 Linear BC = linear least squares from the 8 features and a constant to both torques, fitted on the training swings (torque RMSE there: hip {} N·m, knee {} N·m).\n",
                cl.hip,
                cl.knee,
                cl.model_hash,
                two_decimals(r.linear_bc.training_fit.hip_rmse_nm),
                two_decimals(r.linear_bc.training_fit.knee_rmse_nm)
            );
        }
    }
    let _ = writeln!(
        s,
        "Landing error |α_end − α_tgt| (mean, max over touchdowns); signed mean α_end − α_tgt (negative: the leg lands before it has retracted back to α_tgt, short); \
         imitation gap |α_end(controller) − α_end(target)| over the swings where both touched down; \
         fit = open-loop torque RMSE of the controller along the target controller's swings of the same set.\n"
    );
    let _ = writeln!(
        s,
        "| set | seed | swings | controller | mean (°) | max (°) | signed mean (°) | touchdowns | timeouts | diverged | gap mean (°) | gap max (°) | fit hip (N·m) | fit knee (N·m) |"
    );
    let _ = writeln!(
        s,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    let mut row = |set: &ClosedLoopSet, who: &str, c: &ControllerSummary, learned: bool| {
        let rep = &set.report;
        let (gm, gx, fh, fk) = if learned {
            (
                two_decimals_or_dash(rep.imitation.mean_gap_deg),
                two_decimals_or_dash(rep.imitation.max_gap_deg),
                two_decimals(rep.fit.hip_rmse_nm),
                two_decimals(rep.fit.knee_rmse_nm),
            )
        } else {
            ("—".into(), "—".into(), "—".into(), "—".into())
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {who} | {} | {} | {} | {} | {} | {} | {gm} | {gx} | {fh} | {fk} |",
            set.set,
            set.seed,
            set.swings,
            two_decimals_or_dash(c.mean_deg),
            two_decimals_or_dash(c.max_deg),
            two_decimals_or_dash(c.signed_mean_deg),
            c.touchdowns,
            c.timeouts,
            c.diverged
        );
    };
    let bc = &r.linear_bc;
    let grp_sets: Vec<Option<&ClosedLoopSet>> = match &r.closed_loop {
        Some(cl) => vec![cl.validation.as_ref(), Some(&cl.test), cl.extra.as_ref()],
        None => vec![None, None, None],
    };
    let bc_sets = [bc.validation.as_ref(), Some(&bc.test), bc.extra.as_ref()];
    for (g, b) in grp_sets.into_iter().zip(bc_sets) {
        if let Some(b) = b {
            row(b, "target", &b.report.target, false);
        }
        if let Some(g) = g {
            row(g, "GRP", &g.report.learned, true);
        }
        if let Some(b) = b {
            row(b, "linear BC", &b.report.learned, true);
        }
    }
}

/// The figures with their captions.
fn figures_section(s: &mut String, r: &Results) {
    use std::fmt::Write as _;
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
            "modularity",
            format!(
                "Test swing {fs}: the target controller's phase (1 flex, 2 hold, 3 stop, 4 extend) and, open loop along the same swing, each multi-layer model's arg-max layer (the layer with the largest π^k). \
                 Modules that were the controller's phases would switch where the phase does."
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
}

/// `report.md`, from the numbers of `results.json` only.
pub fn report_markdown(r: &Results) -> String {
    let mut s = String::new();
    intro_section(&mut s, r);
    claims_section(&mut s, r);
    configurations_section(&mut s, r);
    modularity_section(&mut s, r);
    closed_loop_section(&mut s, r);
    meaning_section(&mut s, r);
    s.push('\n');
    crate::recipes::report_section(&mut s, &r.recipes);
    figures_section(&mut s, r);
    s
}
