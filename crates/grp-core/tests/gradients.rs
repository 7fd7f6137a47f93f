//! Pins the learner's derivatives. For random weights, inputs, targets, γ and every
//! responsibility rule, the exact analytic gradients of `J_G^k` and `J_RP` with respect to every
//! weight of every layer agree with fourth-order central differences to a relative 1e-6; the
//! paper's printed formulas (`G` in place of the i-th term `T_i`) do not. A further test pins that
//! one `Trainer::update` is exactly the descent step built from those checked gradients
//! (`W − r_RP^k μ ∂J_G/∂W`, `R − μ_RP ∂J_RP/∂R`), so the trainer cannot drift from the check.

mod common;

use grp_core::gradcheck::{analytic_gradients, check};
use grp_core::{
    GradientRule, Grp, GrpConfig, InputNormalisation, LayerValues, ReferenceRule,
    ResponsibilityRule, Trainer,
};
use proptest::prelude::*;

fn rule_of(i: u8) -> ResponsibilityRule {
    match i % 4 {
        0 => ResponsibilityRule::Sigmoid,
        1 => ResponsibilityRule::NormalisedSigmoid,
        2 => ResponsibilityRule::Softmax,
        _ => ResponsibilityRule::Latched,
    }
}

/// A model with the given weights (scaled space; unit input and target scales).
fn model(m: usize, n: usize, rule: u8, weights: &[f64], gamma: f64, lambda: f64) -> Grp {
    let c = common::cfg(GrpConfig {
        layers: m,
        inputs: n,
        target_scale: 1.0,
        lambda,
        rp_slope: 1.3,
        responsibility: rule_of(rule),
        // The latched rule needs segment references (the check uses the per-step ones as
        // the switch detectors' targets: any target in [0, 1] checks the cross-entropy).
        reference: if rule_of(rule) == ResponsibilityRule::Latched {
            ReferenceRule::Segments
        } else {
            ReferenceRule::PerStep
        },
        ..GrpConfig::per_step()
    });
    let mut g = Grp::new(&c, 0);
    let nn = n * n;
    for k in 0..m {
        g.set_generator_weights(k, &weights[2 * k * nn..(2 * k + 1) * nn])
            .unwrap();
        g.set_rp_weights(k, &weights[(2 * k + 1) * nn..(2 * k + 2) * nn])
            .unwrap();
    }
    g.set_gamma(gamma).unwrap();
    g
}

fn case() -> impl Strategy<Value = (usize, usize, u8, Vec<f64>, Vec<f64>, f64, f64, f64)> {
    (1usize..=3, 1usize..=5, 0u8..4).prop_flat_map(|(m, n, rule)| {
        (
            Just(m),
            Just(n),
            Just(rule),
            prop::collection::vec(-0.6f64..0.6, 2 * m * n * n),
            prop::collection::vec(0.05f64..2.0, n),
            -2.0f64..2.0,
            0.2f64..5.0,
            prop_oneof![Just(0.0), 1e-4f64..1e-2],
        )
    })
}

