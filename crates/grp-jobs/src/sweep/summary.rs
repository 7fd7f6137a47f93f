//! What a sweep shows: `summary.md` (the cells ranked by validation score) and the figures
//! (a strip per swept key, the score heatmap over the first two).

use super::*;

/// The validation score plotted: the mean validation landing error, when the cell has one.
pub(super) fn score(r: &Row) -> Option<f64> {
    r.error
        .is_none()
        .then_some(())
        .and(r.validation.as_ref())
        .and_then(|s| s.mean_deg)
}

pub(super) fn two_decimals_or_dash(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_string(), |x| format!("{x:.2}"))
}

pub(super) fn three_decimals_or_dash(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_string(), |x| format!("{x:.3}"))
}

pub(super) fn value_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// `summary.md`: the cells sorted by the validation score, the best cell's configuration
/// named. `interrupted` notes cells that did not run.
pub fn summary_md(plan: &Plan, rows: &[Row], figures: &[String], interrupted: bool) -> String {
    let mut s = String::from("# Sweep\n\n");
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    let sc = &plan.base.scenario;
    let _ = writeln!(
        s,
        "{} of {} cells finished ({} failed){}. Swept: {}.\n",
        rows.len(),
        plan.cells.len(),
        failed,
        if interrupted || rows.len() < plan.cells.len() {
            "; the others did not run (continue with `grp sweep … --resume`)"
        } else {
            ""
        },
        plan.axes
            .iter()
            .map(|a| format!(
                "`{}` ∈ {{{}}}",
                a.key,
                a.values
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
            .collect::<Vec<_>>()
            .join("; ")
    );
    let _ = writeln!(
        s,
        "Sorted by the validation score: more touchdowns on the validation swings first, then \
         the smaller mean landing error there (validation swings of the base scenario: {} from \
         seed {}; the test swings, {} from seed {}, only score). Landing errors and gaps in \
         degrees, fit in N·m over the training swings, NMI of the arg-max layer with the \
         target's phase along the test swings.\n",
        sc.validation_swings, sc.validation_seed, sc.test_swings, sc.test_seed
    );
    let ranked = rank(rows);
    if let Some(best) = ranked.first().filter(|r| r.error.is_none()) {
        let _ = writeln!(
            s,
            "**Best cell: {}** ({}): its configuration is `{CELLS_DIR}/{}/config.toml` \
             (`grp train --config {CELLS_DIR}/{}/config.toml` trains its model again).\n",
            best.cell,
            best.overrides
                .iter()
                .map(|(k, v)| format!("{k} = {}", value_text(v)))
                .collect::<Vec<_>>()
                .join(", "),
            best.cell,
            best.cell
        );
    } else {
        s.push_str("No cell finished without an error.\n\n");
    }
    let keys: Vec<&str> = plan.axes.iter().map(|a| a.key.as_str()).collect();
    let _ = writeln!(
        s,
        "| rank | cell | {} | val. mean | val. max | val. touchdowns | val. gap | test mean | \
         test max | test touchdowns | test gap | fit hip | fit knee | NMI hip | NMI knee | \
         train s | error |",
        keys.join(" | ")
    );
    let _ = writeln!(s, "|{}", " --- |".repeat(16 + keys.len()));
    for (i, r) in ranked.iter().enumerate() {
        let vals: Vec<String> = keys
            .iter()
            .map(|k| r.overrides.get(*k).map_or_else(String::new, value_text))
            .collect();
        let set = |x: &Option<SetScore>| match x {
            Some(v) => [
                two_decimals_or_dash(v.mean_deg),
                two_decimals_or_dash(v.max_deg),
                v.touchdowns.to_string(),
                three_decimals_or_dash(v.imitation_gap_deg),
            ],
            None => ["–".into(), "–".into(), "–".into(), "–".into()],
        };
        let fit = match &r.fit {
            Some(f) => [
                two_decimals_or_dash(Some(f.hip_rmse_nm)),
                two_decimals_or_dash(Some(f.knee_rmse_nm)),
                three_decimals_or_dash(Some(f.hip_nmi)),
                three_decimals_or_dash(Some(f.knee_nmi)),
            ],
            None => ["–".into(), "–".into(), "–".into(), "–".into()],
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.1} | {} |",
            i + 1,
            r.cell,
            vals.join(" | "),
            set(&r.validation).join(" | "),
            set(&r.test).join(" | "),
            fit.join(" | "),
            r.train_s,
            r.error.as_deref().unwrap_or("").replace('|', "\\|")
        );
    }
    if !figures.is_empty() {
        s.push_str("\nFigures: ");
        s.push_str(&figures.join(", "));
        s.push('\n');
    }
    if plan.axes.len() >= 2 && !figures.iter().any(|f| f.starts_with(HEATMAP_FIGURE)) {
        let _ = writeln!(
            s,
            "\nNo heat map: some pair of values of `{}` and `{}` has no cell with a validation \
             landing error (no touchdown, or the cell failed or did not run).",
            plan.axes[0].key, plan.axes[1].key
        );
    }
    s
}

/// The stem of the strip plot of a swept key: `strip_<key>` (characters other than letters,
/// digits, `.`, `-` and `_` replaced by `_`, e.g. `strip_hip.mu_knee.mu` for `hip.mu+knee.mu`).
pub fn strip_stem(key: &str) -> String {
    let k: String = key
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{STRIP_FIGURE}{k}")
}

/// The x coordinates of an axis's values in the strip plot and the x description: the values
/// themselves when they are numbers (log10 when positive and spanning a factor ≥ 10), else
/// their positions 0, 1, … with the values named in the description.
pub(super) fn axis_positions(a: &Axis) -> (Vec<f64>, String) {
    let nums: Option<Vec<f64>> = a
        .values
        .iter()
        .map(|v| match v {
            toml::Value::Integer(i) => Some(*i as f64),
            toml::Value::Float(f) if f.is_finite() => Some(*f),
            _ => None,
        })
        .collect();
    match nums {
        Some(n)
            if n.iter().all(|&x| x > 0.0) && {
                let (lo, hi) = n
                    .iter()
                    .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
                hi >= 10.0 * lo
            } =>
        {
            (
                n.iter().map(|x| x.log10()).collect(),
                format!("log10({})", a.key),
            )
        }
        Some(n) => (n, a.key.clone()),
        None => (
            (0..a.values.len()).map(|i| i as f64).collect(),
            format!(
                "{}: {}",
                a.key,
                a.values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| format!("{i} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ),
    }
}

/// The figures of a sweep in `dir`: the validation score against each swept key (a strip plot
/// per key, [`strip_stem`]: one dot per cell, a line through the means per value) and, with at least two swept keys, a
/// heat map of the mean score over the first two keys (when every pair of their values has a
/// score). Returns the files written.
pub fn figures(plan: &Plan, rows: &[Row], dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let by_cell: BTreeMap<&str, &Row> = rows.iter().map(|r| (r.cell.as_str(), r)).collect();
    // Per cell (in plan order), its value index on each axis, and its score.
    let scored: Vec<(Vec<usize>, f64)> = plan
        .cells
        .iter()
        .filter_map(|c| {
            let r = by_cell.get(c.id.as_str())?;
            let idx = plan
                .axes
                .iter()
                .zip(&c.overrides)
                .map(|(a, (_, v))| a.values.iter().position(|x| x == v).unwrap_or(0))
                .collect();
            Some((idx, score(r)?))
        })
        .collect();
    let mut written = Vec::new();
    if scored.is_empty() {
        return Ok(written);
    }
    for (ai, a) in plan.axes.iter().enumerate() {
        let (pos, desc) = axis_positions(a);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        let mut sums = vec![(0.0, 0usize); a.values.len()];
        for (idx, s) in &scored {
            x.extend([pos[idx[ai]], f64::NAN]);
            y.extend([*s, f64::NAN]);
            sums[idx[ai]].0 += s;
            sums[idx[ai]].1 += 1;
        }
        let mut order: Vec<usize> = (0..a.values.len()).filter(|&i| sums[i].1 > 0).collect();
        order.sort_by(|&i, &j| pos[i].total_cmp(&pos[j]));
        let mx = order.iter().map(|&i| pos[i]).collect();
        let my = order
            .iter()
            .map(|&i| sums[i].0 / sums[i].1 as f64)
            .collect();
        let fig = LineFigure {
            title: format!("Validation landing error of each cell against {}", a.key),
            x_label: desc,
            panels: vec![Panel {
                title: String::new(),
                y_label: "validation mean error (°)".into(),
                series: vec![
                    Series::new("cells", x, y),
                    Series::new("mean per value", mx, my).dashed(),
                ],
                y_range: None,
            }],
        };
        written.extend(line_figure(&fig, &dir.join(strip_stem(&a.key)))?);
    }
    if plan.axes.len() >= 2 {
        let (ra, ca) = (&plan.axes[0], &plan.axes[1]);
        let mut sums = vec![(0.0, 0usize); ra.values.len() * ca.values.len()];
        for (idx, s) in &scored {
            let k = idx[0] * ca.values.len() + idx[1];
            sums[k].0 += s;
            sums[k].1 += 1;
        }
        if sums.iter().all(|&(_, n)| n > 0) {
            let values: Vec<f64> = sums.iter().map(|&(s, n)| s / n as f64).collect();
            let rl: Vec<String> = ra
                .values
                .iter()
                .map(|v| format!("{} = {v}", ra.key))
                .collect();
            let cl: Vec<String> = ca
                .values
                .iter()
                .map(|v| format!("{} = {v}", ca.key))
                .collect();
            let rl: Vec<&str> = rl.iter().map(String::as_str).collect();
            let cl: Vec<&str> = cl.iter().map(String::as_str).collect();
            let title = if plan.axes.len() > 2 {
                "Validation mean landing error (°), mean over the other swept keys"
            } else {
                "Validation mean landing error (°)"
            };
            written.extend(heatmap(
                title,
                &rl,
                &cl,
                &values,
                &dir.join(HEATMAP_FIGURE),
            )?);
        }
    }
    Ok(written)
}
