//! The RK4 step is the textbook method: `rk4_step` (which, for speed, evaluates sin/cos once
//! per step and shifts them to the later stages by the addition theorem) must agree with a
//! naive classic RK4 built on `accelerations` (direct trigonometry at every stage) to near
//! rounding, for small and large angle increments alike (the latter take the direct path).
//! Also: a zero step is the identity, and the hanging-at-rest state is an equilibrium.

use approx::assert_relative_eq;
use proptest::prelude::*;
use swingleg_sim::{PlantParams, State, Torque, accelerations, rk4_step};

fn naive_rk4(p: &PlantParams, s: State, tau: Torque, dt: f64) -> State {
    let f = |x: &State| {
        let [ah, ak] = accelerations(p, x, tau);
        [x.hip_velocity_rad_s, x.knee_velocity_rad_s, ah, ak]
    };
    let to = |x: &State| {
        [
            x.hip_angle_rad,
            x.knee_angle_rad,
            x.hip_velocity_rad_s,
            x.knee_velocity_rad_s,
        ]
    };
    let from = |v: [f64; 4]| State {
        hip_angle_rad: v[0],
        knee_angle_rad: v[1],
        hip_velocity_rad_s: v[2],
        knee_velocity_rad_s: v[3],
    };
    let add = |a: [f64; 4], h: f64, b: [f64; 4]| std::array::from_fn(|i| a[i] + h * b[i]);
    let y = to(&s);
    let k1 = f(&s);
    let k2 = f(&from(add(y, dt / 2.0, k1)));
    let k3 = f(&from(add(y, dt / 2.0, k2)));
    let k4 = f(&from(add(y, dt, k3)));
    from(std::array::from_fn(|i| {
        y[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    }))
}

fn close(a: &State, b: &State) {
    assert_relative_eq!(
        a.hip_angle_rad,
        b.hip_angle_rad,
        epsilon = 1e-12,
        max_relative = 1e-12
    );
    assert_relative_eq!(
        a.knee_angle_rad,
        b.knee_angle_rad,
        epsilon = 1e-12,
        max_relative = 1e-12
    );
    assert_relative_eq!(
        a.hip_velocity_rad_s,
        b.hip_velocity_rad_s,
        epsilon = 1e-9,
        max_relative = 1e-11
    );
    assert_relative_eq!(
        a.knee_velocity_rad_s,
        b.knee_velocity_rad_s,
        epsilon = 1e-9,
        max_relative = 1e-11
    );
}

proptest! {
    #[test]
    fn rk4_step_matches_naive_rk4(
        h in -7.0f64..7.0,
        k in 0.2f64..6.0,
        dh in -30.0f64..30.0,
        dk in -30.0f64..30.0,
        th in -50.0f64..50.0,
        tk in -50.0f64..50.0,
        dt in prop::sample::select(vec![1e-4, 1e-3, 5e-3, 2e-2]),
    ) {
        let p = PlantParams::default();
        let s = State { hip_angle_rad: h, knee_angle_rad: k, hip_velocity_rad_s: dh, knee_velocity_rad_s: dk };
        let tau = Torque { hip_nm: th, knee_nm: tk };
        close(&rk4_step(&p, s, tau, dt), &naive_rk4(&p, s, tau, dt));
    }
}

#[test]
fn zero_step_is_identity_and_hanging_rest_is_equilibrium() {
    let p = PlantParams::default();
    let s = State {
        hip_angle_rad: 3.8,
        knee_angle_rad: 3.0,
        hip_velocity_rad_s: -2.0,
        knee_velocity_rad_s: -4.0,
    };
    assert_eq!(rk4_step(&p, s, Torque::default(), 0.0), s);
    let rest = State {
        hip_angle_rad: std::f64::consts::PI,
        knee_angle_rad: std::f64::consts::PI,
        hip_velocity_rad_s: 0.0,
        knee_velocity_rad_s: 0.0,
    };
    let [ah, ak] = accelerations(&p, &rest, Torque::default());
    assert!(ah.abs() < 1e-12 && ak.abs() < 1e-12, "{ah} {ak}");
    // Gravity pulls a thigh held behind the hip (Φ_h > π) back down: Φ̈_h < 0.
    let behind = State {
        hip_angle_rad: 3.5,
        ..rest
    };
    assert!(accelerations(&p, &behind, Torque::default())[0] < 0.0);
    // A positive knee torque extends the knee of a flexed, resting leg.
    let flexed = State {
        knee_angle_rad: 2.0,
        ..rest
    };
    let tau = Torque {
        hip_nm: 0.0,
        knee_nm: 50.0,
    };
    let free = accelerations(&p, &flexed, Torque::default())[1];
    assert!(accelerations(&p, &flexed, tau)[1] > free);
}
