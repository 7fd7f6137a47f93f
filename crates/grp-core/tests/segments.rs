//! Segment references and latched responsibilities on a task that needs memory: the target
//! follows one law while the input rises and another after its peak, for the same input values.
//! A per-step responsibility cannot tell the two apart; the segmentation must find the peak by
//! itself (it is never told), and the latched switch detector must recognise it at run time.

mod common;

use std::ops::ControlFlow;

use grp_core::{
    Grp, GrpConfig, LayerValues, ReferenceRule, ResponsibilityRule, Sequence, Trainer, train,
};

/// Sequences of T steps: x = [a sin(πs), v⁺, v⁻, 1] with v the rate of change, s = t/T; the
/// target is 40·x0 before the peak (regime 0) and −30·x0 + 10 after it (regime 1).
fn rise_and_fall(count: usize, len: usize) -> (Vec<Sequence>, Vec<Vec<u8>>) {
    (0..count)
        .map(|q| {
            let a = 0.6 + 0.1 * q as f64;
            let (mut inputs, mut targets, mut regime) = (Vec::new(), Vec::new(), Vec::new());
            for t in 0..len {
                let s = t as f64 / len as f64;
                let x0 = a * (std::f64::consts::PI * s).sin();
                let v = a * (std::f64::consts::PI * s).cos();
                inputs.extend([x0, v.max(0.0), (-v).max(0.0), 1.0]);
                let after = v < 0.0;
                targets.push(if after { -30.0 * x0 + 10.0 } else { 40.0 * x0 });
                regime.push(u8::from(after));
            }
            (Sequence { inputs, targets }, regime)
        })
        .unzip()
}

fn cfg(reference: ReferenceRule, responsibility: ResponsibilityRule) -> GrpConfig {
    GrpConfig {
        layers: 2,
        inputs: 4,
        mu: 3e-2,
        mu_rp: 3e-2,
        episodes: 300,
        segment_every: 20,
        reference,
        responsibility,
        ..GrpConfig::default()
    }
}

fn trained(c: GrpConfig, data: &[Sequence]) -> Grp {
    let c = common::cfg(c);
    train(&c, data, 3, &mut |_| ControlFlow::Continue(()))
        .unwrap()
        .model
}

/// RMSE of a model over whole sequences, each predicted from its start.
fn rmse(model: &Grp, data: &[Sequence]) -> f64 {
    grp_core::fit_report(model, data).unwrap().rmse
}

#[test]
fn the_segmentation_finds_the_regimes_and_the_latch_recognises_them() {
    let (data, regime) = rise_and_fall(4, 100);
    let c = common::cfg(cfg(ReferenceRule::Segments, ResponsibilityRule::Latched));
    let mut tr = Trainer::new(&c, &data, 3).unwrap();
    for _ in 0..c.episodes {
        tr.run_episode().unwrap();
    }
    let truth: Vec<u8> = regime.concat();
    let agree = |l: &[u8]| l.iter().zip(&truth).filter(|(a, b)| a == b).count();
    let found = agree(tr.labels());
    assert!(
        found * 100 >= 97 * truth.len(),
        "labels agree on {found} of {}",
        truth.len()
    );

    // At run time the latched layer follows the regime, and the fit beats any per-step rule.
    let model = tr.into_model();
    let mut v = LayerValues::for_model(&model);
    let mut hits = 0;
    for (seq, reg) in data.iter().zip(&regime) {
        v.reset();
        for (x, &r) in seq.inputs.chunks_exact(4).zip(reg) {
            model.forward(x, &mut v).unwrap();
            hits += usize::from(v.latched == usize::from(r));
            assert_eq!(v.responsibility[v.latched], 1.0);
        }
    }
    assert!(
        hits * 100 >= 95 * truth.len(),
        "latched layer right on {hits} of {}",
        truth.len()
    );
    let latched = rmse(&model, &data);
    let per_step = rmse(
        &trained(
            cfg(ReferenceRule::PerStep, ResponsibilityRule::Softmax),
            &data,
        ),
        &data,
    );
    assert!(
        latched < 0.5 * per_step,
        "latched {latched} vs per-step {per_step}"
    );
}

