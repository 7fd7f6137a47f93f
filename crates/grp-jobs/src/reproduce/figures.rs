//! The figures of a reproduction, and writing every output of a study.

use super::*;

pub(super) fn torque_panels(study: &Study, plan: &Plan, joint: Joint, swing: usize) -> Vec<Panel> {
    let s = &study.test_swings[swing];
    let target: Vec<f64> = s
        .torques
        .iter()
        .map(|t| match joint {
            Joint::Hip => t.hip_nm,
            Joint::Knee => t.knee_nm,
        })
        .collect();
    let mut panels = Vec::new();
    for (i, e) in plan.experiments.iter().enumerate() {
        if e.joint != joint {
            continue;
        }
        let m = e.config.config().layers;
        let plural = if m == 1 { "layer" } else { "layers" };
        let Some(along) = study.along[i].get(swing) else {
            panels.push(Panel {
                title: format!("{}, {m} {plural}: training failed", joint.name()),
                y_label: "torque (N·m)".into(),
                series: Vec::new(),
                y_range: None,
            });
            continue;
        };
        panels.push(Panel {
            title: format!("{}, {m} {plural}: torque", joint.name()),
            y_label: "torque (N·m)".into(),
            series: vec![
                Series::new("target", s.t_s.clone(), target.clone()),
                Series::new(
                    "learned (open loop)",
                    s.t_s.clone(),
                    along.iter().map(|v| v.total).collect(),
                )
                .dashed(),
            ],
            y_range: None,
        });
        panels.push(Panel {
            title: format!("{}, {m} {plural}: responsibilities", joint.name()),
            y_label: "π^k".into(),
            series: (0..m)
                .map(|k| {
                    Series::new(
                        format!("π^{}", k + 1),
                        s.t_s.clone(),
                        along.iter().map(|v| v.responsibility[k]).collect(),
                    )
                })
                .collect(),
            y_range: Some((-0.05, 1.05)),
        });
    }
    panels
}

