//! Known answers of the verdict rules, at and around each threshold of [`Criteria::default`]
//! and [`Paper::default`]: a wrong rule (a `<` for a `<=`, a "partly" that should be a "no")
//! fails here, where the end-to-end test of `grp reproduce` only sees whatever its run gives.

use super::*;
use Verdict::{No, Partly, Yes};

/// An `ActiveLayers` of `n` test swings, `hits` of which have exactly `want` active layers
/// (the others have `want + 1`).
fn active(n: usize, want: usize, hits: usize) -> ActiveLayers {
    let mut swings_by_count = vec![0; want + 2];
    swings_by_count[want] = hits;
    swings_by_count[want + 1] = n - hits;
    ActiveLayers {
        per_swing: vec![Vec::new(); n],
        count_per_swing: (0..n)
            .map(|i| if i < hits { want } else { want + 1 })
            .collect(),
        figure_swing: Vec::new(),
        figure_swing_count: 0,
        on_any_swing: Vec::new(),
        swings_by_count,
        figure_swing_argmax_ms: Vec::new(),
    }
}

fn landings(
    mean: Option<f64>,
    max: Option<f64>,
    timeouts: usize,
    diverged: usize,
) -> ControllerSummary {
    ControllerSummary {
        mean_deg: mean,
        max_deg: max,
        signed_mean_deg: mean.map(|m| -m),
        touchdowns: 20 - timeouts - diverged,
        timeouts,
        diverged,
    }
}

#[test]
fn a_fit_matches_up_to_a_tenth_of_the_target_rms_inclusive() {
    let c = Criteria::default();
    assert_eq!(c.fit_well_max_fraction, 0.1);
    assert!(fits_well(0.0, &c));
    assert!(fits_well(0.1, &c));
    assert!(!fits_well(0.100_000_1, &c));
    assert!(!fits_well(f64::NAN, &c), "a NaN fit never matches");
}

#[test]
fn rp_one_holds_from_a_smallest_responsibility_of_0_95() {
    let c = Criteria::default();
    assert_eq!(rp_one_verdict(1.0, &c), Yes);
    assert_eq!(rp_one_verdict(0.95, &c), Yes);
    assert_eq!(rp_one_verdict(0.949_999, &c), No);
    assert_eq!(rp_one_verdict(0.0, &c), No);
}

#[test]
fn more_layers_fit_better_only_when_strictly_smaller() {
    assert_eq!(fits_better_verdict(1.0, 1.5), Yes);
    assert_eq!(fits_better_verdict(1.5, 1.5), No, "equal is not better");
    assert_eq!(fits_better_verdict(2.0, 1.5), No);
}

#[test]
fn an_active_layer_claim_holds_on_half_the_swings_and_partly_on_one() {
    // 20 test swings, 2 active layers wanted.
    assert_eq!(active_verdict(&active(20, 2, 20), 2), Yes);
    assert_eq!(active_verdict(&active(20, 2, 10), 2), Yes, "exactly half");
    assert_eq!(active_verdict(&active(20, 2, 9), 2), Partly);
    assert_eq!(active_verdict(&active(20, 2, 1), 2), Partly);
    assert_eq!(active_verdict(&active(20, 2, 0), 2), No);
    // An odd count: 3 of 5 is at least half, 2 of 5 is not.
    assert_eq!(active_verdict(&active(5, 3, 3), 3), Yes);
    assert_eq!(active_verdict(&active(5, 3, 2), 3), Partly);
    // More layers wanted than the model has: no count for it.
    assert_eq!(active_verdict(&active(20, 2, 20), 7), No);
    // No test swings: nothing holds.
    assert_eq!(active_verdict(&active(0, 2, 0), 2), No);
}