/// Labels only advance one at a time, so a label the data does not need is either never
/// reached (after the last one used) or passed through in a few steps: never *active* (the
/// largest responsibility for 10 steps or more).
#[test]
fn labels_the_data_does_not_need_are_never_active() {
    let (data, _) = rise_and_fall(4, 100);
    let c = common::cfg(GrpConfig {
        layers: 4,
        switch_penalty: 0.05,
        ..cfg(ReferenceRule::Segments, ResponsibilityRule::Latched)
    });
    let mut tr = Trainer::new(&c, &data, 3).unwrap();
    for _ in 0..c.episodes {
        tr.run_episode().unwrap();
    }
    let counts = tr.resegment().unwrap();
    let long = counts.iter().filter(|&&c| c >= 10 * data.len()).count();
    assert_eq!(long, 2, "two regimes, two labels in use: {counts:?}");
    for (q, seq) in data.iter().enumerate() {
        let model = tr.model();
        let mut v = LayerValues::for_model(model);
        let mut steps = [0usize; 4];
        for x in seq.inputs.chunks_exact(4) {
            model.forward(x, &mut v).unwrap();
            steps[v.latched] += 1;
        }
        let active = steps.iter().filter(|&&s| s >= 10).count();
        assert_eq!(active, 2, "sequence {q}: steps per layer {steps:?}");
    }
}

#[test]
fn training_is_deterministic_and_continues_from_its_own_segmentation() {
    let (data, _) = rise_and_fall(3, 60);
    let c = common::cfg(GrpConfig {
        episodes: 30,
        ..cfg(ReferenceRule::Segments, ResponsibilityRule::Latched)
    });
    let a = trained(c.config().clone(), &data);
    let b = trained(c.config().clone(), &data);
    assert_eq!(a.content_hash(), b.content_hash());
    // A trainer built on a trained model starts from that model's segmentation, not time bins.
    let tr = Trainer::with_model(a.clone(), &data, 3).unwrap();
    let fresh = Trainer::new(&c, &data, 3).unwrap();
    assert_ne!(tr.labels(), fresh.labels());
}

#[test]
fn segment_references_need_labels_for_single_updates() {
    let (data, _) = rise_and_fall(1, 10);
    let c = common::cfg(cfg(ReferenceRule::Segments, ResponsibilityRule::Latched));
    let mut tr = Trainer::new(&c, &data, 1).unwrap();
    let x = &data[0].inputs[..4];
    let e = tr.update(x, 1.0).unwrap_err();
    assert!(e.to_string().contains("update_labelled"), "{e}");
    assert!(
        tr.update_labelled(x, 1.0, 2).is_err(),
        "label 2 of a 2-layer model"
    );
    // Only the switch detector next to the label learns: RP 0 never moves.
    let before = tr.model().clone();
    tr.update_labelled(x, 1.0, 1).unwrap();
    assert_eq!(tr.model().rp_weights(0), before.rp_weights(0));
    assert_ne!(tr.model().rp_weights(1), before.rp_weights(1));
    assert_ne!(tr.model().generator_weights(1), before.generator_weights(1));
    assert_eq!(tr.model().generator_weights(0), before.generator_weights(0));
}

#[test]
fn latched_needs_segment_references() {
    let e = GrpConfig {
        reference: ReferenceRule::PerStep,
        ..GrpConfig::default()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("segments"), "{e}");
}

#[test]
fn a_segment_model_file_round_trips_as_version_2_and_a_per_step_one_stays_version_1() {
    let (data, _) = rise_and_fall(2, 40);
    let c = GrpConfig {
        episodes: 5,
        ..cfg(ReferenceRule::Segments, ResponsibilityRule::Latched)
    };
    let m = trained(c, &data);
    let json = m.to_json();
    assert!(json.contains("\"format_version\": 2"), "{json}");
    let back = Grp::from_json(&json).unwrap();
    assert_eq!(back, m);
    let old = trained(
        GrpConfig {
            episodes: 5,
            ..cfg(ReferenceRule::PerStep, ResponsibilityRule::Softmax)
        },
        &data,
    );
    let json = old.to_json();
    assert!(json.contains("\"format_version\": 1") && !json.contains("reference"));
    // Byte for byte (the unused segment settings are not part of a version-1 file).
    assert_eq!(Grp::from_json(&json).unwrap().to_json(), json);
    // A version-1 file that claims a version-2 key was edited.
    let edited = json.replace(
        "\"shuffle\": true",
        "\"shuffle\": true, \"reference\": \"segments\"",
    );
    let e = Grp::from_json(&edited).unwrap_err();
    assert!(e.to_string().contains("config.reference"), "{e}");
}

