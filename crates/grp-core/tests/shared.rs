//! Learners segmented together (`SharedTrainer`): two targets over the same inputs, each
//! changing its law at a moment the other does not see. Alone, each learner keeps the one
//! boundary its own target shows; together, both keep both, and switch at the same steps.

mod common;

use std::ops::ControlFlow;

use grp_core::{
    Grp, GrpConfig, LayerValues, ReferenceRule, ResponsibilityRule, Sequence, SharedTrainer,
    Trainer, train,
};

/// Sequences of T steps over x = [a sin(πs), v⁺, v⁻, 1] (v the rate of change, s = t/T).
/// Target A changes its law at the peak (v < 0), target B when x0 first exceeds 0.87 a (about a third of the way); the
/// three-part truth is 0 before B's change, 1 until the peak, 2 after it.
fn two_laws(count: usize, len: usize) -> (Vec<Sequence>, Vec<Sequence>, Vec<u8>) {
    let (mut a_seqs, mut b_seqs, mut truth) = (Vec::new(), Vec::new(), Vec::new());
    for q in 0..count {
        let amp = 0.6 + 0.1 * q as f64;
        let (mut x, mut ta, mut tb) = (Vec::new(), Vec::new(), Vec::new());
        let mut b_changed = false;
        for t in 0..len {
            let s = t as f64 / len as f64;
            let x0 = amp * (std::f64::consts::PI * s).sin();
            let v = amp * (std::f64::consts::PI * s).cos();
            x.extend([x0, v.max(0.0), (-v).max(0.0), 1.0]);
            let peak = v < 0.0;
            b_changed |= x0 > 0.87 * amp;
            // A little deterministic noise: neither learner fits exactly.
            let noise = 0.5 * ((t * 7 + q * 13) as f64).sin();
            ta.push(noise + if peak { -30.0 * x0 + 10.0 } else { 40.0 * x0 });
            tb.push(
                noise
                    + if b_changed {
                        -20.0 * x0 + 25.0
                    } else {
                        30.0 * x0
                    },
            );
            truth.push(if peak { 2 } else { u8::from(b_changed) });
        }
        a_seqs.push(Sequence {
            inputs: x.clone(),
            targets: ta,
        });
        b_seqs.push(Sequence {
            inputs: x,
            targets: tb,
        });
    }
    (a_seqs, b_seqs, truth)
}

fn cfg() -> GrpConfig {
    GrpConfig {
        layers: 3,
        inputs: 4,
        mu: 3e-2,
        mu_rp: 3e-2,
        episodes: 300,
        segment_every: 20,
        merge_tolerance: 0.01,
        reference: ReferenceRule::Segments,
        responsibility: ResponsibilityRule::Latched,
        ..GrpConfig::default()
    }
}

/// Trains the trainers together for the configuration's episodes, then calibrates.
fn together(trainers: Vec<Trainer>) -> (SharedTrainer, Vec<Grp>) {
    let mut shared = SharedTrainer::new(trainers).unwrap();
    for _ in 0..cfg().episodes {
        for t in shared.trainers_mut() {
            t.run_episode().unwrap();
        }
        shared.after_episode().unwrap();
    }
    shared.calibrate_switches().unwrap();
    let models = shared.clone().into_models();
    (shared, models)
}

#[test]
fn one_learner_alone_is_trained_as_by_train() {
    let (a, _, _) = two_laws(4, 100);
    let c = common::cfg(cfg());
    let alone = train(&c, &a, 3, &mut |_| ControlFlow::Continue(()))
        .unwrap()
        .model;
    let (_, models) = together(vec![Trainer::new(&c, &a, 3).unwrap()]);
    assert_eq!(
        models[0], alone,
        "weight 1, the same segmentation and merges"
    );
}

#[test]
fn learners_together_keep_every_boundary_and_switch_together() {
    let (a, b, truth) = two_laws(4, 100);
    let c = common::cfg(cfg());
    let alone = |data: &[Sequence]| {
        train(&c, data, 3, &mut |_| ControlFlow::Continue(()))
            .unwrap()
            .model
    };
    // Alone, each target needs two layers: the third is retired.
    assert_eq!(alone(&a).live_layers(), 2);
    assert_eq!(alone(&b).live_layers(), 2);

    let (shared, models) = together(vec![
        Trainer::new(&c, &a, 3).unwrap(),
        Trainer::new(&c, &b, 4).unwrap(),
    ]);
    let labels = shared.trainers()[0].labels();
    assert_eq!(labels, shared.trainers()[1].labels());
    let agree = labels.iter().zip(&truth).filter(|(l, t)| l == t).count();
    assert!(
        agree * 100 >= 95 * truth.len(),
        "the shared segments agree with the three parts on {agree} of {} steps",
        truth.len()
    );
    for model in &models {
        assert_eq!(model.live_layers(), 3);
    }
    for k in 1..3 {
        assert_eq!(
            models[0].rp_weights(k),
            models[1].rp_weights(k),
            "detector {k}"
        );
        assert_eq!(models[0].rp_bias(k), models[1].rp_bias(k), "detector {k}");
    }
    // At run time both latch the same layer at every step, and the part it stands for.
    let (mut va, mut vb) = (
        LayerValues::for_model(&models[0]),
        LayerValues::for_model(&models[1]),
    );
    let mut right = 0;
    let mut i = 0;
    for seq in &a {
        va.reset();
        vb.reset();
        for x in seq.inputs.chunks_exact(4) {
            models[0].forward(x, &mut va).unwrap();
            models[1].forward(x, &mut vb).unwrap();
            assert_eq!(va.latched, vb.latched);
            right += usize::from(va.latched == usize::from(truth[i]));
            i += 1;
        }
    }
    assert!(
        right * 100 >= 95 * truth.len(),
        "latched on the right part at {right} of {} steps",
        truth.len()
    );
}

