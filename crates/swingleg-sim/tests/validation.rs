//! Bad input is an error, never a panic: each invalid parameter (dt ≤ 0 or NaN, negative or
//! zero masses and lengths, α_tgt outside (0°, 180°), non-finite initial states, empty
//! ranges) is rejected by validation or by the rollout with the variant and parameter name
//! that point at it. Configs are plain serde data with defaults and no unknown fields.

use swingleg_sim::{
    ControllerGains, InitialCondition, PlantParams, Scenario, ScenarioConfig, SimError,
    TargetController, rollout,
};

fn invalid_name(cfg: ScenarioConfig) -> &'static str {
    match cfg.validate() {
        Err(SimError::InvalidParameter { name, reason, .. }) => {
            assert!(!reason.is_empty());
            name
        }
        Err(SimError::InvalidRange { name, .. }) => name,
        other => panic!("expected an invalid-parameter error, got {other:?}"),
    }
}

#[test]
fn default_config_is_valid() {
    let sc = ScenarioConfig::default().validate().unwrap();
    assert_eq!(sc.max_steps(), 1000);
    assert_eq!(sc.config(), &ScenarioConfig::default());
}

#[test]
fn non_positive_or_nan_dt_is_invalid_parameter_dt_s() {
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY, 2.0] {
        let cfg = ScenarioConfig {
            dt_s: dt,
            ..ScenarioConfig::default()
        };
        assert_eq!(invalid_name(cfg), "dt_s", "dt = {dt}");
    }
}

/// Issue 14: `dt_s = 1e-9` or `t_max_s = 1e6` passed validation, then the rollout reserved
/// `t_max_s / dt_s` steps at once (`memory allocation of 32000000000 bytes failed`, abort).
#[test]
fn steps_per_swing_are_bounded_naming_the_field_off() {
    for (dt_s, t_max_s, name) in [
        (1e-9, 1.0, "dt_s"),
        (5e-324, 1.0, "dt_s"),
        (1e-3, 1e6, "t_max_s"),
        (1e-3, 1000.001, "t_max_s"),
    ] {
        let cfg = ScenarioConfig {
            dt_s,
            t_max_s,
            ..ScenarioConfig::default()
        };
        let e = cfg.clone().validate().unwrap_err().to_string();
        assert!(e.contains("exceeds the bound of 1000000"), "{e}");
        assert_eq!(invalid_name(cfg), name, "{e}");
    }
    // At the bound exactly.
    for (dt_s, t_max_s) in [(1e-6, 1.0), (1e-3, 1000.0)] {
        let cfg = ScenarioConfig {
            dt_s,
            t_max_s,
            ..ScenarioConfig::default()
        };
        assert_eq!(
            cfg.validate().unwrap().max_steps(),
            swingleg_sim::MAX_STEPS_PER_SWING
        );
    }
}

/// A swing's record grows with the steps it takes, not with the bound `t_max_s / dt_s`.
#[test]
fn a_swing_reserves_for_the_steps_it_takes() {
    let sc = ScenarioConfig {
        t_max_s: 1000.0,
        ..ScenarioConfig::default()
    }
    .validate()
    .unwrap();
    let ic = InitialCondition {
        alpha_tgt_rad: 70f64.to_radians(),
        hip_velocity_rad_s: -2.0,
        knee_velocity_rad_s: -4.0,
    };
    let swing = rollout(&sc, &ic, &mut TargetController::new(&sc)).unwrap();
    assert!(swing.len() < 2000, "{} steps", swing.len());
    assert!(
        swing.states.capacity() < 10_000,
        "{}",
        swing.states.capacity()
    );
    assert!(swing.features.capacity() < 10_000);
}