/// The switch detectors' intercepts learn by the cross-entropy gradient `r − σ`, only for the
/// detectors next to the sample's segment, with the normalised step (rate / max(1, ‖∇‖)).
#[test]
fn the_detector_intercepts_descend_the_normalised_cross_entropy() {
    let (data, _) = rise_and_fall(1, 10);
    let c = common::cfg(GrpConfig {
        layers: 3,
        ..cfg(ReferenceRule::Segments, ResponsibilityRule::Latched)
    });
    let mut tr = Trainer::new(&c, &data, 1).unwrap();
    let x = &data[0].inputs[4..8];
    let before = tr.model().clone();
    let mut v = LayerValues::for_model(&before);
    before.forward(x, &mut v).unwrap();
    tr.update_labelled(x, 1.0, 1).unwrap();
    let xn: Vec<f64> = x
        .iter()
        .zip(before.input_scale())
        .map(|(x, s)| x / s)
        .collect();
    // ‖∂(b, c)/∂(R, c)‖ of detector k at xn, from the unit's definition.
    let norm = |k: usize| {
        let r = before.rp_weights(k);
        let n = xn.len();
        let mut g2 = 1.0;
        for i in 0..n {
            let s: f64 = (0..n)
                .filter(|&j| j != i)
                .map(|j| r[i * n + j] * xn[j])
                .sum();
            let e = s.exp();
            g2 += (xn[i] * e).powi(2); // ∂b/∂R_ii
            let t = r[i * n + i] * xn[i] * e;
            g2 += (0..n)
                .filter(|&j| j != i)
                .map(|j| (t * xn[j]).powi(2))
                .sum::<f64>();
        }
        g2.sqrt().max(1.0)
    };
    let sigma = |k: usize| 1.0 / (1.0 + (-(v.rp_activation[k] + before.rp_bias(k))).exp());
    let after = tr.model();
    assert_eq!(after.rp_bias(0), 0.0);
    assert!(
        norm(1) > 1.0 && norm(2) > 1.0,
        "the test must exercise the normalisation"
    );
    let want1 = c.mu_rp * (1.0 - sigma(1)) / norm(1); // segment 1: detector 1 has switched
    let want2 = c.mu_rp * (0.0 - sigma(2)) / norm(2); // before detector 2's switch
    for (got, want) in [(after.rp_bias(1), want1), (after.rp_bias(2), want2)] {
        assert!((got - want).abs() <= 1e-12 * want.abs(), "{got} vs {want}");
    }
}

/// Single updates are steps of one sequence: the latch advances across them and
/// `start_sequence` sends it back to the first layer.
#[test]
fn start_sequence_resets_the_latch_of_single_updates() {
    let (data, regime) = rise_and_fall(4, 100);
    let c = common::cfg(cfg(ReferenceRule::Segments, ResponsibilityRule::Latched));
    let mut tr = Trainer::new(&c, &data, 3).unwrap();
    for _ in 0..c.episodes {
        tr.run_episode().unwrap();
    }
    let in_charge = |tr: &Trainer| tr.last_responsibility().iter().position(|&p| p == 1.0);
    tr.start_sequence();
    for (x, (&t, &r)) in data[0]
        .inputs
        .chunks_exact(4)
        .zip(data[0].targets.iter().zip(&regime[0]))
    {
        tr.update_labelled(x, t, usize::from(r)).unwrap();
    }
    assert_eq!(
        in_charge(&tr),
        Some(1),
        "the latch follows the sequence to its second layer"
    );
    let (x, t) = (&data[0].inputs[..4], data[0].targets[0]);
    tr.update_labelled(x, t, 0).unwrap();
    assert_eq!(
        in_charge(&tr),
        Some(1),
        "without a new sequence the latch never goes back"
    );
    tr.start_sequence();
    tr.update_labelled(x, t, 0).unwrap();
    assert_eq!(in_charge(&tr), Some(0));
}

