//! Golden bits: short trainings whose model hashes are pinned. Any change to the arithmetic of
//! the learner (an operation order, an FMA, another `exp`) changes them; a change that is meant
//! to alter results must say so and update the hashes. The values were produced by the code
//! before the SIMD kernels (row-major, auto-vectorised) and again after them.

use std::ops::ControlFlow;

use grp_core::{GradientRule, GrpConfig, ResponsibilityRule, Sequence, train};

fn data(n: usize) -> Vec<Sequence> {
    (0..6)
        .map(|s| Sequence {
            inputs: (0..60 * n)
                .map(|i| ((i * 13 + s * 7) % 17) as f64 / 17.0 * 2.0 - 0.8)
                .collect(),
            targets: (0..60)
                .map(|t| 40.0 * ((t + 3 * s) as f64 * 0.2).sin())
                .collect(),
        })
        .collect()
}

fn hash(cfg: GrpConfig, seed: u64) -> String {
    let n = cfg.inputs;
    let cfg = cfg.validate().expect("valid");
    train(&cfg, &data(n), seed, &mut |_| ControlFlow::Continue(()))
        .expect("trains")
        .model
        .content_hash()
}

#[test]
fn default_recipe_m3_n8() {
    let cfg = GrpConfig {
        layers: 3,
        episodes: 6,
        ..GrpConfig::per_step()
    };
    assert_eq!(
        hash(cfg, 11),
        "42b3a92da008b4a966bf96c24363769f644b7ad277d64e3ea1feb36154947878"
    );
}

#[test]
fn sigmoid_rps_and_the_papers_gradient_m2_n5() {
    let cfg = GrpConfig {
        layers: 2,
        inputs: 5,
        episodes: 4,
        responsibility: ResponsibilityRule::Sigmoid,
        gradient: GradientRule::Paper,
        ..GrpConfig::per_step()
    };
    assert_eq!(
        hash(cfg, 3),
        "d53a942cfda6c36416cfadb09d0585e5fea06847a17e4903549c447f1b0c2ef7"
    );
}

#[test]
fn one_layer_n8() {
    let cfg = GrpConfig {
        layers: 1,
        episodes: 6,
        ..GrpConfig::per_step()
    };
    assert_eq!(
        hash(cfg, 5),
        "536cfd8740821177b8c03d58d823fe5c71ed2ce74e15ea09f9e8949b684d5cbd"
    );
}
