use super::*;

/// Issue 14: a stop (Ctrl-C) keeps the learners that had finished, by name.
#[test]
fn a_stopped_study_returns_the_learners_that_finished() {
    let mut cfg = crate::config::RunConfig::default();
    cfg.scenario.train_swings = 4;
    cfg.hip.episodes = 2;
    cfg.knee.episodes = 2;
    let plan = Plan::new(cfg, 0, DEFAULT_EXTRA_TEST_SEED).unwrap();
    let names: Vec<String> = plan.learners().iter().map(|e| e.name.clone()).collect();
    let keep = plan
        .learners()
        .iter()
        .position(|e| e.name == "hip-1")
        .unwrap();
    let observer = |i: usize, _: &EpisodeMetrics| {
        if i == keep {
            ControlFlow::Continue(())
        } else {
            ControlFlow::Break(())
        }
    };
    match run_study(&plan, &observer) {
        Err(ReproduceError::Stopped { finished, stopped }) => {
            let kept: Vec<&str> = finished.iter().map(|(n, _)| n.as_str()).collect();
            assert_eq!(kept, ["hip-1"]);
            assert_eq!(finished[0].1.episodes_trained(), 2);
            assert_eq!(stopped.len(), names.len() - 1);
            assert!(!stopped.contains(&"hip-1".to_string()));
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("not stopped"),
    }
}

fn values(pi: &[&[f64]]) -> Vec<LayerValues> {
    pi.iter()
        .map(|p| {
            let mut v = LayerValues::new(p.len());
            v.responsibility = p.to_vec();
            v
        })
        .collect()
}

#[test]
fn argmax_takes_the_largest_responsibility_and_the_lower_layer_on_ties() {
    let v = values(&[
        &[0.1, 0.7, 0.2],
        &[0.5, 0.5, 0.0],
        &[0.0, 0.2, 0.9],
        &[0.3, 0.3, 0.3],
    ]);
    assert_eq!(argmax_layers(&v), vec![1, 0, 2, 0]);
    assert!(argmax_layers(&[]).is_empty());
}

#[test]
fn active_layers_need_the_minimum_time_contiguous_or_not() {
    // 10 ms at dt = 1 ms is 10 steps; a float tolerance keeps 0.01 / 0.001 at 10.
    assert_eq!(min_steps(10.0, 1e-3), 10);
    assert_eq!(min_steps(10.0, 3e-3), 4);
    assert_eq!(min_steps(0.0, 1e-3), 1);
    let mut a = vec![0; 6];
    a.extend([1; 4]);
    a.extend([0; 4]);
    a.extend([2; 9]);
    // layer 1: 10 steps in two runs; layer 2: 4; layer 3: 9.
    assert_eq!(active_layers(&a, 3, 10), vec![1]);
    assert_eq!(active_layers(&a, 3, 9), vec![1, 3]);
    assert_eq!(active_layers(&a, 4, 1), vec![1, 2, 3]);
}

#[test]
fn switches_are_where_the_argmax_changes() {
    let a = [0, 0, 1, 1, 0, 2];
    let t = [0.0, 0.001, 0.002, 0.003, 0.004, 0.005];
    assert_eq!(switch_times(&a, &t), vec![0.002, 0.004, 0.005]);
    assert!(switch_times(&[1, 1, 1], &t[..3]).is_empty());
    // Matching within a tolerance, counted from the first list's side.
    assert_eq!(matched_switches(&[0.1, 0.2, 0.5], &[0.105, 0.3], 0.01), 1);
    assert_eq!(matched_switches(&[0.1, 0.2], &[0.11, 0.19], 0.01), 2);
    assert_eq!(matched_switches(&[0.1], &[], 0.01), 0);
}

#[test]
fn modularity_of_labels_against_phases() {
    // Two swings; the second labeling is the phases renamed, the third ignores them.
    let phases = vec![vec![0, 0, 1, 1, 2, 3], vec![0, 1, 1, 2, 2, 3]];
    let renamed: Vec<Vec<usize>> = phases
        .iter()
        .map(|s| s.iter().map(|&p| 3 - p).collect())
        .collect();
    let m = modularity_of(&renamed, 4, &phases, 2).unwrap();
    assert!((m.nmi - 1.0).abs() < 1e-12 && (m.ari - 1.0).abs() < 1e-12);
    assert_eq!(m.switches_per_swing, vec![3, 3]);
    assert_eq!(m.active_layers_per_swing, vec![2, 2]);
    assert_eq!(m.mean_active_layers_per_swing, 2.0);
    assert_eq!(m.contingency[3][0], 3.0 / 12.0);
    let one = vec![vec![0; 6], vec![0; 6]];
    let m = modularity_of(&one, 1, &phases, 2).unwrap();
    assert_eq!((m.nmi, m.ari), (0.0, 0.0));
    assert_eq!(m.mean_switches_per_swing, 0.0);
    assert!(modularity_of(&one[..1], 1, &phases, 2).is_err());
    assert!(modularity_of(&renamed, 3, &phases, 2).is_err());
}

#[test]
fn phases_outside_one_to_four_are_refused() {
    let sc = swingleg_sim::Scenario::default();
    let mut sw = Demonstrations::generate(&sc, &sc.test_set()[..1])
        .unwrap()
        .swings;
    let labels = phase_labels(&sw).unwrap();
    assert_eq!(labels[0][0], 0, "a swing starts in phase 1 (flex)");
    assert_eq!(
        *labels[0].last().unwrap(),
        3,
        "and ends in phase 4 (extend)"
    );
    sw[0].phases[5] = 0;
    let e = phase_labels(&sw).unwrap_err().to_string();
    assert!(e.contains("step 5") && e.contains("1..=4"), "{e}");
}

#[test]
fn active_layers_are_summarised_per_swing_and_for_the_figure_swing() {
    // Swing 0: layer 1 for 3 steps, layer 2 for 2; swing 1: layer 2 only; swing 2: layer 3 for
    // 1 step (below the minimum of 2) then layer 1 for 2.
    let argmax = vec![vec![0, 0, 0, 1, 1], vec![1, 1, 1], vec![2, 0, 0]];
    let a = active_layers_of(&argmax, 3, 2, 2e-3, 0);
    assert_eq!(a.per_swing, vec![vec![1, 2], vec![2], vec![1]]);
    assert_eq!(a.count_per_swing, vec![2, 1, 1]);
    assert_eq!(a.swings_by_count, vec![0, 2, 1, 0]);
    assert_eq!(a.on_any_swing, vec![1, 2]);
    assert_eq!(
        (a.figure_swing.clone(), a.figure_swing_count),
        (vec![1, 2], 2)
    );
    // 3, 2 and 0 steps of 2 ms.
    assert_eq!(a.figure_swing_argmax_ms, vec![6.0, 4.0, 0.0]);
    // A figure swing past the test set gives an empty figure, not a panic.
    let none = active_layers_of(&argmax, 3, 2, 2e-3, 9);
    assert!(none.figure_swing.is_empty() && none.figure_swing_argmax_ms.is_empty());
}

#[test]
fn the_smallest_responsibility_is_taken_over_every_step_of_every_swing() {
    let along = vec![values(&[&[0.7, 0.3], &[0.4, 0.6]]), values(&[&[0.9, 0.1]])];
    assert_eq!(responsibility_min(&along, 2), vec![0.4, 0.1]);
    assert_eq!(responsibility_min(&[], 2), vec![f64::INFINITY; 2]);
}