/// Calibrating the switch detectors after training never makes the latched model's fit on its
/// training sequences worse (exact coordinate descent), `train` applies it when the config
/// asks for it, and the calibrated model is what `train` returns.
#[test]
fn calibration_never_worsens_the_training_fit_and_train_applies_it() {
    let (data, _) = rise_and_fall(4, 100);
    let plain = GrpConfig {
        calibrate_switches: false,
        episodes: 40,
        ..cfg(ReferenceRule::Segments, ResponsibilityRule::Latched)
    };
    let c = common::cfg(plain.clone());
    let mut tr = Trainer::new(&c, &data, 3).unwrap();
    for _ in 0..c.episodes {
        tr.run_episode().unwrap();
    }
    let before = rmse(tr.model(), &data);
    assert_eq!(trained(plain.clone(), &data), *tr.model());
    tr.calibrate_switches().unwrap();
    let after = rmse(tr.model(), &data);
    assert!(after <= before, "{after} > {before}");
    let calibrated = trained(
        GrpConfig {
            calibrate_switches: true,
            ..plain
        },
        &data,
    );
    assert_eq!(
        calibrated.generator_weights(0),
        tr.model().generator_weights(0)
    );
    assert_eq!(calibrated.rp_bias(1), tr.model().rp_bias(1));
    // Training on from the calibrated model keeps the detectors' caches in step.
    tr.run_episode().unwrap();
}

/// Two regimes and three layers: the segmentation alone keeps a third layer for a piece of one
/// regime; merging retires it (one generator fits both pieces), the labels are the regimes, the
/// retired layer is never reached at run time, and the fit stays as good. Without merging all
/// three layers stay live.
#[test]
fn merging_retires_the_layer_the_regimes_do_not_need() {
    let (data, regime) = rise_and_fall(4, 100);
    let three = |merge_tolerance| GrpConfig {
        layers: 3,
        merge_tolerance,
        ..cfg(ReferenceRule::Segments, ResponsibilityRule::Latched)
    };
    let c = common::cfg(three(0.01));
    let mut tr = Trainer::new(&c, &data, 3).unwrap();
    for _ in 0..c.episodes {
        tr.run_episode().unwrap();
    }
    assert_eq!(tr.model().live_layers(), 2);
    assert_eq!(tr.model().rp_bias(2), grp_core::RETIRED_BIAS);
    assert_eq!(tr.model().generator_weights(2), vec![0.0; 16]);
    let truth: Vec<u8> = regime.concat();
    let found = tr
        .labels()
        .iter()
        .zip(&truth)
        .filter(|(a, b)| a == b)
        .count();
    assert!(
        found * 100 >= 97 * truth.len(),
        "labels agree on {found} of {}",
        truth.len()
    );
    // Nothing more to merge: a second call retires nothing.
    assert_eq!(tr.merge_layers().unwrap(), 0);
    tr.calibrate_switches().unwrap();

    let model = trained(three(0.01), &data);
    assert_eq!(
        model,
        *tr.model(),
        "train merges (and calibrates) as the trainer does"
    );
    let mut v = LayerValues::for_model(&model);
    for seq in &data {
        v.reset();
        for x in seq.inputs.chunks_exact(4) {
            model.forward(x, &mut v).unwrap();
            assert_ne!(v.latched, 2, "a retired layer is never in charge");
        }
    }
    // Nor in the fit report's segmentation, as in training's: on targets of 0, which the
    // retired layer's zero generator predicts exactly, the live layers still hold every row.
    let zeros: Vec<Sequence> = data
        .iter()
        .map(|s| Sequence {
            inputs: s.inputs.clone(),
            targets: vec![0.0; s.len()],
        })
        .collect();
    let report = grp_core::fit_report(&model, &zeros).unwrap();
    assert_eq!(report.mean_reference_responsibility[2], 0.0, "{report:?}");
    // Each regime is one law: no split saves anything, so splitting changes nothing.
    let split_on = trained(
        GrpConfig {
            split_tolerance: 0.01,
            ..three(0.01)
        },
        &data,
    );
    assert_eq!(split_on.live_layers(), 2);
    assert_eq!(split_on.generator_weights(0), model.generator_weights(0));
    // Without merging the third layer stays live, unless calibration retires it: the latch
    // passes through it in at most two steps of every sequence.
    let unmerged = trained(
        GrpConfig {
            calibrate_switches: false,
            ..three(0.0)
        },
        &data,
    );
    assert_eq!(unmerged.live_layers(), 3);
    assert_eq!(trained(three(0.0), &data).live_layers(), 2);
    let (merged_rmse, two) = (
        rmse(&model, &data),
        rmse(
            &trained(
                cfg(ReferenceRule::Segments, ResponsibilityRule::Latched),
                &data,
            ),
            &data,
        ),
    );
    assert!(
        merged_rmse <= 1.5 * two + 0.5,
        "merged {merged_rmse} N·m against two layers' {two}"
    );
    // The retired layer survives a model file.
    let back = Grp::from_json(&model.to_json()).unwrap();
    assert_eq!(back.live_layers(), 2);
    assert_eq!(back, model);
}
