//! Whole swings under the target controller in the default scenario: a nominal swing goes
//! through the phases flex → hold → stop → extend in order and lands; every default
//! training and test swing ends in touchdown with the landing accuracy pinned (regression
//! values measured with this crate, not tuned); the per-step record is exactly the RK4
//! trajectory it claims to be (states[i+1] = rk4(states[i], torques[i]), t = i·dt); and the
//! other outcomes (timeout, divergence, controller failure) are reported as specified.

use approx::assert_relative_eq;
use swingleg_sim::{
    ControlError, InitialCondition, Observation, Outcome, Scenario, ScenarioConfig, SimError,
    Summary, Swing, TargetController, Torque, kinematics, rk4_step, rollout, rollout_batch,
};

fn nominal() -> InitialCondition {
    InitialCondition {
        alpha_tgt_rad: 70f64.to_radians(),
        hip_velocity_rad_s: -2.0,
        knee_velocity_rad_s: -4.0,
    }
}

fn run_all(sc: &Scenario, ics: &[InitialCondition]) -> Vec<Swing> {
    rollout_batch(sc, ics, |_| TargetController::new(sc))
        .into_iter()
        .collect::<Result<_, _>>()
        .unwrap()
}

#[test]
fn nominal_swing_passes_phases_1_2_3_4_in_order_and_touches_down() {
    let sc = Scenario::default();
    let swing = rollout(&sc, &nominal(), &mut TargetController::new(&sc)).unwrap();
    assert_eq!(swing.outcome, Outcome::Touchdown);
    let mut seq = swing.phases.clone();
    seq.dedup();
    assert_eq!(seq, vec![1, 2, 3, 4]);
    // Each phase lasts a while (no phase skipped within one step).
    for ph in 1..=4u8 {
        let n = swing.phases.iter().filter(|&&p| p == ph).count();
        assert!(n >= 5, "phase {ph} lasted {n} steps");
    }
    let kin = kinematics(sc.plant(), &swing.final_state);
    assert!(kin.foot_x_m > 0.0);
    assert!(kin.foot_y_m <= -sc.touchdown_length_m() * nominal().alpha_tgt_rad.sin());
    let err = swing.error_deg().unwrap();
    assert!(err < 10.0, "landing error {err}°");
}

#[test]
fn all_40_default_training_swings_touch_down() {
    let sc = Scenario::default();
    let ics = sc.training_set();
    assert_eq!(ics.len(), 40);
    let swings = run_all(&sc, &ics);
    for (i, s) in swings.iter().enumerate() {
        assert_eq!(s.outcome, Outcome::Touchdown, "training swing {i}");
        let mut seq = s.phases.clone();
        seq.dedup();
        assert_eq!(seq, vec![1, 2, 3, 4], "training swing {i}");
    }
    let sum = Summary::of(&swings);
    assert_eq!((sum.touchdowns, sum.timeouts, sum.diverged), (40, 0, 0));
    // Regression: measured with this crate (x86_64, glibc libm); tolerance allows libm ulps.
    assert_relative_eq!(sum.mean_deg.unwrap(), TRAIN_MEAN_DEG, epsilon = 1e-6);
    assert_relative_eq!(sum.max_deg.unwrap(), TRAIN_MAX_DEG, epsilon = 1e-6);
}

#[test]
fn all_20_default_test_swings_touch_down() {
    let sc = Scenario::default();
    let ics = sc.test_set();
    assert_eq!(ics.len(), 20);
    let sum = Summary::of(&run_all(&sc, &ics));
    assert_eq!((sum.touchdowns, sum.timeouts, sum.diverged), (20, 0, 0));
    assert_relative_eq!(sum.mean_deg.unwrap(), TEST_MEAN_DEG, epsilon = 1e-6);
    assert_relative_eq!(sum.max_deg.unwrap(), TEST_MAX_DEG, epsilon = 1e-6);
}

/// Target controller, default training set (40 swings), measured 2026 with this crate.
const TRAIN_MEAN_DEG: f64 = 2.1137945797125246;
const TRAIN_MAX_DEG: f64 = 8.044717098971683;
const TEST_MEAN_DEG: f64 = 2.1417892185066876;
const TEST_MAX_DEG: f64 = 6.202952374124846;

