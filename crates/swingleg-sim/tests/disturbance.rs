//! Disturbed swings: a push changes the swing exactly over its steps, zero noise is the
//! undisturbed swing bit for bit, the draws are the same for every controller, the stepped leg
//! follows the rollout, and the work–energy balance holds with the push's work counted.

use swingleg_sim::{
    Controller, DisturbanceConfig, Leg, Noise, NoiseConfig, Outcome, PlantScale, Push, PushConfig,
    Scenario, State, SwingDisturbance, TargetController, Torque, mechanical_energy_j, rollout,
    rollout_disturbed,
};

fn bits(s: &State) -> [u64; 4] {
    [
        s.hip_angle_rad.to_bits(),
        s.knee_angle_rad.to_bits(),
        s.hip_velocity_rad_s.to_bits(),
        s.knee_velocity_rad_s.to_bits(),
    ]
}

fn push(start_step: usize, steps: usize, hip_nm: f64, knee_nm: f64) -> SwingDisturbance {
    SwingDisturbance {
        push: Some(Push {
            start_step,
            steps,
            torque: Torque { hip_nm, knee_nm },
        }),
        ..SwingDisturbance::default()
    }
}

#[test]
fn a_push_changes_the_swing_exactly_over_its_steps() {
    let sc = Scenario::default();
    let ic = sc.test_set()[3];
    // Open loop (a constant torque), so that only the push differs step by step.
    let mut constant = |_: &swingleg_sim::Observation<'_>| {
        Ok::<_, swingleg_sim::ControlError>(Torque {
            hip_nm: -20.0,
            knee_nm: 5.0,
        })
    };
    let free = rollout(&sc, &ic, &mut constant).unwrap();
    let (start, steps) = (100, 20);
    let pushed =
        rollout_disturbed(&sc, &ic, &mut constant, &push(start, steps, 50.0, -10.0)).unwrap();
    // States up to and including the push's first step's start are the same, bit for bit.
    for i in 0..=start {
        assert_eq!(bits(&free.states[i]), bits(&pushed.states[i]), "step {i}");
    }
    // From the first pushed step on, every state differs.
    for i in start + 1..=start + steps {
        assert_ne!(bits(&free.states[i]), bits(&pushed.states[i]), "step {i}");
    }
    // The recorded torques are the commanded ones; the push is recorded apart.
    assert_eq!(
        free.torques[..start + steps],
        pushed.torques[..start + steps]
    );
    assert_eq!(pushed.disturbance.push.unwrap().start_step, start);
    // The same push applied as an open-loop torque change gives the same states, bit for bit:
    // the push is added to the held torque over exactly its steps and nowhere else.
    let mut by_hand = |o: &swingleg_sim::Observation<'_>| {
        let extra = if (start..start + steps).contains(&o.step) {
            (50.0, -10.0)
        } else {
            (0.0, 0.0)
        };
        Ok::<_, swingleg_sim::ControlError>(Torque {
            hip_nm: -20.0 + extra.0,
            knee_nm: 5.0 + extra.1,
        })
    };
    let hand = rollout(&sc, &ic, &mut by_hand).unwrap();
    assert_eq!(hand.states.len(), pushed.states.len());
    for (a, b) in hand.states.iter().zip(&pushed.states) {
        assert_eq!(bits(a), bits(b));
    }
}

#[test]
fn nothing_disturbed_and_zero_noise_are_the_undisturbed_swing_bit_for_bit() {
    let sc = Scenario::default();
    for ic in sc.test_set().iter().take(5) {
        let free = rollout(&sc, ic, &mut TargetController::new(&sc)).unwrap();
        let none = rollout_disturbed(
            &sc,
            ic,
            &mut TargetController::new(&sc),
            &SwingDisturbance::default(),
        )
        .unwrap();
        assert_eq!(free, none);
        let zero_noise = SwingDisturbance {
            noise: Some(Noise {
                sigma: [0.0; 4],
                seed: 9,
            }),
            ..SwingDisturbance::default()
        };
        let z = rollout_disturbed(&sc, ic, &mut TargetController::new(&sc), &zero_noise).unwrap();
        assert_eq!(free.states, z.states);
        assert_eq!(free.torques, z.torques);
        assert_eq!(free.features, z.features);
        assert_eq!(free.alpha_end_rad, z.alpha_end_rad);
        // A unit plant scale is the scenario's plant.
        let cfg = DisturbanceConfig::default();
        assert!(cfg.draw(&sc, 0, 300).is_none());
    }
}

