//! One simulation step with the target controller in the loop: kinematics and features of
//! the current state, the controller's phase machine and torque terms, one RK4 step.
//! Also the bare RK4 step and a whole default swing, for comparison.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use swingleg_sim::{
    Controller, Observation, Scenario, State, TargetController, Torque, features, kinematics,
    rk4_step, rollout,
};

fn bench(c: &mut Criterion) {
    let sc = Scenario::default();
    let ic = sc.training_set()[0];
    let p = *sc.plant();
    let dt = sc.dt_s();
    let s0 = sc.initial_state(&ic);

    c.bench_function("rk4_step (bare)", |b| {
        let tau = Torque {
            hip_nm: 1.0,
            knee_nm: -1.0,
        };
        b.iter(|| rk4_step(black_box(&p), black_box(s0), black_box(tau), black_box(dt)))
    });

    c.bench_function("target controller + rk4_step", |b| {
        let mut ctrl = TargetController::new(&sc);
        ctrl.reset(&ic);
        let mut s: State = s0;
        let mut step = 0usize;
        b.iter(|| {
            // Restart the swing every 200 steps so the state stays in the swing's range.
            if step == 200 {
                step = 0;
                s = s0;
                ctrl.reset(&ic);
            }
            let kin = kinematics(&p, &s);
            let obs = Observation {
                step,
                t_s: step as f64 * dt,
                state: s,
                kinematics: kin,
                alpha_tgt_rad: ic.alpha_tgt_rad,
                features: features(&s, ic.alpha_tgt_rad, &kin),
                scenario: &sc,
            };
            let tau = ctrl.control(black_box(&obs)).expect("target controller");
            s = rk4_step(&p, s, tau, dt);
            step += 1;
            black_box(s)
        })
    });

    // A whole swing through `rollout` (recording included); criterion's throughput line gives
    // the time per step.
    let steps = rollout(&sc, &ic, &mut TargetController::new(&sc))
        .expect("swing")
        .len();
    let mut group = c.benchmark_group("rollout");
    group.throughput(Throughput::Elements(steps as u64));
    group.bench_function("one default swing", |b| {
        b.iter(|| {
            let mut ctrl = TargetController::new(&sc);
            rollout(&sc, black_box(&ic), &mut ctrl).expect("swing")
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
