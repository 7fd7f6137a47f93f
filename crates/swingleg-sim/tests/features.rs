//! Sensory input (`docs/spec.md#features`): the five variables [α − α_tgt, Φ_h, Φ̇_h, Φ_k, Φ̇_k]
//! become eight non-negative inputs in the fixed order [(α−α_tgt)⁺, (α−α_tgt)⁻, Φ_h, Φ̇_h⁺, Φ̇_h⁻,
//! Φ_k, Φ̇_k⁺, Φ̇_k⁻]. The split parts reconstruct the signed value (x = x⁺ − x⁻, at most one
//! non-zero), and every feature is finite and ≥ 0 for every finite state (property test).

use proptest::prelude::*;
use swingleg_sim::{
    FEATURE_NAMES, FEATURE_NAMES_ASCII, N_FEATURES, PlantParams, State, features, kinematics,
};

#[test]
fn order_and_values_match_spec_on_a_swing_state() {
    let p = PlantParams::default();
    let s = State {
        hip_angle_rad: 3.8,
        knee_angle_rad: 3.0,
        hip_velocity_rad_s: -2.5,
        knee_velocity_rad_s: 1.5,
    };
    let alpha_tgt = 1.2;
    let kin = kinematics(&p, &s);
    let x = features(&s, alpha_tgt, &kin);
    let da = 3.8 - 1.5 - 1.2;
    assert_eq!(x, [da, 0.0, 3.8, 0.0, 2.5, 3.0, 1.5, 0.0]);
    let s2 = State {
        hip_angle_rad: 1.9,
        knee_angle_rad: 2.0,
        hip_velocity_rad_s: 0.7,
        knee_velocity_rad_s: -3.0,
    };
    let x2 = features(&s2, 1.2, &kinematics(&p, &s2));
    assert_eq!(x2, [0.0, 1.2 - (1.9 - 1.0), 1.9, 0.7, 0.0, 2.0, 0.0, 3.0]);
    assert_eq!(FEATURE_NAMES.len(), N_FEATURES);
    assert_eq!(FEATURE_NAMES_ASCII[0], "dalpha_pos");
    assert_eq!(FEATURE_NAMES_ASCII[7], "knee_vel_neg");
}

proptest! {
    #[test]
    fn features_are_finite_non_negative_and_split_correctly(
        h in -1e3f64..1e3,
        k in -1e3f64..1e3,
        dh in -1e6f64..1e6,
        dk in -1e6f64..1e6,
        alpha_tgt in 0.01f64..3.13,
    ) {
        let p = PlantParams::default();
        let s = State {
            hip_angle_rad: h,
            knee_angle_rad: k,
            hip_velocity_rad_s: dh,
            knee_velocity_rad_s: dk,
        };
        let kin = kinematics(&p, &s);
        let x = features(&s, alpha_tgt, &kin);
        for (i, v) in x.iter().enumerate() {
            prop_assert!(v.is_finite() && *v >= 0.0, "feature {} = {}", i, v);
            prop_assert!(v.is_sign_positive(), "feature {} is -0.0", i);
        }
        for (pos, neg, signed) in [
            (x[0], x[1], kin.leg_angle_rad - alpha_tgt),
            (x[3], x[4], dh),
            (x[6], x[7], dk),
        ] {
            prop_assert!(pos == 0.0 || neg == 0.0);
            prop_assert_eq!(pos - neg, signed);
        }
        prop_assert!(x[2] < std::f64::consts::TAU + 1e-12 && x[5] < std::f64::consts::TAU + 1e-12);
    }
}
