//! From trained models to [`Results`]: arg-max layers, active layers, switches, modularity
//! against the target controller's phases, and the closed-loop evaluations.

use super::*;

/// The arg-max layer (0-based; ties to the lower layer) of each step.
pub fn argmax_layers(values: &[LayerValues]) -> Vec<usize> {
    values
        .iter()
        .map(|v| {
            let mut best = 0;
            for (k, &p) in v.responsibility.iter().enumerate() {
                if p > v.responsibility[best] {
                    best = k;
                }
            }
            best
        })
        .collect()
}

/// Steps each layer is the arg-max.
pub(super) fn argmax_steps(argmax: &[usize], m: usize) -> Vec<usize> {
    md::label_steps(argmax, m)
}

/// The smallest number of steps that last at least `ms` milliseconds.
pub fn min_steps(ms: f64, dt_s: f64) -> usize {
    ((ms * 1e-3 / dt_s) - 1e-9).ceil().max(1.0) as usize
}

/// Active layers (1-based) of one swing: arg-max for at least `min_steps` steps.
pub fn active_layers(argmax: &[usize], m: usize, min_steps: usize) -> Vec<usize> {
    md::active_labels(argmax, m, min_steps)
        .into_iter()
        .map(|k| k + 1)
        .collect()
}

/// The target controller's phase at each step of each swing, as labels 0..[`PHASES`].
pub fn phase_labels(swings: &[Swing]) -> Result<Vec<Vec<usize>>, ReproduceError> {
    swings
        .iter()
        .enumerate()
        .map(|(swing, s)| {
            s.phases
                .iter()
                .enumerate()
                .map(|(step, &phase)| {
                    if (1..=PHASES as u8).contains(&phase) {
                        Ok(usize::from(phase - 1))
                    } else {
                        Err(ReproduceError::Phase { swing, step, phase })
                    }
                })
                .collect()
        })
        .collect()
}

/// The agreement of per-swing labels in `0..n_labels` with per-swing phase labels
/// ([`phase_labels`]), pooled over all steps (see [`Modularity`]).
pub fn modularity_of(
    labels: &[Vec<usize>],
    n_labels: usize,
    phases: &[Vec<usize>],
    min_steps: usize,
) -> Result<Modularity, ModularityError> {
    let pooled: Vec<usize> = labels.iter().flatten().copied().collect();
    let pooled_phases: Vec<usize> = phases.iter().flatten().copied().collect();
    if labels.len() != phases.len() {
        return Err(ModularityError::LengthMismatch {
            a: labels.len(),
            b: phases.len(),
        });
    }
    let n = md::contingency(&pooled, &pooled_phases, n_labels, PHASES)?;
    let total = pooled.len().max(1) as f64;
    let switches: Vec<usize> = labels.iter().map(|l| md::switches(l)).collect();
    let active: Vec<usize> = labels
        .iter()
        .map(|l| md::active_labels(l, n_labels, min_steps).len())
        .collect();
    let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len().max(1) as f64;
    Ok(Modularity {
        nmi: md::nmi(&n),
        ari: md::ari(&n),
        contingency: n
            .iter()
            .map(|r| r.iter().map(|&c| c as f64 / total).collect())
            .collect(),
        mean_switches_per_swing: mean(&switches),
        mean_active_layers_per_swing: mean(&active),
        switches_per_swing: switches,
        active_layers_per_swing: active,
    })
}

/// The reference partitions of the test swings and their agreement with the phases.
pub fn modularity_reference(
    swings: &[Swing],
    phases: &[Vec<usize>],
    min_steps: usize,
) -> Result<ModularityReference, ModularityError> {
    let bins: Vec<Vec<usize>> = swings
        .iter()
        .map(|s| md::equal_time_bins(s.len(), PHASES))
        .collect();
    let dim = swingleg_sim::N_FEATURES;
    let mut data: Vec<f64> = swings
        .iter()
        .flat_map(|s| s.features.iter().flatten().copied())
        .collect();
    md::standardise(&mut data, dim);
    let flat = md::kmeans(&data, dim, PHASES, KMEANS_RESTARTS, KMEANS_SEED)?;
    let mut rest = flat.as_slice();
    let km: Vec<Vec<usize>> = swings
        .iter()
        .map(|s| {
            let (a, b) = rest.split_at(s.len());
            rest = b;
            a.to_vec()
        })
        .collect();
    Ok(ModularityReference {
        phases: modularity_of(phases, PHASES, phases, min_steps)?,
        time_bins: modularity_of(&bins, PHASES, phases, min_steps)?,
        kmeans: modularity_of(&km, PHASES, phases, min_steps)?,
        kmeans_seed: KMEANS_SEED,
        kmeans_restarts: KMEANS_RESTARTS,
    })
}