proptest! {
    // A fixed seed: the same 96 cases on every run. With random seeds, one run in many drew a
    // latched case with a saturated switch detector, where the central differences of the
    // cross-entropy lose the digits the check compares (the error grew as h shrank: 1e-5 at
    // h = 1e-2, 1e-3 at h = 2.5e-4), and failed although the analytic gradient is right.
    #![proptest_config(ProptestConfig {
        cases: 96,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_241_217),
        ..ProptestConfig::default()
    })]

    #[test]
    fn exact_gradients_match_central_differences((m, n, rule, w, x, t, gamma, lambda) in case()) {
        let g = model(m, n, rule, &w, gamma, lambda);
        let r = check(&g, &x, t, GradientRule::Exact, 1e-3);
        prop_assert!(r.error.is_none(), "{:?}", r.error);
        prop_assert!(r.max_rel_error < 1e-6, "max rel error {} (gen {}, rp {})",
            r.max_rel_error, r.generator_max_rel_error, r.rp_max_rel_error);
    }

    #[test]
    fn paper_gradients_do_not((m, n, rule, w, x, t, gamma, lambda) in case()) {
        // One term per unit (n = 1) is the only case the printed formulas get right.
        prop_assume!(n >= 2);
        let g = model(m, n, rule, &w, gamma, lambda);
        let r = check(&g, &x, t, GradientRule::Paper, 1e-3);
        prop_assert!(r.error.is_none(), "{:?}", r.error);
        prop_assert!(r.generator_max_rel_error > 1e-2, "paper rule agreed: {}", r.generator_max_rel_error);
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_224),
        ..ProptestConfig::default()
    })]

    /// With saturation bounds and the target at one of them, the generators' gradients are
    /// still exact: 0 from the error where a generator is past the bound on the target's side,
    /// the usual one where it is not (cases within 0.05 of the kink are left out: the central
    /// differences straddle it).
    #[test]
    fn exact_gradients_match_central_differences_at_a_saturated_target(
        (m, n, rule, w, x, _t, gamma, lambda) in case(), upper in any::<bool>(),
    ) {
        let mut g = model(m, n, rule, &w, gamma, lambda);
        let mut c = g.config().clone();
        (c.target_min, c.target_max) = (Some(-0.3), Some(0.3));
        let c = common::cfg(c);
        let weights: Vec<Vec<f64>> = (0..m).map(|k| g.generator_weights(k)).collect();
        let rp: Vec<Vec<f64>> = (0..m).map(|k| g.rp_weights(k)).collect();
        g = Grp::new(&c, 0);
        for k in 0..m {
            g.set_generator_weights(k, &weights[k]).unwrap();
            g.set_rp_weights(k, &rp[k]).unwrap();
        }
        g.set_gamma(gamma).unwrap();
        let t = if upper { 0.3 } else { -0.3 };
        let mut v = LayerValues::for_model(&g);
        g.forward(&x, &mut v).unwrap();
        let pred = v.generator.clone();
        prop_assume!(pred.iter().all(|p| (p - t).abs() > 0.05));
        let r = check(&g, &x, t, GradientRule::Exact, 1e-3);
        prop_assert!(r.error.is_none(), "{:?}", r.error);
        prop_assert!(r.max_rel_error < 1e-6, "max rel error {} (gen {}, rp {})",
            r.max_rel_error, r.generator_max_rel_error, r.rp_max_rel_error);
        // Past the bound, the generator's gradient is its regularisation alone.
        let grads = analytic_gradients(&g, &x, t, GradientRule::Exact).unwrap();
        let nn = n * n;
        for (k, p) in pred.iter().enumerate() {
            if (upper && *p > t) || (!upper && *p < t) {
                for (gr, wk) in grads.generator[k * nn..(k + 1) * nn].iter().zip(&weights[k]) {
                    prop_assert!((gr - lambda * wk).abs() <= 1e-15, "layer {k}: {gr} vs {}", lambda * wk);
                }
            }
        }
    }
}

#[test]
fn paper_rule_is_exact_for_a_single_input() {
    // Sanity of the check itself: with n = 1 there is one term, T_1 = G, and both rules agree.
    let g = model(2, 1, 0, &[0.3, -0.2, 0.5, 0.1], 2.0, 1e-3);
    let r = check(&g, &[0.7], 0.4, GradientRule::Paper, 1e-3);
    assert!(r.max_rel_error < 1e-6, "{}", r.max_rel_error);
}

#[test]
fn trainer_update_is_the_checked_gradient_step() {
    for rule in [
        ResponsibilityRule::Sigmoid,
        ResponsibilityRule::NormalisedSigmoid,
        ResponsibilityRule::Softmax,
    ] {
        for grad in [GradientRule::Exact, GradientRule::Paper] {
            let c = common::cfg(GrpConfig {
                layers: 3,
                mu: 1e-3,
                mu_rp: 1e-2,
                lambda: 1e-3,
                gamma0: 3.0,
                responsibility: rule,
                gradient: grad,
                input_normalisation: InputNormalisation::MaxAbs,
                ..GrpConfig::per_step()
            });
            let data = common::pd_sequences(2, 20, 5);
            let mut tr = Trainer::new(&c, &data, 11).unwrap();
            let before = tr.model().clone();
            let x = &data[1].inputs[8 * 7..8 * 8];
            let t = data[1].targets[7];
            let grads = analytic_gradients(&before, x, t, grad).unwrap();
            tr.update(x, t).unwrap();
            let rref = tr.last_reference_responsibility().to_vec();
            let after = tr.model();
            for (k, &rk) in rref.iter().enumerate() {
                for (idx, (w1, w0)) in after
                    .generator_weights(k)
                    .iter()
                    .zip(before.generator_weights(k))
                    .enumerate()
                {
                    let want = w0 - c.mu * rk * grads.generator[k * 64 + idx];
                    assert!(
                        (w1 - want).abs() <= 1e-14 * (1.0 + want.abs()),
                        "{rule:?} {grad:?} gen {k} {idx}"
                    );
                }
                for (idx, (w1, w0)) in after
                    .rp_weights(k)
                    .iter()
                    .zip(before.rp_weights(k))
                    .enumerate()
                {
                    let want = w0 - c.mu_rp * grads.rp[k * 64 + idx];
                    assert!(
                        (w1 - want).abs() <= 1e-14 * (1.0 + want.abs()),
                        "{rule:?} {grad:?} rp {k} {idx}"
                    );
                }
            }
        }
    }
}