#[test]
fn three_controllers_without_a_switch_hold_only_partly() {
    assert_eq!(controllers_verdict(Yes, 2), Yes);
    assert_eq!(controllers_verdict(Yes, 0), Partly);
    assert_eq!(controllers_verdict(Partly, 0), Partly);
    assert_eq!(controllers_verdict(Partly, 3), Partly);
    assert_eq!(controllers_verdict(No, 0), No);
}

#[test]
fn more_knee_layers_fit_better_when_each_step_improves() {
    assert_eq!(more_layers_verdict(&[4.0, 3.0, 2.0, 1.0]), Yes);
    // Not monotone, but every model beats the 1-layer one.
    assert_eq!(more_layers_verdict(&[4.0, 2.0, 3.0, 1.0]), Partly);
    assert_eq!(
        more_layers_verdict(&[4.0, 3.0, 3.0, 1.0]),
        Partly,
        "a tie is no step"
    );
    // One model no better than the 1-layer one.
    assert_eq!(more_layers_verdict(&[4.0, 3.0, 4.0, 1.0]), No);
    assert_eq!(more_layers_verdict(&[4.0, 5.0, 3.0, 2.0]), No);
}

#[test]
fn switches_coincide_from_eight_in_ten_and_partly_from_any() {
    let c = Criteria::default();
    assert_eq!(c.switch_match_min_fraction, 0.8);
    assert_eq!(switch_match_verdict(Some(1.0), &c), Yes);
    assert_eq!(switch_match_verdict(Some(0.8), &c), Yes);
    assert_eq!(switch_match_verdict(Some(0.799), &c), Partly);
    assert_eq!(switch_match_verdict(Some(0.01), &c), Partly);
    assert_eq!(switch_match_verdict(Some(0.0), &c), No);
    assert_eq!(switch_match_verdict(None, &c), No, "neither model switches");
}

#[test]
fn the_landing_error_holds_when_mean_and_max_are_the_papers_and_every_swing_lands() {
    let p = Paper::default();
    assert_eq!((p.learned_mean_deg, p.learned_max_deg), (4.8, 9.4));
    let v = |mean, max, timeouts, diverged| {
        landing_verdict(&landings(mean, max, timeouts, diverged), &p)
    };
    assert_eq!(v(Some(4.8), Some(9.4), 0, 0), Yes, "at the paper's numbers");
    assert_eq!(v(Some(1.0), Some(2.0), 0, 0), Yes);
    assert_eq!(
        v(Some(4.8), Some(9.41), 0, 0),
        Partly,
        "max above the paper's"
    );
    assert_eq!(v(Some(1.0), Some(2.0), 1, 0), Partly, "a swing timed out");
    assert_eq!(v(Some(1.0), Some(2.0), 0, 1), Partly, "a swing diverged");
    assert_eq!(v(Some(4.81), Some(5.0), 0, 0), No, "mean above the paper's");
    assert_eq!(v(None, None, 20, 0), No, "no touchdown at all");
}

#[test]
fn learned_close_to_the_target_is_within_one_degree_of_its_mean() {
    let c = Criteria::default();
    assert_eq!(c.target_margin_deg, 1.0);
    let target = landings(Some(2.0), Some(5.0), 0, 0);
    let v = |learned: ControllerSummary| margin_verdict(&learned, &target, &c);
    assert_eq!(
        v(landings(Some(3.0), Some(9.0), 0, 0)),
        Yes,
        "exactly 1° above"
    );
    assert_eq!(
        v(landings(Some(1.0), Some(9.0), 0, 0)),
        Yes,
        "better than the target"
    );
    assert_eq!(v(landings(Some(3.01), Some(9.0), 0, 0)), No);
    assert_eq!(
        v(landings(Some(2.5), Some(9.0), 1, 0)),
        No,
        "a swing timed out"
    );
    assert_eq!(v(landings(None, None, 20, 0)), No);
    let no_target = landings(None, None, 20, 0);
    let learned = landings(Some(0.5), Some(1.0), 0, 0);
    assert_eq!(margin_verdict(&learned, &no_target, &c), No);
}