#[test]
fn negative_or_zero_masses_and_lengths_are_invalid() {
    let base = PlantParams::default();
    let cases: [(PlantParams, &str); 5] = [
        (
            PlantParams {
                thigh_mass_kg: -7.3,
                ..base
            },
            "plant.thigh_mass_kg",
        ),
        (
            PlantParams {
                shank_mass_kg: 0.0,
                ..base
            },
            "plant.shank_mass_kg",
        ),
        (
            PlantParams {
                thigh_length_m: -0.5,
                ..base
            },
            "plant.thigh_length_m",
        ),
        (
            PlantParams {
                shank_length_m: f64::NAN,
                ..base
            },
            "plant.shank_length_m",
        ),
        (
            PlantParams {
                gravity_m_s2: -9.81,
                ..base
            },
            "plant.gravity_m_s2",
        ),
    ];
    for (plant, name) in cases {
        let cfg = ScenarioConfig {
            plant,
            ..ScenarioConfig::default()
        };
        assert_eq!(invalid_name(cfg), name);
    }
}

#[test]
fn bad_gains_and_lengths_are_invalid() {
    let cfg = ScenarioConfig {
        gains: ControllerGains {
            kp: -1.0,
            ..ControllerGains::default()
        },
        ..ScenarioConfig::default()
    };
    assert_eq!(invalid_name(cfg), "gains.kp");
    let cfg = ScenarioConfig {
        gains: ControllerGains {
            alpha_rate_max_rad_s: 0.0,
            ..ControllerGains::default()
        },
        ..ScenarioConfig::default()
    };
    assert_eq!(invalid_name(cfg), "gains.alpha_rate_max_rad_s");
    let cfg = ScenarioConfig {
        touchdown_length_m: 1.2,
        ..ScenarioConfig::default()
    };
    assert_eq!(invalid_name(cfg), "touchdown_length_m");
    let cfg = ScenarioConfig {
        knee_velocity_range_rad_s: [-1.0, -7.0],
        ..ScenarioConfig::default()
    };
    assert_eq!(invalid_name(cfg), "knee_velocity_range_rad_s");
}

#[test]
fn alpha_tgt_range_outside_0_180_deg_is_invalid_range() {
    for r in [
        [0.0, 85.0],
        [-10.0, 85.0],
        [50.0, 180.0],
        [50.0, f64::NAN],
        [85.0, 50.0],
    ] {
        let cfg = ScenarioConfig {
            alpha_tgt_range_deg: r,
            ..ScenarioConfig::default()
        };
        match cfg.validate() {
            Err(SimError::InvalidRange { name, .. }) => assert_eq!(name, "alpha_tgt_range_deg"),
            other => panic!("range {r:?}: expected InvalidRange, got {other:?}"),
        }
    }
}

#[test]
fn swing_target_outside_0_pi_is_target_out_of_range() {
    let sc = Scenario::default();
    for a in [0.0, -0.1, std::f64::consts::PI, 4.0, f64::NAN] {
        let ic = InitialCondition {
            alpha_tgt_rad: a,
            hip_velocity_rad_s: -2.0,
            knee_velocity_rad_s: -4.0,
        };
        match rollout(&sc, &ic, &mut TargetController::new(&sc)) {
            Err(SimError::TargetOutOfRange { .. }) => {}
            other => panic!("α_tgt = {a}: expected TargetOutOfRange, got {other:?}"),
        }
    }
}

#[test]
fn non_finite_initial_state_is_an_error() {
    let sc = Scenario::default();
    for (h, k) in [(f64::NAN, -4.0), (-2.0, f64::INFINITY)] {
        let ic = InitialCondition {
            alpha_tgt_rad: 1.2,
            hip_velocity_rad_s: h,
            knee_velocity_rad_s: k,
        };
        match rollout(&sc, &ic, &mut TargetController::new(&sc)) {
            Err(SimError::NonFiniteInitialState { state }) => assert!(!state.is_finite()),
            other => panic!("expected NonFiniteInitialState, got {other:?}"),
        }
    }
    let cfg = ScenarioConfig {
        initial_hip_angle_deg: f64::NAN,
        ..ScenarioConfig::default()
    };
    assert_eq!(invalid_name(cfg), "initial_hip_angle_deg");
}

#[test]
fn error_messages_say_what_to_do() {
    let err = ScenarioConfig {
        dt_s: -1.0,
        ..ScenarioConfig::default()
    }
    .validate()
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("dt_s") && msg.contains("strictly positive"),
        "{msg}"
    );
}

