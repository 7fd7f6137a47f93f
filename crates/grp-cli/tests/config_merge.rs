//! A hand-written run config may give only the keys it changes: each section is laid over the
//! run's own defaults (a partial `[knee]` is still the 3-layer knee, a partial `[hip]` keeps the
//! hip's rate), while unknown keys and wrong types are still rejected.

use grp_cli::config::{DEFAULT_HIP_MU, RunConfig};

#[test]
fn partial_sections_keep_the_run_defaults_of_their_section() {
    let cfg = RunConfig::from_toml("[knee]\nmu = 1e-4\n[hip]\nlayers = 3\n").unwrap();
    let d = RunConfig::default();
    assert_eq!(cfg.knee.layers, 3);
    assert_eq!(cfg.knee.mu, 1e-4);
    assert_eq!(cfg.hip.layers, 3);
    assert_eq!(cfg.hip.mu, DEFAULT_HIP_MU);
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