#[test]
fn learners_that_differ_are_refused_naming_the_setting() {
    let (a, b, _) = two_laws(2, 50);
    let c = common::cfg(cfg());
    let other = common::cfg(GrpConfig { layers: 2, ..cfg() });
    let err = SharedTrainer::new(vec![
        Trainer::new(&c, &a, 3).unwrap(),
        Trainer::new(&other, &b, 4).unwrap(),
    ])
    .unwrap_err()
    .to_string();
    assert!(err.contains("`layers` = 3 and 2"), "{err}");
    let longer = common::cfg(GrpConfig {
        split_refit_episodes: 800,
        ..cfg()
    });
    let err = SharedTrainer::new(vec![
        Trainer::new(&c, &a, 3).unwrap(),
        Trainer::new(&longer, &b, 4).unwrap(),
    ])
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("`split_refit_episodes` = 200 and 800"),
        "{err}"
    );
    let per_step = common::cfg(GrpConfig {
        reference: ReferenceRule::PerStep,
        responsibility: ResponsibilityRule::Softmax,
        ..cfg()
    });
    let err = SharedTrainer::new(vec![Trainer::new(&per_step, &a, 3).unwrap()])
        .unwrap_err()
        .to_string();
    assert!(err.contains("segments"), "{err}");
    let (short, _, _) = two_laws(2, 40);
    let err = SharedTrainer::new(vec![
        Trainer::new(&c, &a, 3).unwrap(),
        Trainer::new(&c, &short, 4).unwrap(),
    ])
    .unwrap_err()
    .to_string();
    assert!(err.contains("same demonstrations"), "{err}");
}

/// `train_shared_observed` trains the same models as `train_shared`, bit for bit, and reports
/// each stage that runs — the merge and the split after the last segmentation, the calibration
/// after the last episode — once, in that order, each started before it advances and finished
/// last; the split's work is what it said it would be.
#[test]
fn observing_the_stages_changes_nothing_and_reports_each_once_in_order() {
    use grp_core::{Stage, StageEvent, StageStep, train_shared, train_shared_observed};
    let (a, b, _) = two_laws(6, 80);
    // Four layers for three laws: the merge retires one, which the split may take.
    let c = GrpConfig {
        layers: 4,
        split_tolerance: 0.03,
        split_refit_episodes: 30,
        ..cfg()
    }
    .validate()
    .unwrap();
    let go = &mut |_: &[grp_core::EpisodeMetrics]| ControlFlow::Continue(());
    let data = [a, b];
    let plain = train_shared(&[&c, &c], &data, &[1, 2], go).unwrap();
    let events = std::sync::Mutex::new(Vec::<StageEvent>::new());
    let observe = |e: StageEvent| events.lock().unwrap().push(e);
    let seen = train_shared_observed(&[&c, &c], &data, &[1, 2], go, &observe).unwrap();
    for (p, s) in plain.iter().zip(&seen) {
        assert_eq!(p.model.content_hash(), s.model.content_hash());
    }
    let events = events.into_inner().unwrap();
    let mut order = Vec::new();
    for stage in [Stage::Merge, Stage::Split, Stage::Calibration] {
        let mine: Vec<(usize, &StageEvent)> = (events.iter().enumerate())
            .filter(|(_, e)| e.stage == stage)
            .collect();
        assert!(mine.len() >= 2, "{stage:?}: {events:?}");
        let StageStep::Started { work } = mine[0].1.step else {
            panic!("{stage:?} does not start first: {events:?}")
        };
        assert!(
            matches!(mine.last().unwrap().1.step, StageStep::Finished { .. }),
            "{stage:?} does not finish last: {events:?}"
        );
        let done: u64 = (mine.iter())
            .map(|(_, e)| match e.step {
                StageStep::Advanced { by } => by,
                _ => 0,
            })
            .sum();
        if stage == Stage::Split {
            assert_eq!(work, Some(done), "{events:?}");
        }
        order.push((mine[0].0, mine.last().unwrap().0));
    }
    assert!(
        order.windows(2).all(|w| w[0].1 < w[1].0),
        "stages overlap or run out of order: {events:?}"
    );
}
