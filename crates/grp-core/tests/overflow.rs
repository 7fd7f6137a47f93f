//! Pins numerical safety. An exponent above `MAX_EXPONENT` stops training with
//! `GrpError::Overflow` naming the episode, the sample, the sequence and step, the layer and the
//! unit ("generator" or "rp"), with a hint; the weights are left as they were before the failing
//! sample (finite, and bit-identical to a replay that stops just before it). Non-finite inputs
//! and targets are refused up front.

mod common;

use grp_core::{Grp, GrpConfig, GrpError, InputNormalisation, MAX_EXPONENT, Sequence, Trainer};

#[test]
fn overflow_names_the_exact_place_and_keeps_weights() {
    // Frozen weights (μ = μ_RP = 0) and a ramp input make the place exact: layer 1's RP has
    // s_1 = R_10 x_0 = x_0, which first exceeds 80 at x_0 = 81.
    let cfg = common::cfg(GrpConfig {
        layers: 2,
        inputs: 2,
        mu: 0.0,
        mu_rp: 0.0,
        shuffle: false,
        ..GrpConfig::per_step()
    });
    let mut model = Grp::new(&cfg, 1);
    model.set_rp_weights(1, &[0.1, 0.0, 1.0, 0.1]).unwrap();
    for k in 0..2 {
        model
            .set_generator_weights(k, &[0.1, 0.0, 0.0, 0.1])
            .unwrap();
    }
    model.set_rp_weights(0, &[0.1, 0.0, 0.0, 0.1]).unwrap();
    let calm = Sequence {
        inputs: vec![1.0; 2 * 30],
        targets: vec![0.0; 30],
    };
    let ramp = Sequence {
        inputs: (0..100).flat_map(|t| [t as f64, 1.0]).collect(),
        targets: vec![0.0; 100],
    };
    let mut tr = Trainer::with_model(model.clone(), &[calm, ramp], 0).unwrap();
    let e = tr.run_episode().unwrap_err();
    match e {
        GrpError::Overflow {
            episode,
            sample,
            sequence,
            step,
            layer,
            unit,
            exponent,
            bound,
            hint,
        } => {
            assert_eq!(
                (episode, sample, sequence, step, layer, unit),
                (Some(0), Some(30 + 81), Some(1), Some(81), 1, "rp")
            );
            assert_eq!(exponent, 81.0);
            assert_eq!(bound, MAX_EXPONENT);
            assert!(hint.contains("maxabs"));
        }
        other => panic!("expected Overflow, got {other}"),
    }
    assert_eq!(tr.model(), &model);
}

#[test]
fn diverging_training_stops_with_overflow_and_finite_weights() {
    // A rate far too high for unnormalised inputs of size ~10: the weights blow up.
    let cfg = common::cfg(GrpConfig {
        layers: 3,
        mu: 0.05,
        mu_rp: 1.0,
        shuffle: false,
        input_normalisation: InputNormalisation::None,
        ..GrpConfig::per_step()
    });
    let data: Vec<Sequence> = common::random_sequences(3, 40, 8, 6)
        .into_iter()
        .map(|s| Sequence {
            inputs: s.inputs.iter().map(|x| 10.0 * x).collect(),
            targets: s.targets,
        })
        .collect();
    let mut tr = Trainer::new(&cfg, &data, 3).unwrap();
    let err = loop {
        match tr.run_episode() {
            Ok(m) => assert!(m.episode < 50, "did not diverge"),
            Err(e) => break e,
        }
    };
    let GrpError::Overflow {
        episode: Some(ep),
        sample: Some(sample),
        layer,
        unit,
        ..
    } = err
    else {
        panic!("expected Overflow, got {err}");
    };
    assert!(
        tr.model()
            .generator_weights(layer)
            .iter()
            .all(|w| w.is_finite())
    );
    // Replay: the same trainer stopped just before the failing sample holds the same weights,
    // and its model overflows exactly there, in the reported layer and unit.
    let mut replay = Trainer::new(&cfg, &data, 3).unwrap();
    for _ in 0..ep {
        replay.run_episode().unwrap();
    }
    let samples: Vec<(&[f64], f64)> = data
        .iter()
        .flat_map(|s| s.inputs.chunks(8).zip(s.targets.iter().copied()))
        .collect();
    for &(x, t) in &samples[..sample] {
        replay.update(x, t).unwrap();
    }
    assert_eq!(
        common::weight_bits(replay.model()),
        common::weight_bits(tr.model())
    );
    let e = replay.model().predict(samples[sample].0).unwrap_err();
    assert!(
        matches!(e, GrpError::Overflow { layer: l, unit: u, .. } if l == layer && u == unit),
        "{e}"
    );
    let again = replay
        .update(samples[sample].0, samples[sample].1)
        .unwrap_err();
    assert!(
        matches!(again, GrpError::Overflow { episode: Some(e2), sample: Some(s2), .. } if e2 == ep && s2 == sample)
    );
}

#[test]
fn non_finite_data_are_refused() {
    let cfg = common::cfg(GrpConfig::per_step());
    let mut bad = common::random_sequences(2, 5, 8, 1);
    bad[1].inputs[3] = f64::NAN;
    assert!(matches!(
        Trainer::new(&cfg, &bad, 0).unwrap_err(),
        GrpError::InvalidData {
            sequence: Some(1),
            ..
        }
    ));
    let good = common::random_sequences(2, 5, 8, 1);
    let mut tr = Trainer::new(&cfg, &good, 0).unwrap();
    assert!(matches!(
        tr.update(&[f64::INFINITY; 8], 0.0).unwrap_err(),
        GrpError::NonFinite { .. }
    ));
    assert!(matches!(
        tr.update(&[0.0; 7], 0.0).unwrap_err(),
        GrpError::ShapeMismatch {
            expected: 8,
            found: 7,
            ..
        }
    ));
    let mut short = common::random_sequences(1, 5, 8, 1);
    short[0].inputs.pop();
    assert!(matches!(
        Trainer::new(&cfg, &short, 0).unwrap_err(),
        GrpError::InvalidData { .. }
    ));
}
