//! Tests of the run configuration: parsing, errors, the switch choice, the layer flags.

use super::*;

fn parse_err(text: &str) -> String {
    RunConfig::from_toml(text).unwrap_err().to_string()
}

#[test]
fn every_u64_seed_round_trips_through_config_toml() {
    for seed in [0, i64::MAX as u64, 1 << 63, u64::MAX] {
        let mut cfg = RunConfig {
            seed,
            ..RunConfig::default()
        };
        cfg.scenario.train_seed = seed;
        cfg.scenario.test_seed = seed.wrapping_add(1);
        cfg.scenario.validation_seed = seed.wrapping_add(2);
        let text = cfg.to_toml();
        assert_eq!(RunConfig::from_toml(&text).unwrap(), cfg, "{text}");
        if seed > i64::MAX as u64 {
            assert!(text.contains(&format!("seed = \"{seed}\"")), "{text}");
        }
    }
    // The default file is unchanged: seeds below 2⁶³ stay integers.
    assert!(RunConfig::default().to_toml().contains("seed = 1\n"));
    assert_eq!(
        RunConfig::from_toml("seed = \"18446744073709551615\"\n")
            .unwrap()
            .seed,
        u64::MAX
    );
}

#[test]
fn a_repeated_table_is_named() {
    let e = parse_err("[hip]\nlayers = 3\n\n[hip]\nmu = 1e-3\n");
    assert!(e.starts_with("line 4") && e.contains("key `hip`"), "{e}");
}

#[test]
fn a_seed_toml_cannot_hold_names_the_key_and_the_string_form() {
    let e = parse_err("seed = 9223372036854775808\n");
    assert!(
        e.contains("key `seed`") && e.contains("\"9223372036854775808\""),
        "{e}"
    );
    for bad in [
        "seed = -1\n",
        "seed = \"x\"\n",
        "[scenario]\ntest_seed = \"1e3\"\n",
    ] {
        let e = parse_err(bad);
        assert!(
            e.contains("key `") && e.contains("0..=18446744073709551615"),
            "{bad}: {e}"
        );
    }
}

#[test]
fn a_wrong_type_deep_in_the_file_names_its_dotted_key_path() {
    let e = parse_err("seed = 3\n\n[knee]\nlayers = 3\nmu = \"fast\"\n");
    assert!(e.starts_with("line 5, column 6, key `knee.mu`: "), "{e}");
    assert!(
        e.contains("invalid type: string \"fast\", expected f64"),
        "{e}"
    );
    let e = parse_err("[scenario.plant]\nthigh_mass_kg = true\n");
    assert!(e.contains("key `scenario.plant.thigh_mass_kg`"), "{e}");
    // Dotted keys and inline tables, which no table header above the line names.
    let e = parse_err("scenario.gains.kp = \"x\"\n");
    assert!(
        e.contains("line 1") && e.contains("key `scenario.gains.kp`"),
        "{e}"
    );
    let e = parse_err("hip = { layers = -2 }\n");
    assert!(e.contains("key `hip.layers`") && e.contains("-2"), "{e}");
    let e = parse_err("[scenario]\nalpha_tgt_range_deg = [50, \"x\"]\n");
    assert!(e.contains("key `scenario.alpha_tgt_range_deg[1]`"), "{e}");
}

#[test]
fn an_unknown_key_is_named_with_its_path_and_the_valid_keys() {
    let e = parse_err("[hip]\nlayerz = 3\n");
    assert!(e.contains("key `hip.layerz`"), "{e}");
    assert!(
        e.contains("unknown field `layerz`") && e.contains("`layers`"),
        "{e}"
    );
    let e = parse_err("seed = 1\nbogus = 3\n");
    assert!(e.starts_with("line 2, column 1, key `bogus`"), "{e}");
    // Not TOML: the line and the key written on it.
    let e = parse_err("seed = \n");
    assert!(e.starts_with("line 1, column 8, key `seed`: "), "{e}");
    let e = parse_err("[knee]\nmu = 1e-3\nlayers = \n");
    assert!(
        e.starts_with("line 3, column 10, key `knee.layers`: "),
        "{e}"
    );
}