#[test]
fn noise_changes_what_the_controller_sees_not_the_state_it_records() {
    let sc = Scenario::default();
    let ic = sc.test_set()[0];
    let d = SwingDisturbance {
        noise: Some(Noise {
            sigma: [0.01, 0.01, 0.1, 0.1],
            seed: 4,
        }),
        ..SwingDisturbance::default()
    };
    let sw = rollout_disturbed(&sc, &ic, &mut TargetController::new(&sc), &d).unwrap();
    assert_eq!(sw.observed.len(), sw.states.len());
    assert_ne!(sw.observed[0], sw.states[0]);
    let err = sw.observed[0].hip_angle_rad - sw.states[0].hip_angle_rad;
    assert!(err.abs() < 0.06, "{err}");
    // The features are those of the observed state.
    let kin = swingleg_sim::kinematics(sc.plant(), &sw.observed[5]);
    assert_eq!(
        sw.features[5],
        swingleg_sim::features(&sw.observed[5], ic.alpha_tgt_rad, &kin)
    );
    // The same draw for any controller: a second run sees the same noise at every step.
    let again = rollout_disturbed(&sc, &ic, &mut TargetController::new(&sc), &d).unwrap();
    assert_eq!(sw, again);
}

#[test]
fn the_stepped_leg_follows_the_disturbed_rollout_bit_for_bit() {
    let sc = Scenario::default();
    let cfg = DisturbanceConfig {
        push: PushConfig {
            hip_nm: 150.0,
            knee_nm: 40.0,
            ..PushConfig::default()
        },
        noise: NoiseConfig {
            hip_angle_rad: 0.005,
            knee_velocity_rad_s: 0.1,
            ..NoiseConfig::default()
        },
        plant_scale: PlantScale {
            shank_mass: 1.1,
            thigh_length: 0.95,
            ..PlantScale::default()
        },
        ..DisturbanceConfig::default()
    };
    cfg.validate(&sc).unwrap();
    for (i, ic) in sc.test_set().iter().enumerate().take(6) {
        let d = cfg.draw(&sc, i, 300);
        let swing = rollout_disturbed(&sc, ic, &mut TargetController::new(&sc), &d).unwrap();
        let mut leg = Leg::disturbed(&sc, ic, &d).unwrap();
        let mut ctrl = TargetController::new(&sc);
        ctrl.reset(ic);
        let mut k = 0;
        while leg.outcome().is_none() {
            assert_eq!(
                bits(&leg.state()),
                bits(&swing.states[k]),
                "swing {i} step {k}"
            );
            assert_eq!(leg.features(), swing.features[k]);
            let tau = ctrl
                .terms(
                    ic.alpha_tgt_rad,
                    &leg.observed_state(),
                    &leg.observed_kinematics(),
                )
                .torque();
            leg.step(tau).unwrap();
            k += 1;
        }
        assert_eq!(leg.outcome(), Some(swing.outcome));
        assert_eq!(bits(&leg.state()), bits(&swing.final_state));
        assert_eq!(leg.alpha_end_rad(), swing.alpha_end_rad);
    }
}

#[test]
fn the_push_does_the_work_that_the_energy_balance_misses() {
    // Work–energy balance on the true plant, the push's power included: the torque held
    // during step i is commanded + push, so Σ (τ + f)·q̇ dt ≈ ΔE.
    let sc = Scenario::default();
    let ic = sc.test_set()[1];
    let d = push(80, 40, 200.0, -60.0);
    let sw = rollout_disturbed(&sc, &ic, &mut TargetController::new(&sc), &d).unwrap();
    assert_eq!(sw.outcome, Outcome::Touchdown);
    let p = sc.plant();
    let mut work = 0.0;
    let (mut work_without_push, dt) = (0.0, sc.dt_s());
    for i in 0..sw.states.len() {
        let s0 = sw.states[i];
        let s1 = sw.states.get(i + 1).copied().unwrap_or(sw.final_state);
        let f = d.push_at(i);
        let (th, tk) = (
            sw.torques[i].hip_nm + f.hip_nm,
            sw.torques[i].knee_nm + f.knee_nm,
        );
        // Trapezoid on the velocities, torque held over the step.
        let dh = 0.5 * (s0.hip_velocity_rad_s + s1.hip_velocity_rad_s) * dt;
        let dk = 0.5 * (s0.knee_velocity_rad_s + s1.knee_velocity_rad_s) * dt;
        work += th * dh + tk * dk;
        work_without_push += sw.torques[i].hip_nm * dh + sw.torques[i].knee_nm * dk;
    }
    let de = mechanical_energy_j(p, &sw.final_state) - mechanical_energy_j(p, &sw.states[0]);
    assert!(
        (work - de).abs() < 0.02 * de.abs().max(1.0),
        "work {work} J, ΔE {de} J"
    );
    assert!(
        (work_without_push - de).abs() > 10.0 * (work - de).abs(),
        "the push's work should show: {work_without_push} vs {work} for ΔE {de}"
    );
}
