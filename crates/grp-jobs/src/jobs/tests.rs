use super::*;
use crate::config::RunConfig;
use swingleg_sim::sample_initial_conditions;

/// A quickly trained pair (few swings, few episodes): good enough to land some swings and
/// miss others, which is what the bookkeeping below must handle.
fn small_pair() -> (Scenario, ModelPair) {
    let mut cfg = RunConfig::default();
    cfg.scenario.train_swings = 10;
    cfg.hip.episodes = 30;
    cfg.knee.episodes = 30;
    let run = cfg.validate().unwrap();
    let demos = Demonstrations::generate(&run.scenario, &run.scenario.training_set()).unwrap();
    let trained = train_pair(&run, &demos, &|_, _| ControlFlow::Continue(())).unwrap();
    (run.scenario, trained.models)
}

#[test]
fn gap_and_fit_match_separately_simulated_target_swings() {
    let (sc, pair) = small_pair();
    let ics = sample_initial_conditions(&sc, 6, 99);
    let ev = evaluate(&sc, &pair.hip, &pair.knee, &ics).unwrap();
    let r = &ev.report;
    let (mut gaps, mut sq, mut n) = (Vec::new(), [0.0f64; 2], 0usize);
    for (i, ic) in ics.iter().enumerate() {
        // The target's swing simulated on its own, the learned one likewise.
        let target = rollout(&sc, ic, &mut TargetController::new(&sc)).unwrap();
        let learned = rollout(&sc, ic, &mut LearnedController::new(&pair.hip, &pair.knee));
        let learned = learned.unwrap();
        let want = match (target.alpha_end_rad, learned.alpha_end_rad) {
            (Some(t), Some(l)) => Some((l - t).abs().to_degrees()),
            _ => None,
        };
        let got = r.swings[i].gap_deg;
        match (want, got) {
            (Some(w), Some(g)) => assert!((w - g).abs() < 1e-9, "swing {i}: {w} vs {g}"),
            (None, None) => {}
            _ => panic!("swing {i}: gap {got:?}, expected {want:?}"),
        }
        gaps.extend(want);
        // The fit: each model fed the target swing's features from a fresh state.
        let (mut vh, mut vk) = (
            LayerValues::for_model(&pair.hip),
            LayerValues::for_model(&pair.knee),
        );
        for (x, t) in target.features.iter().zip(&target.torques) {
            pair.hip.forward(x, &mut vh).unwrap();
            pair.knee.forward(x, &mut vk).unwrap();
            sq[0] += (vh.total - t.hip_nm).powi(2);
            sq[1] += (vk.total - t.knee_nm).powi(2);
            n += 1;
        }
    }
    assert_eq!(r.imitation.swings, gaps.len());
    assert!(!gaps.is_empty(), "no swing with two touchdowns: {r:?}");
    let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
    let max = gaps.iter().copied().fold(f64::MIN, f64::max);
    assert!((r.imitation.mean_gap_deg.unwrap() - mean).abs() < 1e-9);
    assert!((r.imitation.max_gap_deg.unwrap() - max).abs() < 1e-9);
    let hip = (sq[0] / n as f64).sqrt();
    let knee = (sq[1] / n as f64).sqrt();
    assert!((r.fit.hip_rmse_nm - hip).abs() < 1e-9 * (1.0 + hip));
    assert!((r.fit.knee_rmse_nm - knee).abs() < 1e-9 * (1.0 + knee));
    assert!(r.fit.knee_rmse_nm > 0.0);
}

