//! `Leg`, the swing stepped from outside: driven with a controller's torques it goes through
//! the rollout's states bit for bit and ends the same way (touchdown, timeout, divergence);
//! an ended leg ignores further steps; a non-finite torque is an error that changes nothing.

use swingleg_sim::{
    Controller, InitialCondition, Leg, Observation, Outcome, ScenarioConfig, SimError, Swing,
    TargetController, Torque, rollout,
};

fn bits(s: &swingleg_sim::State) -> [u64; 4] {
    [
        s.hip_angle_rad.to_bits(),
        s.knee_angle_rad.to_bits(),
        s.hip_velocity_rad_s.to_bits(),
        s.knee_velocity_rad_s.to_bits(),
    ]
}

/// Steps a leg with the recorded torques of `sw` and checks every state, feature and the end.
fn replay(sc: &swingleg_sim::Scenario, ic: &InitialCondition, sw: &Swing) {
    let mut leg = Leg::new(sc, ic).unwrap();
    for (i, tau) in sw.torques.iter().enumerate() {
        assert_eq!(bits(&leg.state()), bits(&sw.states[i]), "state of step {i}");
        let f = leg.features();
        for (a, b) in f.iter().zip(&sw.features[i]) {
            assert_eq!(a.to_bits(), b.to_bits(), "features of step {i}");
        }
        assert_eq!(leg.t_s().to_bits(), sw.t_s[i].to_bits());
        let out = leg.step(*tau).unwrap();
        assert_eq!(
            out.is_some(),
            i + 1 == sw.torques.len(),
            "ended at step {i}"
        );
    }
    assert_eq!(leg.outcome(), Some(sw.outcome));
    assert_eq!(bits(&leg.state()), bits(&sw.final_state));
    assert_eq!(leg.t_s().to_bits(), sw.t_end_s.to_bits());
    assert_eq!(
        leg.alpha_end_rad().map(f64::to_bits),
        sw.alpha_end_rad.map(f64::to_bits)
    );
    assert_eq!(leg.error_deg(), sw.error_deg());
}

#[test]
fn target_torques_give_the_rollouts_swings_bit_for_bit() {
    let sc = ScenarioConfig::default().validate().unwrap();
    for ic in sc.test_set().iter().chain(&sc.training_set()[..10]) {
        let sw = rollout(&sc, ic, &mut TargetController::new(&sc)).unwrap();
        assert_eq!(sw.outcome, Outcome::Touchdown);
        replay(&sc, ic, &sw);
        // Closed loop: the target controller fed by the leg itself.
        let mut leg = Leg::new(&sc, ic).unwrap();
        let mut ctrl = TargetController::new(&sc);
        ctrl.reset(ic);
        while leg.outcome().is_none() {
            let tau = ctrl
                .terms(ic.alpha_tgt_rad, &leg.state(), &leg.kinematics())
                .torque();
            leg.step(tau).unwrap();
        }
        assert_eq!(bits(&leg.state()), bits(&sw.final_state));
        assert_eq!(leg.steps(), sw.len());
    }
}

#[test]
fn timeout_and_divergence_end_as_in_the_rollout() {
    // A short t_max with no torque: the leg cannot reach the ground in time.
    let cfg = ScenarioConfig {
        t_max_s: 0.05,
        ..ScenarioConfig::default()
    };
    let sc = cfg.validate().unwrap();
    let ic = sc.test_set()[0];
    let mut zero = |_: &Observation<'_>| Ok(Torque::default());
    let sw = rollout(&sc, &ic, &mut zero).unwrap();
    assert_eq!(sw.outcome, Outcome::Timeout);
    replay(&sc, &ic, &sw);

    // An absurd torque makes the next state diverge: the state before it is kept.
    let sc = ScenarioConfig::default().validate().unwrap();
    let mut huge = |o: &Observation<'_>| {
        Ok(Torque {
            hip_nm: if o.step >= 3 { 1e300 } else { 10.0 },
            knee_nm: 0.0,
        })
    };
    let sw = rollout(&sc, &ic, &mut huge).unwrap();
    assert_eq!(sw.outcome, Outcome::Diverged);
    let mut leg = Leg::new(&sc, &ic).unwrap();
    for i in 0..3 {
        assert_eq!(leg.step(sw.torques[i]).unwrap(), None);
    }
    let before = leg.state();
    let out = leg.step(Torque {
        hip_nm: 1e300,
        knee_nm: 0.0,
    });
    assert_eq!(out.unwrap(), Some(Outcome::Diverged));
    assert_eq!(bits(&leg.state()), bits(&before));
    assert_eq!(bits(&leg.state()), bits(&sw.final_state));
    assert_eq!(leg.t_s().to_bits(), sw.t_end_s.to_bits());
    // Ended: further steps change nothing.
    assert_eq!(
        leg.step(Torque::default()).unwrap(),
        Some(Outcome::Diverged)
    );
    assert_eq!(leg.steps(), 3);
}

#[test]
fn bad_torques_and_conditions_are_errors() {
    let sc = ScenarioConfig::default().validate().unwrap();
    let ic = sc.test_set()[0];
    let mut leg = Leg::new(&sc, &ic).unwrap();
    let s0 = leg.state();
    let err = leg
        .step(Torque {
            hip_nm: f64::NAN,
            knee_nm: 0.0,
        })
        .unwrap_err();
    assert!(
        matches!(err, SimError::NonFiniteTorque { step: 0, .. }),
        "{err}"
    );
    assert_eq!(bits(&leg.state()), bits(&s0));
    assert_eq!(leg.outcome(), None);
    let bad = InitialCondition {
        alpha_tgt_rad: 4.0,
        ..ic
    };
    assert!(matches!(
        Leg::new(&sc, &bad),
        Err(SimError::TargetOutOfRange { .. })
    ));
    let bad = InitialCondition {
        hip_velocity_rad_s: f64::INFINITY,
        ..ic
    };
    assert!(matches!(
        Leg::new(&sc, &bad),
        Err(SimError::NonFiniteInitialState { .. })
    ));
}