#[test]
fn the_switch_choice_is_checked_and_applies_to_latched_joints_segmented_together() {
    let cfg = RunConfig::from_toml("[switch_choice]\nangles = 16\n").unwrap();
    assert!(cfg.switch_choice.enabled && cfg.switch_choice.angles == 16);
    assert_eq!(cfg.switch_choice.fit_tolerance, 0.2);
    cfg.validate().unwrap();
    assert_eq!(RunConfig::from_toml(&cfg.to_toml()).unwrap(), cfg);
    let err = |text: &str| {
        RunConfig::from_toml(text)
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string()
    };
    let e = err("[switch_choice]\nangles = 0\n");
    assert!(
        e.contains("`switch_choice.angles` = 0") && e.contains("1..=3600"),
        "{e}"
    );
    let e = err("[switch_choice]\nfit_tolerance = -0.1\n");
    assert!(
        e.contains("`switch_choice.fit_tolerance`") && e.contains("at least 0"),
        "{e}"
    );
    let e = err("[switch_choice]\nfit_tolerance = nan\n");
    assert!(e.contains("finite"), "{e}");
    // It applies to latched joints segmented together only, as the defaults are.
    assert!(RunConfig::default().chooses_switches());
    for text in [
        "shared_segments = false\n",
        "[hip]\nresponsibility = \"softmax\"\n[knee]\nresponsibility = \"softmax\"\n",
        "[switch_choice]\nenabled = false\n",
    ] {
        let cfg = RunConfig::from_toml(text).unwrap();
        cfg.validate().unwrap();
        assert!(!cfg.chooses_switches(), "{text}");
    }
    let e = parse_err("[switch_choice]\nangle = 3\n");
    assert!(
        e.contains("key `switch_choice.angle`") && e.contains("`angles`"),
        "{e}"
    );
}

#[test]
fn unequal_layers_of_joints_segmented_together_name_both_keys_and_the_fix() {
    let e = RunConfig::from_toml("[knee]\nlayers = 5\n")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("`hip.layers` = 6 and `knee.layers` = 5 differ"),
        "{e}"
    );
    assert!(
        e.contains("`grp train --layers M`")
            && e.contains("hip.layers+knee.layers")
            && e.contains("shared_segments = false"),
        "{e}"
    );
    let e = RunConfig::from_toml("[knee]\nepisodes = 5\n")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("`hip.episodes` = 1000 and `knee.episodes` = 5 differ")
            && e.contains("set `episodes` alike under [hip] and [knee]"),
        "{e}"
    );
}

#[test]
fn set_layers_segments_the_joints_apart_only_when_given_layers_differ() {
    // Both alike: still one segmentation, no note.
    let mut cfg = RunConfig::default();
    assert_eq!(cfg.set_layers(Some(4), Some(4), "--layers 4"), None);
    assert!(cfg.shared_segments && cfg.chooses_switches());
    assert_eq!((cfg.hip.layers, cfg.knee.layers), (4, 4));
    // A lone knee count that differs: the knee gets it, each joint on its own, said so.
    let mut cfg = RunConfig::default();
    let note = cfg.set_layers(None, Some(5), "--knee-layers 5").unwrap();
    assert_eq!((cfg.hip.layers, cfg.knee.layers), (DEFAULT_LAYERS, 5));
    assert!(!cfg.shared_segments && !cfg.chooses_switches());
    assert!(
        note.starts_with("--knee-layers 5 gives the hip 6 and the knee 5 layers")
            && note.contains("shared_segments = false")
            && note.contains("not re-chosen")
            && note.contains("`--layers M`"),
        "{note}"
    );
    cfg.validate().unwrap();
    // A lone count equal to the other joint's changes nothing else.
    let mut cfg = RunConfig::default();
    assert_eq!(
        cfg.set_layers(Some(DEFAULT_LAYERS), None, "--hip-layers 6"),
        None
    );
    assert!(cfg.shared_segments);
    // Nothing given: a file's unequal layers stay an error of `validate`.
    let mut cfg = RunConfig::from_toml("[hip]\nlayers = 3\n").unwrap();
    assert_eq!(cfg.set_layers(None, None, ""), None);
    assert!(cfg.shared_segments && cfg.validate().is_err());
    // Already apart (or per-step references): no note.
    let mut cfg = RunConfig::from_toml("shared_segments = false\n").unwrap();
    assert_eq!(cfg.set_layers(Some(1), Some(3), "x"), None);
    assert_eq!((cfg.hip.layers, cfg.knee.layers), (1, 3));
}
