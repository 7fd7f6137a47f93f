//! The target controller's terms and phase machine (`docs/spec.md#target-controller`), checked
//! branch by branch on hand-made states: flex only in Phase 1; the hold term's three branches
//! (including the corrected "Φ̇_k > 0" condition of the second one and its clamp at 0); the
//! stop term's window α < α_thr, α̇ < α̇_max; extension only in Phase 4; the hip's PD law and its
//! −2 (τ_stop + τ_ext) compensation; sums; and the phase machine's latching and order.

use approx::assert_relative_eq;
use swingleg_sim::{
    Controller, ControllerGains, InitialCondition, Kinematics, Phase, PhaseMachine, PlantParams,
    Scenario, State, TargetController, kinematics, target_terms,
};

fn kin_of(alpha: f64, alpha_rate: f64, length: f64) -> Kinematics {
    Kinematics {
        leg_angle_rad: alpha,
        leg_angle_rate_rad_s: alpha_rate,
        leg_length_m: length,
        knee_x_m: 0.0,
        knee_y_m: 0.0,
        foot_x_m: 0.0,
        foot_y_m: 0.0,
    }
}

fn state_with_knee_rate(dk: f64) -> State {
    State {
        hip_angle_rad: 3.0,
        knee_angle_rad: 2.5,
        hip_velocity_rad_s: 0.0,
        knee_velocity_rad_s: dk,
    }
}

const TGT: f64 = 1.2;

#[test]
fn flex_term_only_in_phase_1_and_only_for_forward_swing() {
    let g = ControllerGains::default();
    let s = state_with_knee_rate(-1.0);
    let t = target_terms(&g, Phase::Flex, TGT, &s, &kin_of(2.0, -3.0, 0.9), 1.0);
    assert_relative_eq!(t.knee_flex_nm, 23.0 * -3.0);
    assert_eq!(t.knee_hold_nm, 0.0);
    let t = target_terms(&g, Phase::Flex, TGT, &s, &kin_of(2.0, 1.0, 0.9), 1.0);
    assert_eq!(t.knee_flex_nm, 0.0);
    for ph in [Phase::Hold, Phase::Stop, Phase::Extend] {
        let t = target_terms(&g, ph, TGT, &s, &kin_of(2.0, -3.0, 0.9), 1.0);
        assert_eq!(t.knee_flex_nm, 0.0);
    }
}

#[test]
fn hold_term_has_three_branches() {
    let g = ControllerGains::default();
    // Flexing knee: damping −k2 Φ̇_k.
    let t = target_terms(
        &g,
        Phase::Hold,
        TGT,
        &state_with_knee_rate(-2.0),
        &kin_of(1.5, -1.0, 0.9),
        1.0,
    );
    assert_relative_eq!(t.knee_hold_nm, 8.0);
    // Extending faster than the leg swings forward, α > α_tgt: braking −k2 Φ̇_k (α−α_tgt)(Φ̇_k+α̇).
    let (a, ar, dk) = (1.5, -1.0, 2.0);
    let t = target_terms(
        &g,
        Phase::Hold,
        TGT,
        &state_with_knee_rate(dk),
        &kin_of(a, ar, 0.9),
        1.0,
    );
    assert_relative_eq!(t.knee_hold_nm, -4.0 * dk * (a - TGT) * (dk + ar));
    assert!(t.knee_hold_nm < 0.0);
    // Same but α < α_tgt: the product is positive and clamped to 0.
    let t = target_terms(
        &g,
        Phase::Hold,
        TGT,
        &state_with_knee_rate(dk),
        &kin_of(1.0, ar, 0.9),
        1.0,
    );
    assert_eq!(t.knee_hold_nm, 0.0);
    // Extending slower than −α̇: 0.
    let t = target_terms(
        &g,
        Phase::Hold,
        TGT,
        &state_with_knee_rate(0.5),
        &kin_of(a, -1.0, 0.9),
        1.0,
    );
    assert_eq!(t.knee_hold_nm, 0.0);
    // Hold stays on in Phases 3 and 4, off in Phase 1.
    for (ph, on) in [
        (Phase::Flex, false),
        (Phase::Stop, true),
        (Phase::Extend, true),
    ] {
        let t = target_terms(
            &g,
            ph,
            TGT,
            &state_with_knee_rate(-2.0),
            &kin_of(1.5, -1.0, 0.9),
            1.0,
        );
        assert_eq!(t.knee_hold_nm != 0.0, on, "{ph:?}");
    }
}