/// Draws the five figures into `dir` (each as SVG and PNG) and returns the files written.
pub fn write_figures(
    dir: &Path,
    plan: &Plan,
    study: &Study,
) -> Result<Vec<PathBuf>, ReproduceError> {
    let mut written = Vec::new();
    let r = &study.results;
    let fs = r.data.figure_swing;
    if !study.test_swings.is_empty() {
        for (joint, stem, fig) in [
            (Joint::Hip, "fig4_hip", "Fig. 4"),
            (Joint::Knee, "fig5_knee", "Fig. 5"),
        ] {
            let f = LineFigure {
                title: format!(
                    "{fig}: {}, test swing {fs}; learned = Σ G^k π^k (open loop)",
                    joint.name()
                ),
                x_label: "time (s)".into(),
                panels: torque_panels(study, plan, joint, fs),
            };
            written.extend(line_figure(&f, &dir.join(stem))?);
        }
    }
    // The target's phase and each multi-layer model's arg-max layer on the figure swing.
    if let Some(sw) = study.test_swings.get(fs) {
        let mut panels = vec![Panel {
            title: "target controller: phase (1 flex, 2 hold, 3 stop, 4 extend)".into(),
            y_label: "phase".into(),
            series: vec![Series::new(
                "phase",
                sw.t_s.clone(),
                sw.phases.iter().map(|&p| f64::from(p)).collect(),
            )],
            y_range: Some((0.5, PHASES as f64 + 0.5)),
        }];
        for (i, e) in plan.experiments.iter().enumerate() {
            let m = e.config.config().layers;
            if m < 2 {
                continue;
            }
            let series = match study.along[i].get(fs) {
                Some(along) => vec![Series::new(
                    "arg-max layer",
                    sw.t_s.clone(),
                    argmax_layers(along)
                        .iter()
                        .map(|&k| (k + 1) as f64)
                        .collect(),
                )],
                None => Vec::new(),
            };
            let nmi = study.results.configurations[i]
                .modularity
                .as_ref()
                .map_or_else(
                    || "training failed".to_string(),
                    |md| format!("NMI {}", three_decimals(md.nmi)),
                );
            panels.push(Panel {
                title: format!("{}: arg-max layer ({nmi} over the test swings)", e.name),
                y_label: "layer".into(),
                series,
                y_range: Some((0.5, m as f64 + 0.5)),
            });
        }
        let f = LineFigure {
            title: format!(
                "Test swing {fs}: target phase and each model's arg-max layer (open loop)"
            ),
            x_label: "time (s)".into(),
            panels,
        };
        written.extend(line_figure(&f, &dir.join("modularity"))?);
    }
    // Fig. 6: the knee-3 model's first responsible layer.
    let knee3 = plan.index(Joint::Knee, CLOSED_LOOP_LAYERS.1);
    let labels: Vec<&str> = FEATURE_NAMES_ASCII.to_vec();
    match knee3.and_then(|i| study.models[i].as_ref().map(|m| (i, m))) {
        Some((i, model)) if model.inputs() == labels.len() => {
            let first = study.along[i]
                .get(fs)
                .and_then(|a| a.first())
                .map(|v| argmax_layers(std::slice::from_ref(v))[0])
                .unwrap_or(0);
            let title = format!(
                "Fig. 6 analogue: knee-{} generator {} weights W_ij (row i, column j)",
                CLOSED_LOOP_LAYERS.1,
                first + 1
            );
            written.extend(heatmap(
                &title,
                &labels,
                &labels,
                &model.generator_weights(first),
                &dir.join("fig6_weights"),
            )?);
        }
        _ => {
            written.extend(line_figure(
                &LineFigure {
                    title: "Fig. 6 analogue: knee-3 model not available (training failed)".into(),
                    x_label: String::new(),
                    panels: Vec::new(),
                },
                &dir.join("fig6_weights"),
            )?);
        }
    }
    // Landing error per test swing.
    let (cats, groups, refs) = match &r.closed_loop {
        Some(cl) => {
            let sw = &cl.test.report.swings;
            let nan = |e: Option<f64>| e.unwrap_or(f64::NAN);
            let mut refs = vec![(
                format!(
                    "paper: learned mean {}°",
                    two_decimals(r.paper.learned_mean_deg)
                ),
                r.paper.learned_mean_deg,
            )];
            if let Some(m) = cl.test.report.learned.mean_deg {
                refs.push((format!("ours: learned mean {}°", two_decimals(m)), m));
            }
            (
                (0..sw.len()).map(|i| i.to_string()).collect::<Vec<_>>(),
                vec![
                    (
                        "target controller".to_string(),
                        sw.iter().map(|s| nan(s.target.error_deg)).collect(),
                    ),
                    (
                        format!("learned ({} + {})", cl.hip, cl.knee),
                        sw.iter().map(|s| nan(s.learned.error_deg)).collect(),
                    ),
                ],
                refs,
            )
        }
        None => (Vec::new(), Vec::new(), Vec::new()),
    };
    written.extend(grouped_bars(
        "Closed-loop landing error per test swing (no bar: no touchdown)",
        "landing error |α_end − α_tgt| (°)",
        &cats,
        &groups,
        &refs,
        &dir.join("landing_error"),
    )?);
    Ok(written)
}

/// Writes `results.json`, `report.md` (rendered from `results.json` as read back), the models
/// and the figures into `dir`.
pub fn write_outputs(dir: &Path, plan: &Plan, study: &Study) -> Result<(), ReproduceError> {
    let json = study.results.to_json();
    let models = dir.join("models");
    std::fs::create_dir_all(&models).map_err(|source| OutputError::Io {
        path: models.clone(),
        source,
    })?;
    for (c, m) in study.results.configurations.iter().zip(&study.models) {
        if let (Some(t), Some(m)) = (&c.trained, m) {
            write_atomic(&dir.join(&t.model_file), m.to_json().as_bytes())?;
        }
    }
    if let Some(pair) = &study.closed_loop_pair {
        write_atomic(&models.join("closed_loop.json"), pair.to_json().as_bytes())?;
    }
    write_atomic(
        &dir.join("config.toml"),
        plan.run.config.to_toml().as_bytes(),
    )?;
    write_atomic(&dir.join("results.json"), json.as_bytes())?;
    let back = Results::from_json(&json)?;
    write_atomic(&dir.join("report.md"), report_markdown(&back).as_bytes())?;
    write_figures(dir, plan, study)?;
    Ok(())
}