#[test]
fn config_serde_has_defaults_and_denies_unknown_fields() {
    let cfg: ScenarioConfig = serde_json::from_str(r#"{"dt_s": 0.0005}"#).unwrap();
    assert_eq!(
        cfg,
        ScenarioConfig {
            dt_s: 0.0005,
            ..ScenarioConfig::default()
        }
    );
    let cfg: ScenarioConfig =
        serde_json::from_str(r#"{"plant": {"shank_mass_kg": 5.0}, "gains": {"kp": 100.0}}"#)
            .unwrap();
    assert_eq!(cfg.plant.thigh_mass_kg, 7.3);
    assert_eq!(cfg.plant.shank_mass_kg, 5.0);
    assert_eq!(cfg.gains.kd, 8.5);
    assert!(serde_json::from_str::<ScenarioConfig>(r#"{"dt": 0.001}"#).is_err());
    assert!(serde_json::from_str::<ScenarioConfig>(r#"{"gains": {"kq": 1.0}}"#).is_err());
    let round: ScenarioConfig =
        serde_json::from_str(&serde_json::to_string(&ScenarioConfig::default()).unwrap()).unwrap();
    assert_eq!(round, ScenarioConfig::default());
}

#[test]
fn validation_seed_must_differ_from_the_training_and_test_seeds() {
    for clash in ["train_seed", "test_seed"] {
        let mut cfg = ScenarioConfig::default();
        match clash {
            "train_seed" => cfg.validation_seed = cfg.train_seed,
            _ => cfg.validation_seed = cfg.test_seed,
        }
        match cfg.validate() {
            Err(e @ SimError::InvalidSeed { name, .. }) => {
                assert_eq!(name, "validation_seed");
                let msg = e.to_string();
                assert!(msg.contains(clash) && msg.contains("another seed"), "{msg}");
            }
            other => panic!("expected an invalid-seed error, got {other:?}"),
        }
    }
    let sc = ScenarioConfig::default().validate().unwrap();
    let (v, t) = (sc.validation_set(), sc.test_set());
    assert_eq!(v.len(), 20);
    assert_ne!(v[0], t[0]);
}

#[test]
fn a_hand_given_initial_condition_is_checked_once_naming_the_quantity() {
    use swingleg_sim::InitialField;
    let ic = InitialCondition::new(70.0, -2.0, -4.0).unwrap();
    assert_eq!(ic.alpha_tgt_rad, 70f64.to_radians());
    assert_eq!(
        (ic.hip_velocity_rad_s, ic.knee_velocity_rad_s),
        (-2.0, -4.0)
    );
    // ±100 rad/s are the bounds themselves.
    assert!(InitialCondition::new(70.0, -100.0, 100.0).is_ok());
    for (args, field, says) in [
        ((70.0, 200.0, -4.0), InitialField::HipVelocity, "±100 rad/s"),
        ((70.0, 1e9, -4.0), InitialField::HipVelocity, "±100 rad/s"),
        (
            (70.0, -2.0, -100.5),
            InitialField::KneeVelocity,
            "±100 rad/s",
        ),
        ((70.0, f64::NAN, -4.0), InitialField::HipVelocity, "finite"),
        (
            (f64::INFINITY, -2.0, -4.0),
            InitialField::AlphaTgtDeg,
            "finite",
        ),
        ((180.0, -2.0, -4.0), InitialField::AlphaTgtDeg, "(0, 180)"),
        ((0.0, -2.0, -4.0), InitialField::AlphaTgtDeg, "(0, 180)"),
    ] {
        match InitialCondition::new(args.0, args.1, args.2) {
            Err(e @ SimError::InvalidInitialCondition { field: f, .. }) => {
                assert_eq!(f, field, "{args:?}");
                let msg = e.to_string();
                assert!(msg.contains(says) && msg.contains(field.name()), "{msg}");
            }
            other => panic!("{args:?}: expected an invalid initial condition, got {other:?}"),
        }
    }
}