/// Streaming in chunks gives the report of the whole evaluation bit for bit, hands the
/// swings on in order, and records the layers only when asked.
#[test]
fn a_streamed_evaluation_is_the_evaluation() {
    let (sc, pair) = small_pair();
    let n = EVAL_CHUNK + 7;
    let ics = sample_initial_conditions(&sc, n, 5);
    let whole = evaluate(&sc, &pair.hip, &pair.knee, &ics).unwrap();
    for record in [true, false] {
        let mut seen = Vec::new();
        let report = evaluate_streaming(
            &sc,
            &pair.hip,
            &pair.knee,
            &crate::policy::Guard::default(),
            &ics,
            record,
            |i, s| Ok::<_, ()>((i, s.policy.len())),
            |i, s, (j, steps)| {
                assert_eq!(i, j);
                assert_eq!(steps, if record { s.learned.len() } else { 0 });
                assert_eq!(s.target, whole.swings[i].target);
                assert_eq!(s.learned, whole.swings[i].learned);
                seen.push(i);
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(seen, (0..n).collect::<Vec<_>>());
        assert_eq!(report, whole.report);
        assert_eq!(
            serde_json::to_string(&report).unwrap(),
            serde_json::to_string(&whole.report).unwrap()
        );
    }
    // A consumer's error stops the evaluation and is returned as such.
    let r = evaluate_streaming(
        &sc,
        &pair.hip,
        &pair.knee,
        &crate::policy::Guard::default(),
        &ics,
        false,
        |_, _| Ok(()),
        |i, _, ()| {
            if i == 3 { Err("disk full") } else { Ok(()) }
        },
    );
    assert!(matches!(r, Err(StreamError::Sink("disk full"))));
}

/// Issue 14: a scenario where the target controller cannot land is an error, not a
/// training set.
#[test]
fn failed_demonstrations_are_an_error() {
    // 10 ms swings: the foot cannot reach the ground, every demonstration times out.
    let cfg = swingleg_sim::ScenarioConfig {
        t_max_s: 0.01,
        ..Default::default()
    };
    let sc = cfg.validate().unwrap();
    let ics = sample_initial_conditions(&sc, 4, 1);
    let e = Demonstrations::generate(&sc, &ics).unwrap_err();
    assert!(
        matches!(e, JobError::Demonstrations { total: 4, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("demonstrations failed"), "{e}");
    // Every swing out of time: the hint is the time, not the plant.
    assert!(
        e.to_string().contains("raise `scenario.t_max_s`") && !e.to_string().contains("gains"),
        "{e}"
    );
    let sc = swingleg_sim::ScenarioConfig::default().validate().unwrap();
    assert!(Demonstrations::generate(&sc, &sample_initial_conditions(&sc, 4, 1)).is_ok());
}

#[test]
fn the_gap_needs_two_touchdowns() {
    let td = |a: f64| SwingResult {
        outcome: Outcome::Touchdown,
        alpha_end_deg: Some(a),
        error_deg: Some(0.0),
    };
    let timeout = SwingResult {
        outcome: Outcome::Timeout,
        alpha_end_deg: None,
        error_deg: None,
    };
    assert_eq!(gap_deg(&td(60.0), &td(62.5)), Some(2.5));
    assert_eq!(gap_deg(&td(62.5), &td(60.0)), Some(2.5));
    assert_eq!(gap_deg(&td(60.0), &timeout), None);
    assert_eq!(gap_deg(&timeout, &td(60.0)), None);
    let im = Imitation::of([Some(1.0), None, Some(3.0)]);
    assert_eq!(
        im,
        Imitation {
            mean_gap_deg: Some(2.0),
            max_gap_deg: Some(3.0),
            swings: 2
        }
    );
    assert_eq!(Imitation::of([None]).mean_gap_deg, None);
}

/// With the defaults the hip and the knee are segmented together: `train_pair` gives what
/// `train_together` and then `choose_switches` (the path of `grp reproduce`'s `defaults`
/// recipe) give, both models keep
/// the same layers with the same switch detectors, and `shared_segments = false` gives
/// another pair, the one each joint trained alone gives.
#[test]
fn the_defaults_train_the_joints_together_and_reproduce_trains_the_same_pair() {
    let mut cfg = RunConfig::default();
    cfg.scenario.train_swings = 6;
    cfg.hip.episodes = 60; // one segmentation (after 50 episodes), the last: merging follows
    cfg.knee.episodes = 60;
    let run = cfg.validate().unwrap();
    let demos = Demonstrations::generate(&run.scenario, &run.scenario.training_set()).unwrap();
    let go = &|_: Joint, _: &EpisodeMetrics| ControlFlow::Continue(());
    let pair = train_pair(&run, &demos, go).unwrap().models;
    let seeds = [Joint::Hip, Joint::Knee].map(|j| learner_seed(run.config.seed, j));
    let [hip, knee] = train_together(
        [
            (&run.hip, Joint::Hip, seeds[0]),
            (&run.knee, Joint::Knee, seeds[1]),
        ],
        &demos,
        go,
    )
    .unwrap();
    // …then the switch choice, which `train_pair` runs and reproduce runs on the recipe.
    let together = ModelPair {
        scenario: run.config.scenario.clone(),
        hip: hip.model,
        knee: knee.model,
    };
    let (chosen, _) =
        choose_switches(&run.scenario, &run.config.switch_choice, &demos, &together).unwrap();
    assert!(
        chosen.content_hash() == pair.content_hash(),
        "train_pair is train_together and then choose_switches"
    );
    assert_eq!(pair.hip.live_layers(), pair.knee.live_layers());
    for k in 1..pair.hip.live_layers() {
        assert_eq!(
            pair.hip.rp_weights(k),
            pair.knee.rp_weights(k),
            "detector {k}"
        );
        assert_eq!(pair.hip.rp_bias(k), pair.knee.rp_bias(k), "detector {k}");
    }
    let apart = RunConfig {
        shared_segments: false,
        ..cfg
    }
    .validate()
    .unwrap();
    let alone = train_pair(&apart, &demos, go).unwrap().models;
    let knee_alone = train_joint(&apart.knee, &demos, Joint::Knee, seeds[1], go).unwrap();
    assert_eq!(alone.knee, knee_alone.model);
    assert_ne!(alone.knee, pair.knee);
}

/// The switch choice after training: each detector it reports as chosen is the zero crossing
/// of its angle, the others are the calibrated pair's; the chosen pair lands the training
/// swings as the report says (checked by a separate evaluation), no farther than before, and
/// fits neither joint worse than the bound; the result does not depend on the thread count.
#[test]
fn the_switch_choice_is_what_it_reports() {
    let mut cfg = RunConfig::default();
    cfg.scenario.train_swings = 10;
    cfg.hip.episodes = 150;
    cfg.knee.episodes = 150;
    cfg.switch_choice.angles = 8;
    cfg.switch_choice.fit_tolerance = 0.5;
    cfg.switch_choice.enabled = false;
    let plain = cfg.validate().unwrap();
    cfg.switch_choice.enabled = true;
    let run = cfg.validate().unwrap();
    let sc = &run.scenario;
    let demos = Demonstrations::generate(sc, &sc.training_set()).unwrap();
    let go = &|_: Joint, _: &EpisodeMetrics| ControlFlow::Continue(());
    let calibrated = train_pair(&plain, &demos, go).unwrap();
    assert!(calibrated.switch_choice.is_none());
    let trained = train_pair(&run, &demos, go).unwrap();
    let report = trained.switch_choice.clone().unwrap();
    let (c, chosen) = (&calibrated.models, &trained.models);
    let live = c.knee.live_layers();
    assert_eq!(
        report.detectors.iter().map(|d| d.layer).collect::<Vec<_>>(),
        (1..live).collect::<Vec<_>>()
    );
    assert_eq!(report.candidates, 8 * (live - 1));
    assert!(
        report.detectors.iter().any(|d| d.angle_deg.is_some()),
        "{report:?}"
    );
    for d in &report.detectors {
        for (before, after) in [(&c.hip, &chosen.hip), (&c.knee, &chosen.knee)] {
            let want = match d.angle_deg {
                Some(a) => zero_crossing_detector(before, d.layer, a.to_radians()).unwrap(),
                None => before.clone(),
            };
            assert_eq!(after.rp_weights(d.layer), want.rp_weights(d.layer));
            assert_eq!(after.rp_bias(d.layer), want.rp_bias(d.layer));
        }
        assert_eq!(
            chosen.hip.generator_weights(d.layer),
            c.hip.generator_weights(d.layer)
        );
    }
    let on_training = |p: &ModelPair| {
        evaluate(sc, &p.hip, &p.knee, &sc.training_set())
            .unwrap()
            .report
    };
    let (e0, e1) = (on_training(c), on_training(chosen));
    assert!(all_touchdown(&e1.learned));
    assert_eq!(e0.imitation.mean_gap_deg, report.training_gap_before_deg);
    assert_eq!(e1.imitation.mean_gap_deg, report.training_gap_after_deg);
    assert!(
        e1.imitation.mean_gap_deg < e0.imitation.mean_gap_deg,
        "{report:?}"
    );
    assert_eq!((&e0.fit, &e1.fit), (&report.fit_before, &report.fit_after));
    assert!(e1.fit.hip_rmse_nm <= 1.5 * e0.fit.hip_rmse_nm);
    assert!(e1.fit.knee_rmse_nm <= 1.5 * e0.fit.knee_rmse_nm);
    // One thread gives the same pair.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let alone = pool.install(|| choose_switches(sc, &run.config.switch_choice, &demos, c));
    let (alone, alone_report) = alone.unwrap();
    assert_eq!(alone.content_hash(), chosen.content_hash());
    assert_eq!(alone_report, report);
    // A pair that is not latched is refused, naming what it needs.
    let mut soft = c.clone();
    soft.knee = Grp::new(&grp_core::GrpConfig::per_step().validate().unwrap(), 1);
    let e = choose_switches(sc, &run.config.switch_choice, &demos, &soft).unwrap_err();
    assert!(e.to_string().contains("latched"), "{e}");
}

/// `[demonstrations] pushed_copies`: copy c of each training swing is the target controller's
/// swing under c / K of the push, labelled with the target's own torque, after the nominal
/// swings; without copies the demonstrations are the nominal ones.
#[test]
fn pushed_copies_follow_the_nominal_demonstrations() {
    let toml = "[scenario]\ntrain_swings = 3\n[demonstrations]\npushed_copies = 2\n\
                [demonstrations.push]\nhip_nm = 100.0\nknee_nm = 30.0\n";
    let run = RunConfig::from_toml(toml).unwrap().validate().unwrap();
    let sc = &run.scenario;
    let demos = Demonstrations::for_run(&run).unwrap();
    let nominal = Demonstrations::generate(sc, &sc.training_set()).unwrap();
    assert_eq!(demos.swings.len(), 9);
    assert_eq!(demos.swings[..3], nominal.swings[..]);
    for (j, sw) in demos.swings[3..].iter().enumerate() {
        let (c, i) = (j / 3 + 1, j % 3);
        let push = sw.disturbance.push.expect("a pushed copy");
        assert_eq!(push.torque.hip_nm.abs(), 100.0 * c as f64 / 2.0);
        assert_eq!(push.torque.knee_nm.abs(), 30.0 * c as f64 / 2.0);
        assert_eq!(sw.initial, nominal.swings[i].initial);
        assert_ne!(sw.states, nominal.swings[i].states);
        // The labels are what the target commanded along the pushed swing.
        let again = rollout_disturbed(
            sc,
            &sw.initial,
            &mut TargetController::new(sc),
            &sw.disturbance,
        )
        .unwrap();
        assert_eq!(again.torques, sw.torques);
    }
    let plain = RunConfig::from_toml("[scenario]\ntrain_swings = 3\n")
        .unwrap()
        .validate()
        .unwrap();
    assert_eq!(
        Demonstrations::for_run(&plain).unwrap().swings,
        nominal.swings
    );
    let e = RunConfig::from_toml(
        "[demonstrations]\npushed_copies = 1\n[demonstrations.push]\nhip_nm = -5.0\n",
    )
    .unwrap()
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("demonstrations.push.hip_nm"), "{e}");
}

/// Under `[scenario.disturbance]` the target and the learned pair of each evaluation swing meet
/// the same push and noise, drawn from the swing's index: a chunked, streamed evaluation gives
/// the report of the whole one.
#[test]
fn an_evaluation_gives_every_controller_the_same_draws() {
    let (sc, pair) = small_pair();
    let mut d = sc.disturbance().clone();
    d.push.hip_nm = 150.0;
    d.noise.knee_velocity_rad_s = 0.1;
    let sc = sc.with_disturbance(d).unwrap();
    let ics = sample_initial_conditions(&sc, 20, 8);
    let ev = evaluate(&sc, &pair.hip, &pair.knee, &ics).unwrap();
    for (i, s) in ev.swings.iter().enumerate() {
        assert_eq!(s.target.disturbance, s.learned.disturbance, "swing {i}");
        assert!(s.target.disturbance.push.is_some() && s.target.disturbance.noise.is_some());
        let n = s.target.observed.len().min(s.learned.observed.len());
        // The same noise at the same step: the observations differ from the states by the
        // same draws only where the states agree (step 0, the shared start).
        assert_eq!(
            s.target.observed[0].knee_velocity_rad_s - s.target.states[0].knee_velocity_rad_s,
            s.learned.observed[0].knee_velocity_rad_s - s.learned.states[0].knee_velocity_rad_s
        );
        assert!(n > 0);
    }
    let streamed = evaluate_streaming(
        &sc,
        &pair.hip,
        &pair.knee,
        &crate::policy::Guard::default(),
        &ics,
        false,
        |_, _| Ok::<(), ()>(()),
        |_, _, _| Ok(()),
    )
    .unwrap();
    assert_eq!(streamed, ev.report);
}

/// Golden bits of the default pipeline: the run's defaults (six layers per joint, the shared
/// segmentation, the merge and split searches, calibration and the closed-loop switch choice),
/// on 6 training swings and 120 episodes so that the test takes seconds, give this model hash
/// with one thread and with two. A change to the arithmetic or order of training, segmentation,
/// calibration or the switch choice changes it (at this size the searches refuse every
/// candidate; what they retire and split is checked in grp-core's `segments` and `split`
/// tests); a change meant to alter results must say so and update the hash.
#[test]
fn the_default_pipeline_is_pinned_and_the_thread_count_does_not_matter() {
    let toml = "[scenario]\ntrain_swings = 6\n[hip]\nepisodes = 120\n[knee]\nepisodes = 120\n";
    let run = RunConfig::from_toml(toml).unwrap().validate().unwrap();
    assert!(run.config.segmented_together() && run.config.chooses_switches());
    let demos = Demonstrations::for_run(&run).unwrap();
    let go = &|_: Joint, _: &EpisodeMetrics| ControlFlow::Continue(());
    let hash = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let pair = pool.install(|| train_pair(&run, &demos, go)).unwrap();
        assert!(pair.switch_choice.is_some());
        // At this size every merge and split candidate is refused: all six layers stay live.
        assert_eq!(pair.models.knee.live_layers(), 6);
        pair.models.content_hash()
    };
    let one = hash(1);
    assert_eq!(one, hash(2), "one and two threads train different pairs");
    assert_eq!(
        one,
        "a1026925add994de0daa0b84f14ae3321a00539e5913a65d5be72b2ba7ecdaa0"
    );
}
