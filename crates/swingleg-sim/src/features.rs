//! Sensory input (`docs/spec.md#features`): five variables split into eight non-negative features.

use crate::plant::Kinematics;
use crate::state::State;

/// Number of features.
pub const N_FEATURES: usize = 8;

/// Short labels of the features, in order.
pub const FEATURE_NAMES: [&str; N_FEATURES] = [
    "(α−α_tgt)⁺",
    "(α−α_tgt)⁻",
    "Φ_h",
    "Φ̇_h⁺",
    "Φ̇_h⁻",
    "Φ_k",
    "Φ̇_k⁺",
    "Φ̇_k⁻",
];

/// ASCII identifiers of the features, in order (for column names and file formats).
pub const FEATURE_NAMES_ASCII: [&str; N_FEATURES] = [
    "dalpha_pos",
    "dalpha_neg",
    "hip_angle",
    "hip_vel_pos",
    "hip_vel_neg",
    "knee_angle",
    "knee_vel_pos",
    "knee_vel_neg",
];

/// Units of the features, in order.
pub const FEATURE_UNITS: [&str; N_FEATURES] = [
    "rad", "rad", "rad", "rad/s", "rad/s", "rad", "rad/s", "rad/s",
];

#[inline(always)]
fn pos(x: f64) -> f64 {
    // Not `max`: this returns +0.0 (never −0.0) for x ≤ 0.
    if x > 0.0 { x } else { 0.0 }
}

#[inline(always)]
fn neg(x: f64) -> f64 {
    if x < 0.0 { -x } else { 0.0 }
}

/// The eight features x = [(α−α_tgt)⁺, (α−α_tgt)⁻, Φ_h, Φ̇_h⁺, Φ̇_h⁻, Φ_k, Φ̇_k⁺, Φ̇_k⁻],
/// with x⁺ = max(x, 0) and x⁻ = max(−x, 0), in radians and rad/s, unnormalised.
///
/// The two angles are reduced to [0, 2π) (`rem_euclid`) so that every feature is
/// non-negative for any finite state; in a swing (Φ_h ≈ 1.3–3.9 rad, Φ_k ∈ (0, π]) this
/// leaves them unchanged. α comes from `kin` (unwrapped).
#[inline]
pub fn features(s: &State, alpha_tgt_rad: f64, kin: &Kinematics) -> [f64; N_FEATURES] {
    let da = kin.leg_angle_rad - alpha_tgt_rad;
    let tau = std::f64::consts::TAU;
    let wrap = |a: f64| {
        if (0.0..tau).contains(&a) {
            a
        } else {
            a.rem_euclid(tau)
        }
    };
    [
        pos(da),
        neg(da),
        wrap(s.hip_angle_rad),
        pos(s.hip_velocity_rad_s),
        neg(s.hip_velocity_rad_s),
        wrap(s.knee_angle_rad),
        pos(s.knee_velocity_rad_s),
        neg(s.knee_velocity_rad_s),
    ]
}