/// Times (s) of the steps whose arg-max layer differs from the previous step's.
pub fn switch_times(argmax: &[usize], t_s: &[f64]) -> Vec<f64> {
    (1..argmax.len())
        .filter(|&i| argmax[i] != argmax[i - 1])
        .map(|i| t_s[i])
        .collect()
}

/// Switches of `a` with a switch of `b` at most `tol_s` away.
pub fn matched_switches(a: &[f64], b: &[f64], tol_s: f64) -> usize {
    a.iter()
        .filter(|&&t| b.iter().any(|&u| (t - u).abs() <= tol_s + 1e-12))
        .count()
}

pub(super) fn rms(data: &[grp_core::Sequence]) -> f64 {
    let (mut sq, mut n) = (0.0, 0usize);
    for s in data {
        for t in &s.targets {
            sq += t * t;
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { (sq / n as f64).sqrt() }
}

/// Runs every experiment: demonstrations, the six trainings, the analyses and the closed-loop
/// evaluations. `observer(i, metrics)` follows training configuration `i` and may stop it, in
/// which case the whole study stops with [`ReproduceError::Stopped`], which holds the models
/// of the learners that finished.
pub fn run_study(
    plan: &Plan,
    observer: &(dyn Fn(usize, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Result<Study, ReproduceError> {
    run_study_observed(plan, observer, &|_| {})
}

/// [`run_study`] telling `step` the name of each step after the training as it starts
/// (`"test swings"`, `"analysis"`, then `"recipe <name>"` for each recipe's closed-loop
/// evaluation), for progress displays (the same study).
pub fn run_study_observed(
    plan: &Plan,
    observer: &(dyn Fn(usize, &EpisodeMetrics) -> ControlFlow<()> + Sync),
    step: &(dyn Fn(&str) + Sync),
) -> Result<Study, ReproduceError> {
    let sc = &plan.run.scenario;
    let demos = Demonstrations::generate(sc, &sc.training_set())?;
    let (outcomes, train_seconds): (Vec<_>, Vec<_>) =
        train_all(plan, &demos, observer).into_iter().unzip();
    if outcomes.iter().any(|o| {
        o.as_ref().is_ok_and(|o| o.stopped_early) || matches!(o, Err(JobError::Interrupted))
    }) {
        let (mut finished, mut stopped) = (Vec::new(), Vec::new());
        for (e, o) in plan.learners().iter().zip(outcomes) {
            match o {
                Ok(o) if !o.stopped_early => finished.push((e.name.clone(), o.model)),
                _ => stopped.push(e.name.clone()),
            }
        }
        return Err(ReproduceError::Stopped { finished, stopped });
    }
    step("test swings");
    let test = Demonstrations::generate(sc, &sc.test_set())?;
    let mut outcomes = outcomes;
    let recipe_outcomes = outcomes.split_off(plan.experiments.len());
    step("analysis");
    let mut study = analyse(plan, &demos, test.swings, outcomes)?;
    study.train_seconds = train_seconds;
    let phases = phase_labels(&study.test_swings)?;
    let cx = crate::recipes::Context {
        scenario: sc,
        demos: &demos,
        sets: &closed_loop_sets(plan),
        test_swings: &study.test_swings,
        phases: &phases,
        min_steps: min_steps(study.results.criteria.active_min_ms, sc.dt_s()),
    };
    let mut it = recipe_outcomes.into_iter();
    for recipe in &plan.recipes {
        let mut next = || match it.next() {
            Some(Ok(o)) => Ok(o.model),
            Some(Err(e)) => Err(e.to_string()),
            None => Err("not trained".to_string()),
        };
        let (hip, knee) = (next(), next());
        step(&format!("recipe {}", recipe.name));
        let r = crate::recipes::evaluate(recipe, hip, knee, &cx)?;
        study.results.recipes.push(r);
    }
    study.results.claims = claims(&study.results);
    Ok(study)
}

/// The closed-loop sets of a plan: (name, seed, initial conditions) for the validation swings
/// (when the scenario has them), the test swings and the extra test swings (when asked for).
pub fn closed_loop_sets(plan: &Plan) -> Vec<(&'static str, u64, Vec<InitialCondition>)> {
    let sc = &plan.run.scenario;
    let mut sets = Vec::new();
    if sc.config().validation_swings > 0 {
        sets.push((
            "validation",
            sc.config().validation_seed,
            sc.validation_set(),
        ));
    }
    sets.push(("test", sc.config().test_seed, sc.test_set()));
    if plan.extra_test_swings > 0 {
        let ics = sample_initial_conditions(sc, plan.extra_test_swings, plan.extra_test_seed);
        sets.push(("extra", plan.extra_test_seed, ics));
    }
    sets
}

/// The smallest responsibility each of the `layers` layers reaches over all steps of `along`.
pub(super) fn responsibility_min(along: &[Vec<LayerValues>], layers: usize) -> Vec<f64> {
    let mut pi_min = vec![f64::INFINITY; layers];
    for v in along.iter().flatten() {
        for (m, p) in pi_min.iter_mut().zip(&v.responsibility) {
            *m = m.min(*p);
        }
    }
    pi_min
}

/// The active layers of a model along the test swings, from each swing's arg-max layers:
/// per swing, how many swings have each count, which layers are active on any swing, and the
/// figure swing's layers and arg-max time per layer (ms at step `dt_s`).
pub(super) fn active_layers_of(
    argmax: &[Vec<usize>],
    layers: usize,
    min_active: usize,
    dt_s: f64,
    figure_swing: usize,
) -> ActiveLayers {
    let per_swing: Vec<Vec<usize>> = argmax
        .iter()
        .map(|a| active_layers(a, layers, min_active))
        .collect();
    let count_per_swing: Vec<usize> = per_swing.iter().map(Vec::len).collect();
    let mut swings_by_count = vec![0; layers + 1];
    for &c in &count_per_swing {
        swings_by_count[c] += 1;
    }
    let mut on_any: Vec<usize> = per_swing.iter().flatten().copied().collect();
    on_any.sort_unstable();
    on_any.dedup();
    let figure = per_swing.get(figure_swing).cloned().unwrap_or_default();
    let figure_ms = argmax
        .get(figure_swing)
        .map(|a| {
            argmax_steps(a, layers)
                .iter()
                .map(|&s| s as f64 * dt_s * 1e3)
                .collect()
        })
        .unwrap_or_default();
    ActiveLayers {
        figure_swing_count: figure.len(),
        figure_swing: figure,
        count_per_swing,
        per_swing,
        on_any_swing: on_any,
        swings_by_count,
        figure_swing_argmax_ms: figure_ms,
    }
}

/// The analyses of [`run_study`] once the models are trained.
pub fn analyse(
    plan: &Plan,
    demos: &Demonstrations,
    test_swings: Vec<Swing>,
    outcomes: Vec<Result<grp_core::TrainOutcome, JobError>>,
) -> Result<Study, ReproduceError> {
    let sc = &plan.run.scenario;
    let criteria = Criteria::default();
    let paper = Paper::default();
    let figure_swing = FIGURE_SWING;
    let seqs = PerJoint {
        hip: demos.sequences(Joint::Hip),
        knee: demos.sequences(Joint::Knee),
    };
    let test_seqs = Demonstrations {
        swings: test_swings.clone(),
    };
    let test_seqs = PerJoint {
        hip: test_seqs.sequences(Joint::Hip),
        knee: test_seqs.sequences(Joint::Knee),
    };
    let data = DataSummary {
        training_swings: demos.swings.len(),
        training_samples: seqs.hip.iter().map(|s| s.len()).sum(),
        training_seed: sc.config().train_seed,
        test_swings: test_swings.len(),
        test_seed: sc.config().test_seed,
        validation_swings: sc.config().validation_swings,
        validation_seed: sc.config().validation_seed,
        dt_s: sc.dt_s(),
        target_rms_nm: PerJoint {
            hip: rms(&seqs.hip),
            knee: rms(&seqs.knee),
        },
        figure_swing,
    };
    let min_active = min_steps(criteria.active_min_ms, sc.dt_s());
    let phases = phase_labels(&test_swings)?;
    let modularity_reference = modularity_reference(&test_swings, &phases, min_active)?;

    let mut configurations = Vec::new();
    let mut models = Vec::new();
    let mut along_all = Vec::new();
    for (e, outcome) in plan.experiments.iter().zip(outcomes) {
        let layers = e.config.config().layers;
        let mut entry = ConfigResult {
            name: e.name.clone(),
            joint: e.joint,
            layers,
            seed: e.seed,
            error: None,
            trained: None,
            modularity: None,
        };
        let outcome = match outcome {
            Ok(o) => o,
            Err(err) => {
                entry.error = Some(err.to_string());
                configurations.push(entry);
                models.push(None);
                along_all.push(Vec::new());
                continue;
            }
        };
        let model = outcome.model;
        let (train_data, test_data, target_rms) = match e.joint {
            Joint::Hip => (&seqs.hip, &test_seqs.hip, data.target_rms_nm.hip),
            Joint::Knee => (&seqs.knee, &test_seqs.knee, data.target_rms_nm.knee),
        };
        let model_err = |swing: usize| {
            let name = e.name.clone();
            move |source| ReproduceError::Model {
                name,
                swing,
                source: Box::new(source),
            }
        };
        let fit = grp_core::fit_report(&model, train_data).map_err(model_err(0))?;
        let test_fit = grp_core::fit_report(&model, test_data).map_err(model_err(0))?;
        let along = test_swings
            .iter()
            .enumerate()
            .map(|(i, s)| values_along(&model, s).map_err(model_err(i)))
            .collect::<Result<Vec<_>, _>>()?;
        let pi_min = responsibility_min(&along, layers);
        let argmax: Vec<Vec<usize>> = along.iter().map(|a| argmax_layers(a)).collect();
        entry.modularity = Some(modularity_of(&argmax, layers, &phases, min_active)?);
        let active = active_layers_of(&argmax, layers, min_active, sc.dt_s(), figure_swing);
        let switch_times_s = argmax
            .iter()
            .zip(&test_swings)
            .map(|(a, s)| switch_times(a, &s.t_s))
            .collect();
        let last_episode =
            outcome.history.last().cloned().ok_or_else(|| {
                ReproduceError::Options(format!("{}: no episode was run", e.name))
            })?;
        entry.trained = Some(Trained {
            model_file: format!("models/{}.json", e.name),
            model_hash: model.content_hash(),
            episodes: model.episodes_trained(),
            gamma_final: model.gamma(),
            last_episode,
            rmse_over_target_rms: fit.rmse / target_rms,
            fit,
            test_fit,
            test_responsibility_min: pi_min,
            active,
            switch_times_s,
        });
        configurations.push(entry);
        models.push(Some(model));
        along_all.push(along);
    }

    let trained_at = |joint, layers| {
        plan.index(joint, layers)
            .and_then(|i| configurations[i].trained.as_ref().map(|t| (i, t)))
    };
    let switching = match (
        trained_at(Joint::Knee, SWITCH_PAIR.0),
        trained_at(Joint::Knee, SWITCH_PAIR.1),
    ) {
        (Some((ia, a)), Some((ib, b))) => {
            let tol = criteria.switch_tolerance_ms * 1e-3;
            let (mut matched, mut total) = (0, 0);
            for (sa, sb) in a.switch_times_s.iter().zip(&b.switch_times_s) {
                matched += matched_switches(sa, sb, tol) + matched_switches(sb, sa, tol);
                total += sa.len() + sb.len();
            }
            let fa = a
                .switch_times_s
                .get(figure_swing)
                .cloned()
                .unwrap_or_default();
            let fb = b
                .switch_times_s
                .get(figure_swing)
                .cloned()
                .unwrap_or_default();
            Some(SwitchComparison {
                a: configurations[ia].name.clone(),
                b: configurations[ib].name.clone(),
                figure_swing_matched: matched_switches(&fa, &fb, tol)
                    + matched_switches(&fb, &fa, tol),
                figure_swing_total: fa.len() + fb.len(),
                figure_swing_a_s: fa,
                figure_swing_b_s: fb,
                matched,
                total,
                fraction: (total > 0).then(|| matched as f64 / total as f64),
            })
        }
        _ => None,
    };

    let (hip_i, knee_i) = (
        plan.index(Joint::Hip, CLOSED_LOOP_LAYERS.0),
        plan.index(Joint::Knee, CLOSED_LOOP_LAYERS.1),
    );
    let pair = match (
        hip_i.and_then(|i| models[i].clone()),
        knee_i.and_then(|i| models[i].clone()),
    ) {
        (Some(hip), Some(knee)) => Some(ModelPair {
            scenario: plan.run.config.scenario.clone(),
            hip,
            knee,
        }),
        _ => None,
    };
    let sets = closed_loop_sets(plan);
    let set_of = |name: &str, seed: u64, swings: usize, report: EvalReport| ClosedLoopSet {
        set: name.to_string(),
        seed,
        swings,
        report,
    };
    let (closed_loop, evaluation) = match &pair {
        None => (None, None),
        Some(pair) => {
            let (mut validation, mut test, mut extra, mut test_eval) = (None, None, None, None);
            for (name, seed, ics) in &sets {
                let ev = evaluate(sc, &pair.hip, &pair.knee, ics)?;
                let set = Some(set_of(name, *seed, ics.len(), ev.report.clone()));
                match *name {
                    "validation" => validation = set,
                    "test" => {
                        test = set;
                        test_eval = Some(ev);
                    }
                    _ => extra = set,
                }
            }
            let cl = ClosedLoop {
                hip: experiment_name(Joint::Hip, CLOSED_LOOP_LAYERS.0),
                knee: experiment_name(Joint::Knee, CLOSED_LOOP_LAYERS.1),
                model_hash: pair.content_hash(),
                validation,
                test: test.expect("the test set is always evaluated"),
                extra,
            };
            (Some(cl), test_eval)
        }
    };
    let bc = LinearBc::fit(demos)?;
    let bc_fit = demos
        .swings
        .iter()
        .map(|s| bc.torques_along(s))
        .collect::<Result<Vec<_>, _>>()?;
    let training_fit = TorqueFit::of(
        demos
            .swings
            .iter()
            .zip(&bc_fit)
            .map(|(s, p)| (s, p.as_slice())),
    );
    let (mut validation, mut test, mut extra) = (None, None, None);
    for (name, seed, ics) in &sets {
        let (_, report) = evaluate_with(sc, ics, || &bc, |s| bc.torques_along(s))?;
        let set = Some(set_of(name, *seed, ics.len(), report));
        match *name {
            "validation" => validation = set,
            "test" => test = set,
            _ => extra = set,
        }
    }
    let linear_bc = LinearBcResults {
        weights: bc.clone(),
        training_fit,
        validation,
        test: test.expect("the test set is always evaluated"),
        extra,
    };

    let mut results = Results {
        format: RESULTS_FORMAT.to_string(),
        format_version: RESULTS_FORMAT_VERSION,
        grp_version: env!("CARGO_PKG_VERSION").to_string(),
        run_config: plan.run.config.clone(),
        criteria,
        paper,
        data,
        configurations,
        switching,
        closed_loop,
        modularity_reference,
        linear_bc,
        recipes: Vec::new(),
        claims: Vec::new(),
    };
    results.claims = claims(&results);
    Ok(Study {
        results,
        models,
        test_swings,
        along: along_all,
        closed_loop_pair: pair,
        closed_loop: evaluation,
        train_seconds: Vec::new(),
    })
}
