//! A hand-written run config may give only the keys it changes: each section is laid over the
//! run's own defaults (a partial `[hip]` keeps the run's layer count, a partial `[knee]` keeps
//! the knee's own rate), while unknown keys and wrong types are still rejected.

use grp_core::GrpConfig;
use grp_jobs::config::{DEFAULT_KNEE_MU, DEFAULT_LAYERS, RunConfig};

#[test]
fn partial_sections_keep_the_run_defaults_of_their_section() {
    let cfg = RunConfig::from_toml("[hip]\nmu = 1e-4\n[knee]\nlayers = 3\n").unwrap();
    let d = RunConfig::default();
    assert_ne!(
        DEFAULT_KNEE_MU,
        GrpConfig::default().mu,
        "the test needs a knee-only rate"
    );
    assert_eq!(cfg.hip.layers, DEFAULT_LAYERS);
    assert_eq!(cfg.hip.mu, 1e-4);
    assert_eq!(cfg.knee.layers, 3);
    assert_eq!(cfg.knee.mu, DEFAULT_KNEE_MU);
    assert_eq!(cfg.scenario, d.scenario);
    assert_eq!(RunConfig::from_toml("").unwrap(), d);
}

#[test]
fn the_resolved_config_reads_back_identical() {
    let mut cfg = RunConfig::default();
    cfg.knee.gamma_max = Some(50.0);
    cfg.seed = 9;
    assert_eq!(RunConfig::from_toml(&cfg.to_toml()).unwrap(), cfg);
}

#[test]
fn unknown_keys_and_wrong_types_are_still_errors() {
    let e = RunConfig::from_toml("[knee]\nmuu = 1e-4\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("muu"), "{e}");
    let e = RunConfig::from_toml("[knee]\nlayers = \"three\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("layers"), "{e}");
}

#[test]
fn learners_segmented_together_need_the_same_settings_and_the_error_says_how_to_opt_out() {
    let e = RunConfig::from_toml("[knee]\nlayers = 5\n")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("`hip.layers` = 6 and `knee.layers` = 5"), "{e}");
    assert!(e.contains("shared_segments = false"), "{e}");
    let apart = RunConfig::from_toml("shared_segments = false\n[knee]\nlayers = 5\n").unwrap();
    assert!(!apart.segmented_together());
    apart.validate().unwrap();
    // Under per-step references nothing is shared, whatever the flag.
    let per_step = RunConfig::from_toml(grp_jobs::recipes::PER_STEP_TOML).unwrap();
    assert!(per_step.shared_segments && !per_step.segmented_together());
    per_step.validate().unwrap();
    assert!(RunConfig::default().segmented_together());
}
