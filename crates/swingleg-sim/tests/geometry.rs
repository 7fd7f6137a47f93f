//! Leg geometry from the paper's conventions: the initial angles Φ_h0 = 220°, Φ_k0 = 175°
//! give the leg angle α0 = Φ_h0 − Φ_k0/2 = 132.5°, a straight knee gives the full leg length
//! l0 = l_t + l_s = 1 m, the foot lies at distance l along the leg angle, and the reported
//! α̇ is the time derivative of α (checked by central differences).

use approx::assert_relative_eq;
use swingleg_sim::{PlantParams, Scenario, State, kinematics};

#[test]
fn initial_leg_angle_is_132_5_deg_and_full_length_is_1_m() {
    let sc = Scenario::default();
    let ic = sc.training_set()[0];
    let kin = kinematics(sc.plant(), &sc.initial_state(&ic));
    assert_relative_eq!(kin.leg_angle_rad.to_degrees(), 132.5, epsilon = 1e-12);
    assert_relative_eq!(sc.full_length_m(), 1.0, epsilon = 1e-15);
    // l = 2 l_t sin(Φ_k/2) at Φ_k = 175°.
    assert_relative_eq!(
        kin.leg_length_m,
        (87.5f64).to_radians().sin(),
        epsilon = 1e-12
    );
    // The foot starts behind and below the hip.
    assert!(kin.foot_x_m < 0.0 && kin.foot_y_m < 0.0);
}

#[test]
fn straight_hanging_leg_points_down_with_length_1_m() {
    let p = PlantParams::default();
    let s = State {
        hip_angle_rad: std::f64::consts::PI,
        knee_angle_rad: std::f64::consts::PI,
        hip_velocity_rad_s: 0.0,
        knee_velocity_rad_s: 0.0,
    };
    let kin = kinematics(&p, &s);
    assert_relative_eq!(kin.leg_length_m, 1.0, epsilon = 1e-12);
    assert_relative_eq!(
        kin.leg_angle_rad,
        std::f64::consts::FRAC_PI_2,
        epsilon = 1e-12
    );
    assert_relative_eq!(kin.knee_x_m, 0.0, epsilon = 1e-12);
    assert_relative_eq!(kin.knee_y_m, -0.5, epsilon = 1e-12);
    assert_relative_eq!(kin.foot_x_m, 0.0, epsilon = 1e-12);
    assert_relative_eq!(kin.foot_y_m, -1.0, epsilon = 1e-12);
}

fn check_consistency(p: &PlantParams) {
    for (h, k, dh, dk) in [
        (3.8, 3.05, -2.0, -4.0),
        (2.0, 1.2, 1.0, 3.0),
        (1.3, 2.9, -0.5, 6.0),
    ] {
        let s = State {
            hip_angle_rad: h,
            knee_angle_rad: k,
            hip_velocity_rad_s: dh,
            knee_velocity_rad_s: dk,
        };
        let kin = kinematics(p, &s);
        // Foot = l (cos α, −sin α).
        assert_relative_eq!(
            kin.foot_x_m,
            kin.leg_length_m * kin.leg_angle_rad.cos(),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            kin.foot_y_m,
            -kin.leg_length_m * kin.leg_angle_rad.sin(),
            epsilon = 1e-12
        );
        // Knee at distance l_t from the hip, foot at l_s from the knee.
        let dx = kin.foot_x_m - kin.knee_x_m;
        let dy = kin.foot_y_m - kin.knee_y_m;
        assert_relative_eq!(
            kin.knee_x_m.hypot(kin.knee_y_m),
            p.thigh_length_m,
            epsilon = 1e-12
        );
        assert_relative_eq!(dx.hypot(dy), p.shank_length_m, epsilon = 1e-12);
        // α̇ is dα/dt along the velocity.
        let eps = 1e-6;
        let at = |sign: f64| {
            let sh = State {
                hip_angle_rad: h + sign * eps * dh,
                knee_angle_rad: k + sign * eps * dk,
                ..s
            };
            kinematics(p, &sh).leg_angle_rad
        };
        let fd = (at(1.0) - at(-1.0)) / (2.0 * eps);
        assert_relative_eq!(kin.leg_angle_rate_rad_s, fd, epsilon = 1e-6);
    }
}

#[test]
fn foot_lies_at_leg_length_along_leg_angle_and_rate_is_its_derivative() {
    check_consistency(&PlantParams::default());
    check_consistency(&PlantParams {
        thigh_length_m: 0.45,
        shank_length_m: 0.55,
        ..PlantParams::default()
    });
}
