//! Pins that with one layer the reference responsibility `softmax(−γ|e_G|)` is identically 1
//! (exactly, for any error and any γ — also huge γ), during training and in `fit_report`, so a
//! single generator always learns at the full rate μ, as the paper states.

mod common;

use grp_core::{GrpConfig, Trainer, fit_report, reference_responsibility};

#[test]
fn reference_responsibility_is_one_for_one_layer() {
    let mut out = [0.0];
    for e in [0.0, 1e-300, 0.3, -7.0, 1e300] {
        for gamma in [1e-3, 1.0, 2e4, 1e300] {
            reference_responsibility(&[e], gamma, &mut out);
            assert_eq!(out[0], 1.0, "e = {e}, γ = {gamma}");
        }
    }
    let cfg = common::cfg(GrpConfig {
        layers: 1,
        gamma0: 5.0,
        beta: 2.0,
        ..GrpConfig::per_step()
    });
    let data = common::random_sequences(3, 40, 8, 9);
    let mut tr = Trainer::new(&cfg, &data, 4).unwrap();
    for _ in 0..5 {
        for (x, &t) in data[0].inputs.chunks(8).zip(&data[0].targets) {
            tr.update(x, t).unwrap();
            assert_eq!(tr.last_reference_responsibility(), &[1.0]);
        }
        let m = tr.run_episode().unwrap();
        assert_eq!(m.mean_reference_responsibility, vec![1.0]);
    }
    let fit = fit_report(tr.model(), &data).unwrap();
    assert_eq!(fit.mean_reference_responsibility, vec![1.0]);
    // With r_RP ≡ 1 the reference output is the generator itself.
    assert_eq!(fit.rmse_reference, fit.rmse_generator[0]);
}

#[test]
fn reference_responsibility_is_a_stable_softmax() {
    let mut out = [0.0; 3];
    reference_responsibility(&[1.0, 2.0, 1.0], 1e6, &mut out);
    assert_eq!(out, [0.5, 0.0, 0.5]);
    reference_responsibility(&[0.0, 1.0, 2.0], 1.0, &mut out);
    let z: f64 = 1.0 + (-1.0f64).exp() + (-2.0f64).exp();
    for (o, w) in out
        .iter()
        .zip([1.0 / z, (-1.0f64).exp() / z, (-2.0f64).exp() / z])
    {
        assert!((o - w).abs() < 1e-15);
    }
}