#[test]
fn stop_term_window_and_hip_compensation() {
    let g = ControllerGains::default();
    let thr = TGT + 8f64.to_radians();
    let s = state_with_knee_rate(-0.0);
    let (a, ar) = (thr - 0.1, -2.0);
    let t = target_terms(&g, Phase::Stop, TGT, &s, &kin_of(a, ar, 0.9), 1.0);
    let stop = -250.0 * 0.1 * (1.0 - ar / 10.0);
    assert_relative_eq!(t.knee_stop_nm, stop, epsilon = 1e-12);
    assert_relative_eq!(t.hip_pd_nm, 110.0 * (TGT - a) - 8.5 * ar, epsilon = 1e-12);
    assert_relative_eq!(t.hip_comp_nm, -2.0 * stop, epsilon = 1e-12);
    assert_relative_eq!(t.hip_nm, t.hip_pd_nm + t.hip_comp_nm);
    assert_eq!(t.knee_ext_nm, 0.0);
    // Outside the window: α ≥ α_thr, or α̇ ≥ α̇_max; and never in Phases 1–2.
    for k in [kin_of(thr + 0.01, ar, 0.9), kin_of(a, 10.0, 0.9)] {
        assert_eq!(
            target_terms(&g, Phase::Stop, TGT, &s, &k, 1.0).knee_stop_nm,
            0.0
        );
    }
    let t = target_terms(&g, Phase::Hold, TGT, &s, &kin_of(a, ar, 0.9), 1.0);
    assert_eq!((t.knee_stop_nm, t.hip_comp_nm), (0.0, 0.0));
}

#[test]
fn extension_only_in_phase_4_and_terms_sum() {
    let g = ControllerGains::default();
    let s = state_with_knee_rate(-1.0);
    let k = kin_of(1.1, 0.5, 0.8);
    let t = target_terms(&g, Phase::Extend, TGT, &s, &k, 1.0);
    assert_relative_eq!(t.knee_ext_nm, 200.0 * 0.2, epsilon = 1e-12);
    assert_relative_eq!(t.hip_comp_nm, -2.0 * (t.knee_stop_nm + t.knee_ext_nm));
    assert_relative_eq!(
        t.knee_nm,
        t.knee_flex_nm + t.knee_hold_nm + t.knee_stop_nm + t.knee_ext_nm
    );
    assert_eq!(
        target_terms(&g, Phase::Stop, TGT, &s, &k, 1.0).knee_ext_nm,
        0.0
    );
}

#[test]
fn phase_machine_is_latched_and_ordered() {
    let g = ControllerGains::default();
    let mut m = PhaseMachine::new();
    let thr = TGT + 8f64.to_radians();
    // Leg still long: stays in 1 even if α < α_thr.
    assert_eq!(
        m.update(&g, TGT, &kin_of(thr - 0.1, -1.0, 0.99), 1.0),
        Phase::Flex
    );
    assert_eq!(
        m.update(&g, TGT, &kin_of(2.0, -1.0, 0.94), 1.0),
        Phase::Hold
    );
    // Leg long again: latched in 2.
    assert_eq!(m.update(&g, TGT, &kin_of(2.0, -1.0, 1.0), 1.0), Phase::Hold);
    assert_eq!(
        m.update(&g, TGT, &kin_of(thr - 0.01, -1.0, 1.0), 1.0),
        Phase::Stop
    );
    // Back above α_thr: still 3 until α̇ ≥ 0.
    assert_eq!(
        m.update(&g, TGT, &kin_of(thr + 0.1, -0.1, 1.0), 1.0),
        Phase::Stop
    );
    assert_eq!(
        m.update(&g, TGT, &kin_of(thr + 0.1, 0.0, 1.0), 1.0),
        Phase::Extend
    );
    assert_eq!(
        m.update(&g, TGT, &kin_of(2.0, -5.0, 1.0), 1.0),
        Phase::Extend
    );
    assert_eq!(Phase::Extend.as_u8(), 4);
    m.reset();
    assert_eq!(m.phase(), Phase::Flex);
    // Several conditions at once cascade within one update.
    assert_eq!(
        m.update(&g, TGT, &kin_of(thr - 0.1, 0.5, 0.5), 1.0),
        Phase::Extend
    );
}

#[test]
fn target_controller_resets_and_reports_its_phase_and_terms() {
    let sc = Scenario::default();
    let p = PlantParams::default();
    let mut c = TargetController::new(&sc);
    let ic = InitialCondition {
        alpha_tgt_rad: TGT,
        hip_velocity_rad_s: -2.0,
        knee_velocity_rad_s: -4.0,
    };
    c.reset(&ic);
    assert_eq!(c.phase(), 1);
    // α = 1.0 < α_thr, α̇ = 0.75 ≥ 0, l ≈ 0.48 m: all three transitions at once.
    let s = State {
        hip_angle_rad: 1.5,
        knee_angle_rad: 1.0,
        hip_velocity_rad_s: 1.0,
        knee_velocity_rad_s: 0.5,
    };
    let t = c.terms(TGT, &s, &kinematics(&p, &s));
    assert_eq!(c.phase(), 4);
    assert_eq!(c.last_terms(), &t);
    c.reset(&ic);
    assert_eq!(c.phase(), 1);
}
