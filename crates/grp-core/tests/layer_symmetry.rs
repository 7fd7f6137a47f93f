//! Pins the paper's symmetry remark and its remedy: two layers started with equal weights get
//! identical errors, identical reference responsibilities and identical updates, so they stay
//! equal bit for bit however long they train; layers drawn from the seed (the default) start
//! different and stay apart.

mod common;

use grp_core::{Grp, GrpConfig, ResponsibilityRule, Trainer};

fn distance(m: &Grp, a: usize, b: usize) -> f64 {
    let d = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
    (d(&m.generator_weights(a), &m.generator_weights(b)) + d(&m.rp_weights(a), &m.rp_weights(b)))
        .sqrt()
}

#[test]
fn equal_layers_stay_equal() {
    for rule in [
        ResponsibilityRule::Sigmoid,
        ResponsibilityRule::NormalisedSigmoid,
        ResponsibilityRule::Softmax,
    ] {
        let cfg = common::cfg(GrpConfig {
            layers: 2,
            mu: 1e-3,
            responsibility: rule,
            ..GrpConfig::per_step()
        });
        let data = common::random_sequences(4, 50, 8, 2);
        let mut model = Grp::new(&cfg, 8);
        let (g0, r0) = (
            model.generator_weights(0).to_vec(),
            model.rp_weights(0).to_vec(),
        );
        model.set_generator_weights(1, &g0).unwrap();
        model.set_rp_weights(1, &r0).unwrap();
        let mut tr = Trainer::with_model(model, &data, 8).unwrap();
        for _ in 0..20 {
            let m = tr.run_episode().unwrap();
            assert_eq!(m.mean_reference_responsibility, vec![0.5, 0.5]);
        }
        let m = tr.model();
        assert_ne!(m.generator_weights(0), &g0[..], "the weights did learn");
        assert_eq!(m.generator_weights(0), m.generator_weights(1), "{rule:?}");
        assert_eq!(m.rp_weights(0), m.rp_weights(1), "{rule:?}");
    }
}

#[test]
fn seeded_layers_start_and_stay_different() {
    let cfg = common::cfg(GrpConfig {
        layers: 3,
        mu: 1e-3,
        ..GrpConfig::per_step()
    });
    let model = Grp::new(&cfg, 8);
    let d0: Vec<f64> = [(0, 1), (0, 2), (1, 2)]
        .iter()
        .map(|&(a, b)| distance(&model, a, b))
        .collect();
    // ~N(0, 0.1²) entries, 128 of them: expected distance 0.1·√256 = 1.6.
    assert!(d0.iter().all(|&d| d > 0.5), "{d0:?}");
    let data = common::random_sequences(4, 50, 8, 2);
    let mut tr = Trainer::new(&cfg, &data, 8).unwrap();
    for _ in 0..20 {
        tr.run_episode().unwrap();
    }
    let m = tr.model();
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        assert!(
            distance(m, a, b) > 0.5,
            "layers {a} and {b} collapsed: {}",
            distance(m, a, b)
        );
    }
}