#[test]
fn record_is_the_rk4_trajectory_it_claims() {
    let sc = Scenario::default();
    let ic = nominal();
    let swing = rollout(&sc, &ic, &mut TargetController::new(&sc)).unwrap();
    let n = swing.len();
    assert!(n > 10);
    assert_eq!(swing.t_s.len(), n);
    assert_eq!(swing.torques.len(), n);
    assert_eq!(swing.phases.len(), n);
    assert_eq!(swing.features.len(), n);
    assert_eq!(swing.states[0], sc.initial_state(&ic));
    let p = sc.plant();
    for i in 0..n {
        assert_eq!(swing.t_s[i], i as f64 * sc.dt_s());
        let next = rk4_step(p, swing.states[i], swing.torques[i], sc.dt_s());
        let expected = if i + 1 < n {
            swing.states[i + 1]
        } else {
            swing.final_state
        };
        assert_eq!(next, expected, "step {i}");
    }
    assert_eq!(swing.t_end_s, n as f64 * sc.dt_s());
    assert_eq!(
        swing.alpha_end_rad,
        Some(kinematics(p, &swing.final_state).leg_angle_rad)
    );
}

#[test]
fn short_horizon_times_out_after_ceil_t_max_over_dt_steps() {
    let sc = ScenarioConfig {
        t_max_s: 0.05,
        ..ScenarioConfig::default()
    }
    .validate()
    .unwrap();
    assert_eq!(sc.max_steps(), 50);
    let swing = rollout(&sc, &nominal(), &mut TargetController::new(&sc)).unwrap();
    assert_eq!(swing.outcome, Outcome::Timeout);
    assert_eq!(swing.len(), 50);
    assert_eq!(swing.error_deg(), None);
    let sum = Summary::of(&[swing]);
    assert_eq!((sum.touchdowns, sum.timeouts, sum.mean_deg), (0, 1, None));
}

#[test]
fn huge_torque_diverges_without_error_and_keeps_the_record_finite() {
    let sc = Scenario::default();
    let mut ctrl = |_: &Observation<'_>| -> Result<Torque, ControlError> {
        Ok(Torque {
            hip_nm: 1e300,
            knee_nm: -1e300,
        })
    };
    let swing = rollout(&sc, &nominal(), &mut ctrl).unwrap();
    assert_eq!(swing.outcome, Outcome::Diverged);
    assert!(swing.final_state.is_finite());
    assert!(swing.states.iter().all(|s| s.is_finite()));
    assert_eq!(Summary::of(&[swing]).diverged, 1);
}

#[test]
fn controller_errors_and_non_finite_torques_name_the_step() {
    let sc = Scenario::default();
    let mut failing = |obs: &Observation<'_>| -> Result<Torque, ControlError> {
        if obs.step == 7 {
            Err("model exploded".into())
        } else {
            Ok(Torque::default())
        }
    };
    match rollout(&sc, &nominal(), &mut failing) {
        Err(SimError::Controller { step, t_s, source }) => {
            assert_eq!(step, 7);
            assert_eq!(t_s, 7.0 * sc.dt_s());
            assert_eq!(source.to_string(), "model exploded");
        }
        other => panic!("expected SimError::Controller, got {other:?}"),
    }
    let mut nan = |obs: &Observation<'_>| -> Result<Torque, ControlError> {
        Ok(Torque {
            hip_nm: if obs.step == 3 { f64::NAN } else { 0.0 },
            knee_nm: 0.0,
        })
    };
    match rollout(&sc, &nominal(), &mut nan) {
        Err(SimError::NonFiniteTorque { step, hip_nm, .. }) => {
            assert_eq!(step, 3);
            assert!(hip_nm.is_nan());
        }
        other => panic!("expected SimError::NonFiniteTorque, got {other:?}"),
    }
}

#[test]
fn a_controller_leaving_its_domain_ends_the_swing_as_diverged_with_the_record_so_far() {
    let sc = Scenario::default();
    let mut bounded = |obs: &Observation<'_>| -> Result<Torque, ControlError> {
        if obs.step == 12 {
            Err(ControlError::diverged("exponent overflow"))
        } else {
            Ok(Torque::default())
        }
    };
    let swing = rollout(&sc, &nominal(), &mut bounded).unwrap();
    assert_eq!(swing.outcome, Outcome::Diverged);
    assert_eq!(swing.len(), 12);
    assert_eq!(swing.t_end_s, 12.0 * sc.dt_s());
    assert_eq!(
        swing.final_state,
        rk4_step(sc.plant(), swing.states[11], swing.torques[11], sc.dt_s())
    );
    assert!(swing.alpha_end_rad.is_none());
}

#[test]
fn outcome_serialises_lowercase() {
    for (o, s) in [
        (Outcome::Touchdown, "touchdown"),
        (Outcome::Timeout, "timeout"),
        (Outcome::Diverged, "diverged"),
    ] {
        assert_eq!(serde_json::to_string(&o).unwrap(), format!("\"{s}\""));
        assert_eq!(o.to_string(), s);
    }
}
