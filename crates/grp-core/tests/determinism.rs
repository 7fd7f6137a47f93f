//! Pins reproducibility: the same config, data and seed give bit-identical weights, γ and
//! metrics history (with shuffling on); another seed gives other weights. Layer k's initial
//! draw depends only on (seed, k), not on the number of layers.

mod common;

use std::ops::ControlFlow;

use grp_core::{Grp, GrpConfig, InputNormalisation, ResponsibilityRule, train};

#[test]
fn same_seed_same_bits() {
    let cfg = common::cfg(GrpConfig {
        layers: 3,
        mu: 1e-3,
        episodes: 15,
        input_normalisation: InputNormalisation::MaxAbs,
        responsibility: ResponsibilityRule::Softmax,
        ..GrpConfig::per_step()
    });
    let data = common::random_sequences(6, 40, 8, 3);
    let run = |seed| train(&cfg, &data, seed, &mut |_| ControlFlow::Continue(())).unwrap();
    let (a, b, c) = (run(21), run(21), run(22));
    assert_eq!(common::weight_bits(&a.model), common::weight_bits(&b.model));
    assert_eq!(a.model.gamma().to_bits(), b.model.gamma().to_bits());
    assert_eq!(a.history, b.history);
    assert_eq!(a.model.content_hash(), b.model.content_hash());
    assert_ne!(common::weight_bits(&a.model), common::weight_bits(&c.model));
}

#[test]
fn layer_draw_does_not_depend_on_layer_count() {
    let one = Grp::new(
        &common::cfg(GrpConfig {
            layers: 1,
            ..GrpConfig::per_step()
        }),
        5,
    );
    let three = Grp::new(
        &common::cfg(GrpConfig {
            layers: 3,
            ..GrpConfig::per_step()
        }),
        5,
    );
    assert_eq!(one.generator_weights(0), three.generator_weights(0));
    assert_eq!(one.rp_weights(0), three.rp_weights(0));
}

#[test]
fn observer_can_stop_training() {
    let cfg = common::cfg(GrpConfig {
        episodes: 10,
        ..GrpConfig::per_step()
    });
    let data = common::random_sequences(2, 10, 8, 3);
    let out = train(&cfg, &data, 1, &mut |m| {
        if m.episode == 2 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert!(out.stopped_early);
    assert_eq!(out.history.len(), 3);
    assert_eq!(out.model.episodes_trained(), 3);
    assert!((out.model.gamma() - 1.01f64.powi(3)).abs() < 1e-12);
}
