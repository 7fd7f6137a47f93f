//! Energy invariants of the plant. With zero torque the double pendulum conserves
//! T + V, so RK4's energy drift over 10 s must be tiny and shrink about 2⁴ = 16× when dt
//! halves (fourth order). With torques, the work ∫ τ·q̇ dt equals ΔE; for torques held
//! constant over each step this work is exactly Σ τ_i·(q_{i+1} − q_i), so the balance checks
//! the equations of motion, the torque sign convention (τ conjugate to Φ_h, Φ_k) and the
//! energy function against each other. The energy is computed from the Cartesian mass
//! velocities, independently of the mass matrix used by the dynamics.

use swingleg_sim::{
    Controller, Observation, PlantParams, Scenario, State, TargetController, Torque, features,
    kinematics, mechanical_energy_j, rk4_step,
};

fn swing_start() -> State {
    State {
        hip_angle_rad: 220f64.to_radians(),
        knee_angle_rad: 175f64.to_radians(),
        hip_velocity_rad_s: -2.0,
        knee_velocity_rad_s: -4.0,
    }
}

/// Largest |E(t) − E(0) − W(t)| over `t_s` seconds with constant torque `tau`.
fn max_energy_error_j(dt_s: f64, t_s: f64, tau: Torque) -> (f64, f64) {
    let p = PlantParams::default();
    let s0 = swing_start();
    let e0 = mechanical_energy_j(&p, &s0);
    let n = (t_s / dt_s).round() as usize;
    let (mut s, mut work, mut max_err) = (s0, 0.0, 0.0f64);
    for _ in 0..n {
        let next = rk4_step(&p, s, tau, dt_s);
        work += tau.hip_nm * (next.hip_angle_rad - s.hip_angle_rad)
            + tau.knee_nm * (next.knee_angle_rad - s.knee_angle_rad);
        s = next;
        max_err = max_err.max((mechanical_energy_j(&p, &s) - e0 - work).abs());
    }
    (max_err, mechanical_energy_j(&p, &s) - e0)
}

#[test]
fn zero_torque_energy_drift_over_10_s_is_below_1e_7_j_at_1_ms() {
    let (drift, _) = max_energy_error_j(1e-3, 10.0, Torque::default());
    // Measured 3.8e-8 J (the energy scale is ~50 J).
    assert!(drift < 1e-7, "drift {drift:e} J");
}

#[test]
fn zero_torque_energy_drift_shrinks_16x_when_dt_halves() {
    let (d1, _) = max_energy_error_j(1e-3, 10.0, Torque::default());
    let (d2, _) = max_energy_error_j(5e-4, 10.0, Torque::default());
    let ratio = d1 / d2;
    // Measured 15.2 (and 15.0 for 2 ms → 1 ms); a third-order slip would give ~8.
    assert!(
        (10.0..24.0).contains(&ratio),
        "ratio {ratio} ({d1:e} / {d2:e})"
    );
}

#[test]
fn constant_torque_work_equals_energy_change() {
    let tau = Torque {
        hip_nm: 3.0,
        knee_nm: -2.0,
    };
    let (err, de) = max_energy_error_j(1e-3, 2.0, tau);
    // The torques must really do work, or the balance is vacuous.
    assert!(de.abs() > 1.0, "ΔE = {de} J");
    // Measured 1.3e-8 J.
    assert!(err < 1e-7, "|ΔE − W| = {err:e} J (ΔE = {de} J)");
    // And it converges at fourth order too.
    let (err2, _) = max_energy_error_j(5e-4, 2.0, tau);
    assert!((10.0..24.0).contains(&(err / err2)), "ratio {}", err / err2);
}

#[test]
fn target_controller_work_equals_energy_change_over_a_swing() {
    let sc = Scenario::default();
    let p = *sc.plant();
    let ic = sc.training_set()[0];
    let mut ctrl = TargetController::new(&sc);
    ctrl.reset(&ic);
    let mut s = sc.initial_state(&ic);
    let e0 = mechanical_energy_j(&p, &s);
    let mut work = 0.0;
    let mut abs_work = 0.0;
    for step in 0..300 {
        let kin = kinematics(&p, &s);
        let obs = Observation {
            step,
            t_s: step as f64 * sc.dt_s(),
            state: s,
            kinematics: kin,
            alpha_tgt_rad: ic.alpha_tgt_rad,
            features: features(&s, ic.alpha_tgt_rad, &kin),
            scenario: &sc,
        };
        let tau = ctrl.control(&obs).unwrap();
        let next = rk4_step(&p, s, tau, sc.dt_s());
        let dw = tau.hip_nm * (next.hip_angle_rad - s.hip_angle_rad)
            + tau.knee_nm * (next.knee_angle_rad - s.knee_angle_rad);
        work += dw;
        abs_work += dw.abs();
        s = next;
    }
    let de = mechanical_energy_j(&p, &s) - e0;
    assert!(
        abs_work > 10.0,
        "the controller did little work: {abs_work} J"
    );
    assert!((de - work).abs() < 1e-6, "ΔE = {de} J, W = {work} J");
}
