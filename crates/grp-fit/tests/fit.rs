//! `fit` end to end on synthetic demonstrations whose answer is known.

use std::ops::ControlFlow;

use grp_fit::{Demos, Episode, FitConfig, FitModel, fit};

/// Episodes of a point (p, v) that moves from p < 0 to p > 0; the action follows one law while
/// p < 0 and another after (labels 0 and 1). Signed raw inputs; two outputs.
fn two_regimes(episodes: usize) -> Demos {
    let eps = (0..episodes)
        .map(|e| {
            let (p0, v) = (-1.0 - 0.05 * e as f64, 0.8 + 0.03 * e as f64);
            let (mut obs, mut act, mut labels) = (Vec::new(), Vec::new(), Vec::new());
            for t in 0..60 {
                let p = p0 + v * 0.05 * t as f64;
                obs.extend([p, v]);
                let (a0, a1, l) = if p < 0.0 {
                    (-2.0 * p + 0.5 * v, 1.0 - p, 0)
                } else {
                    (-0.5 - p, 0.3 * v, 1)
                };
                act.extend([a0, a1]);
                labels.push(l);
            }
            Episode {
                observations: obs,
                actions: act,
                labels: Some(labels),
            }
        })
        .collect();
    let names = |s: &[&str]| s.iter().map(|s| s.to_string()).collect();
    Demos::new(names(&["p", "v"]), names(&["a", "b"]), eps).unwrap()
}

fn quick() -> FitConfig {
    FitConfig {
        episodes: 300,
        refit_episodes: 100,
        ..FitConfig::default()
    }
}

fn go(demos: &Demos, cfg: &FitConfig, seed: u64) -> grp_fit::Fitted {
    fit(demos, cfg, seed, &mut |_| ControlFlow::Continue(())).unwrap()
}

#[test]
fn two_regimes_are_recovered_as_two_layers_from_raw_signed_inputs() {
    let demos = two_regimes(8);
    let fitted = go(&demos, &quick(), 1);
    let r = &fitted.report;
    // p and v: p has both signs (two parts), v only positive (one), and the constant.
    assert_eq!(r.inputs, 4);
    assert_eq!(r.live_layers, 2, "{r:?}");
    let m = r.modularity.as_ref().expect("labelled demonstrations");
    assert!(m.nmi > 0.9 && m.ari > 0.9, "{m:?}");
    for o in &r.outputs {
        assert!(o.relative_rmse < 0.1, "{o:?}");
    }
    // The layers start at 0 and advance once per episode, near the true switch.
    for (e, ep) in r.episodes.iter().enumerate() {
        let truth = demos.episodes()[e].labels.as_ref().unwrap();
        let ours = &ep.layers;
        let first = |v: &[usize]| v.iter().position(|&l| l == 1);
        let t: Vec<usize> = truth.iter().map(|&l| l as usize).collect();
        let (a, b) = (first(ours).unwrap(), first(&t).unwrap());
        assert!(a.abs_diff(b) <= 2, "episode {e}: switch at {a}, truth {b}");
    }
}

#[test]
fn the_model_file_round_trips_and_the_policy_replays_the_report() {
    let demos = two_regimes(4);
    let cfg = FitConfig {
        episodes: 60,
        ..quick()
    };
    let fitted = go(&demos, &cfg, 7);
    let text = fitted.model.to_json();
    let back = FitModel::from_json(&text).unwrap();
    assert_eq!(back, fitted.model);
    assert_eq!(back.to_json(), text);
    // Stepping the loaded model's policy gives the report's layers, and actions that are the
    // same bits as the fitted model's.
    let (mut p, mut q) = (fitted.model.policy().unwrap(), back.policy().unwrap());
    for (e, ep) in demos.episodes().iter().enumerate() {
        p.reset();
        q.reset();
        for (t, obs) in ep.observations.chunks_exact(2).enumerate() {
            let a = p.step(obs).unwrap().to_vec();
            let b = q.step(obs).unwrap().to_vec();
            assert_eq!(a, b);
            assert_eq!(p.layer(), fitted.report.episodes[e].layers[t]);
        }
    }
    // A damaged file is refused with the reason.
    let edited = text.replacen("\"constant\": true", "\"constant\": false", 1);
    let err = FitModel::from_json(&edited).unwrap_err().to_string();
    assert!(err.contains("inputs") || err.contains("hash"), "{err}");
    let err = FitModel::from_json("{\"format\": \"grp-model\"}")
        .unwrap_err()
        .to_string();
    assert!(err.contains("not a `grp fit` model file"), "{err}");
    // A bad observation is an error, not a panic.
    assert!(
        p.step(&[f64::NAN, 0.0])
            .unwrap_err()
            .to_string()
            .contains("NaN")
    );
    assert!(p.step(&[0.0]).unwrap_err().to_string().contains("1 value"));
}

