//! Shared helpers of the integration tests (not a test itself): synthetic data and comparisons.
#![allow(dead_code)]

use grp_core::{Grp, GrpConfig, Sequence, ValidConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Gains of the hip PD term (`docs/spec.md#target-controller`): kp in N·m/rad, kd in
/// N·m·s/rad.
pub const KP: f64 = 110.0;
pub const KD: f64 = 8.5;

/// Splits the five variables [α − α_tgt, Φ_h, Φ̇_h, Φ_k, Φ̇_k] into the eight features
/// (`docs/spec.md#features`).
pub fn features(v: [f64; 5]) -> [f64; 8] {
    let p = |x: f64| x.max(0.0);
    let m = |x: f64| (-x).max(0.0);
    [
        p(v[0]),
        m(v[0]),
        v[1],
        p(v[2]),
        m(v[2]),
        v[3],
        p(v[4]),
        m(v[4]),
    ]
}

/// Synthetic swing-like sequences: smooth random trajectories of the five variables with the
/// ranges of a swing (angles in rad, rates in rad/s), T samples each, and the hip PD target
/// `kp (α_tgt − α) − kd α̇`, α̇ = Φ̇_h − Φ̇_k / 2.
pub fn pd_sequences(count: usize, len: usize, seed: u64) -> Vec<Sequence> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let ph: [f64; 5] =
                std::array::from_fn(|_| rng.random_range(0.0..std::f64::consts::TAU));
            let w: [f64; 5] = std::array::from_fn(|_| rng.random_range(2.0..8.0));
            let mut inputs = Vec::with_capacity(len * 8);
            let mut targets = Vec::with_capacity(len);
            for t in 0..len {
                let s = t as f64 / len as f64; // 0..1 "seconds"
                let c = |k: usize| (w[k] * s + ph[k]).sin();
                let v = [
                    0.6 * c(0) + 0.4, // α − α_tgt: −0.2 … 1.0 rad
                    3.2 + 0.6 * c(1), // Φ_h: 2.6 … 3.8 rad
                    6.0 * c(2),       // Φ̇_h: ±6 rad/s
                    2.5 + 0.6 * c(3), // Φ_k: 1.9 … 3.1 rad
                    9.0 * c(4),       // Φ̇_k: ±9 rad/s
                ];
                let alpha_dot = v[2] - v[4] / 2.0;
                targets.push(-KP * v[0] - KD * alpha_dot);
                inputs.extend(features(v));
            }
            Sequence { inputs, targets }
        })
        .collect()
}

/// Random sequences of n non-negative inputs with a bounded nonlinear target.
pub fn random_sequences(count: usize, len: usize, n: usize, seed: u64) -> Vec<Sequence> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let inputs: Vec<f64> = (0..len * n).map(|_| rng.random_range(0.0..1.0)).collect();
            let targets = inputs
                .chunks(n)
                .map(|x| 50.0 * (x[0] - x[n - 1]) + 20.0 * (3.0 * x[1]).sin())
                .collect();
            Sequence { inputs, targets }
        })
        .collect()
}

pub fn cfg(c: GrpConfig) -> ValidConfig {
    c.validate().expect("valid test config")
}

/// All weights of a model as bit patterns (for exact comparisons).
pub fn weight_bits(m: &Grp) -> Vec<u64> {
    (0..m.layers())
        .flat_map(|k| {
            m.generator_weights(k)
                .into_iter()
                .chain(m.rp_weights(k))
                .map(|w| w.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}
