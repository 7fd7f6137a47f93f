//! Pins that a one-layer model learns a target it can represent exactly: the PD part of the hip
//! controller, `kp (α_tgt − α) − kd α̇` (kp = 110 N·m/rad, kd = 8.5 N·m·s/rad,
//! α̇ = Φ̇_h − Φ̇_k/2), which in the eight features (`docs/spec.md#features`) is the
//! diagonal-only unit `−kp x₀ + kp x₁ − kd x₃ + kd x₄ + (kd/2) x₆ − (kd/2) x₇` (all
//! off-diagonal weights zero).
//! Training on synthetic swing-like trajectories of the five variables must bring the RMSE on
//! held-out sequences well below the target's own spread, and the learned diagonal close to the
//! true gains; with one layer the responsibility must not spoil the output.

mod common;

use std::ops::ControlFlow;

use grp_core::{GrpConfig, InputNormalisation, fit_report, train};

#[test]
fn one_layer_learns_the_hip_pd_target() {
    let train_data = common::pd_sequences(20, 200, 1);
    let test_data = common::pd_sequences(10, 200, 2);
    let cfg = common::cfg(GrpConfig {
        layers: 1,
        mu: 0.02,
        mu_rp: 0.01,
        lambda: 1e-7,
        episodes: 150,
        input_normalisation: InputNormalisation::MaxAbs,
        ..GrpConfig::per_step()
    });
    let out = train(&cfg, &train_data, 3, &mut |_| ControlFlow::Continue(())).unwrap();
    let spread = {
        let t: Vec<f64> = test_data
            .iter()
            .flat_map(|s| s.targets.iter().copied())
            .collect();
        let mean = t.iter().sum::<f64>() / t.len() as f64;
        (t.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / t.len() as f64).sqrt()
    };
    let fit = fit_report(&out.model, &test_data).unwrap();
    eprintln!(
        "PD target: spread {spread:.2} N·m; held-out RMSE {:.3} N·m (generator alone {:.3}), \
         last training episode RMSE {:.3}, mean π {:.3}",
        fit.rmse,
        fit.rmse_generator[0],
        out.history.last().unwrap().rmse,
        fit.mean_responsibility[0]
    );
    // The learned diagonal, in physical units (N·m per feature unit), vs the true coefficients.
    let w = out.model.generator_weights(0);
    let truth = [
        -common::KP,
        common::KP,
        0.0,
        -common::KD,
        common::KD,
        0.0,
        common::KD / 2.0,
        -common::KD / 2.0,
    ];
    let ts = out.model.target_scale();
    for (i, want) in truth.iter().enumerate() {
        let got = w[i * 8 + i] * ts / out.model.input_scale()[i];
        eprintln!("  W_{i}{i}: learned {got:8.3}, true {want:8.3}");
        assert!(
            (got - want).abs() < 0.05 * common::KP,
            "W_{i}{i} = {got}, want {want}"
        );
    }
    let off = (0..64)
        .filter(|k| k % 9 != 0)
        .map(|k| w[k].abs())
        .fold(0.0, f64::max);
    eprintln!("  largest |off-diagonal| weight (normalised space): {off:.4}");
    // Generator alone: the fit of the representable target.
    assert!(
        fit.rmse_generator[0] < 1.0,
        "generator RMSE {} N·m",
        fit.rmse_generator[0]
    );
    // The model output is G π with the paper's π = σ(w b) < 1: the honest end-to-end number.
    assert!(
        fit.rmse < 1.0,
        "output RMSE {} N·m (target spread {spread} N·m)",
        fit.rmse
    );
}