#[test]
fn one_seed_one_model_whatever_the_thread_count() {
    let demos = two_regimes(3);
    let cfg = FitConfig {
        episodes: 60,
        ..quick()
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| go(&demos, &cfg, 3).model.content_hash())
    };
    assert_eq!(run(1), run(2));
    assert_ne!(run(1), go(&demos, &cfg, 4).model.content_hash());
}

#[test]
fn a_one_dimensional_action_and_an_early_stop() {
    let demos = two_regimes(3);
    let one: Vec<Episode> = demos
        .episodes()
        .iter()
        .map(|e| Episode {
            actions: e.actions.iter().step_by(2).copied().collect(),
            ..e.clone()
        })
        .collect();
    let demos = Demos::unnamed(2, 1, one).unwrap();
    let mut seen = 0;
    let fitted = fit(&demos, &quick(), 1, &mut |p| {
        seen = p.done;
        if p.done == 10 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert!(fitted.stopped_early);
    assert_eq!((seen, fitted.report.episodes_trained), (10, 10));
    assert_eq!(fitted.report.outputs.len(), 1);
}

/// Episodes of `a = clip(3 p, −1, 1)` over p ∈ [−1, 1]: an action clipped on a third of its
/// rows at each bound.
fn clipped(episodes: usize) -> Demos {
    let eps = (0..episodes)
        .map(|e| {
            let (mut obs, mut act) = (Vec::new(), Vec::new());
            for t in 0..40 {
                let p = -1.0 + 2.0 * t as f64 / 39.0 + 0.01 * e as f64;
                obs.extend([p, 0.5]);
                act.push((3.0 * p).clamp(-1.0, 1.0));
            }
            Episode {
                observations: obs,
                actions: act,
                labels: None,
            }
        })
        .collect();
    let names = |s: &[&str]| s.iter().map(|s| s.to_string()).collect();
    Demos::new(names(&["p", "c"]), names(&["a"]), eps).unwrap()
}

/// A clipped action is fitted through its clip: with `saturation` (the default) one layer's
/// `3 p` fits it, the bounds being ±1 (the policy clamps there); without, the same layer must
/// bend to the clip and fits it several times worse. An action that reaches its largest
/// magnitude on one row only is not saturated.
#[test]
fn a_saturated_action_is_fitted_through_its_clip() {
    let demos = clipped(6);
    let one = FitConfig {
        layers: 1,
        ..quick()
    };
    let on = go(&demos, &one, 3);
    let c = on.model.outputs[0].config();
    assert_eq!((c.target_min, c.target_max), (Some(-1.0), Some(1.0)));
    let off = go(
        &demos,
        &FitConfig {
            saturation: false,
            ..one
        },
        3,
    );
    let c = off.model.outputs[0].config();
    assert_eq!((c.target_min, c.target_max), (None, None));
    let (e_on, e_off) = (
        on.report.outputs[0].relative_rmse,
        off.report.outputs[0].relative_rmse,
    );
    assert!(
        e_on < 0.05 && e_on * 3.0 < e_off,
        "with {e_on}, without {e_off}"
    );
    let smooth = go(
        &two_regimes(4),
        &FitConfig {
            episodes: 20,
            ..quick()
        },
        1,
    );
    for g in &smooth.model.outputs {
        assert_eq!((g.config().target_min, g.config().target_max), (None, None));
    }
}
