use super::*;

fn small() -> RunConfig {
    let mut c = RunConfig::default();
    c.scenario.train_swings = 4;
    c.scenario.validation_swings = 3;
    c.scenario.test_swings = 3;
    c.hip.episodes = 5;
    c.knee.episodes = 5;
    c
}

#[test]
fn values_and_sets_parse() {
    assert_eq!(parse_value("1e-4"), toml::Value::Float(1e-4));
    assert_eq!(parse_value("3"), toml::Value::Integer(3));
    assert_eq!(
        parse_value("softmax"),
        toml::Value::String("softmax".into())
    );
    let a = parse_set("knee.mu=1e-4, 3e-4").unwrap();
    assert_eq!(a.key, "knee.mu");
    assert_eq!(a.values.len(), 2);
    assert!(parse_set("knee.mu").is_err());
    assert!(parse_set("knee.mu=1,,2").is_err());
    let g = parse_grid_toml("seed = [1, 2]\n[knee]\nmu = [1e-4]\n", "g.toml").unwrap();
    assert_eq!(g.len(), 2);
    let e = parse_grid_toml("seed = 1\n", "g.toml").unwrap_err();
    assert!(e.to_string().contains("`seed`"), "{e}");
    // The grid file a sweep writes reads back as the same axes.
    let p = plan(&small(), g).unwrap();
    let back = parse_grid_toml(&grid_toml(&p.axes), GRID_FILE).unwrap();
    assert_eq!(plan(&small(), back).unwrap().axes, p.axes);
}

#[test]
fn the_plan_is_the_sorted_product_and_bad_keys_are_named() {
    let axes = vec![
        parse_set("seed=1,2,3").unwrap(),
        parse_set("knee.mu=1e-4,3e-4").unwrap(),
    ];
    let p = plan(&small(), axes).unwrap();
    assert_eq!(p.cells.len(), 6);
    assert_eq!(p.axes[0].key, "knee.mu");
    assert_eq!(p.cells[1].id, "c001");
    assert_eq!(p.cells[1].config.seed, 2);
    assert_eq!(p.cells[1].config.knee.mu, 1e-4);
    assert_eq!(p.cells[3].config.knee.mu, 3e-4);
    assert_eq!(p.cells[3].config.hip.episodes, 5);
    for (arg, key) in [
        ("knee.muu=1", "knee.muu"),
        ("knee.mu=fast", "knee.mu"),
        ("knee.layers=0", "knee.layers"),
        ("bogus=1", "bogus"),
    ] {
        let e = plan(&small(), vec![parse_set(arg).unwrap()]).unwrap_err();
        assert!(e.to_string().contains(key), "{arg}: {e}");
    }
    let both = plan(&small(), vec![parse_set("hip.mu+knee.mu=1e-3").unwrap()]).unwrap();
    assert_eq!(both.cells[0].config.hip.mu, 1e-3);
    assert_eq!(both.cells[0].config.knee.mu, 1e-3);
    let twice = vec![
        parse_set("knee.mu=1").unwrap(),
        parse_set("hip.mu+knee.mu=2").unwrap(),
    ];
    assert!(
        plan(&small(), twice)
            .unwrap_err()
            .to_string()
            .contains("twice")
    );
    assert!(plan(&small(), vec![]).is_err());
}

#[test]
fn a_cell_is_what_grp_train_trains_and_the_thread_count_does_not_matter() {
    let p = plan(&small(), vec![parse_set("seed=4,5").unwrap()]).unwrap();
    let one = run_cell(&p.cells[1], 1, &never_stop);
    let two = run_cell(&p.cells[1], 2, &never_stop);
    assert_eq!(one.row.error, None);
    let strip = |r: &Row| Row {
        train_s: 0.0,
        ..r.clone()
    };
    assert_eq!(strip(&one.row), strip(&two.row));
    // grp train: the same configuration through the TOML file, the same models.
    let cfg = RunConfig::from_toml(&p.cells[1].config.to_toml()).unwrap();
    let run = cfg.validate().unwrap();
    let demos = Demonstrations::generate(&run.scenario, &run.scenario.training_set()).unwrap();
    let trained = train_pair(&run, &demos, &never_stop).unwrap();
    assert_eq!(
        trained.models.to_json(),
        one.models.as_ref().unwrap().to_json()
    );
    assert_eq!(one.row.model_hash, Some(trained.models.content_hash()));
    let line = one.row.to_line();
    let back = read_results(&line, "r").unwrap();
    assert_eq!(back[0].1, one.row);
    let keys: Vec<String> =
        serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&line)
            .unwrap()
            .keys()
            .cloned()
            .collect();
    let mut want = [
        "cell",
        "overrides",
        "model_hash",
        "validation",
        "test",
        "fit",
        "train_s",
        "error",
    ];
    want.sort_unstable();
    let mut keys = keys;
    keys.sort();
    assert_eq!(keys, want);
}

#[test]
fn ranking_puts_failures_last_and_touchdowns_first() {
    let row = |cell: &str, td: usize, mean: Option<f64>, err: bool| Row {
        cell: cell.into(),
        overrides: serde_json::Map::new(),
        model_hash: None,
        validation: Some(SetScore {
            mean_deg: mean,
            max_deg: mean,
            touchdowns: td,
            imitation_gap_deg: None,
        }),
        test: None,
        fit: None,
        train_s: 0.0,
        error: err.then(|| "diverged".to_string()),
    };
    let rows = vec![
        row("a", 20, Some(1.0), true),
        row("b", 19, Some(0.1), false),
        row("c", 20, Some(0.9), false),
        row("d", 20, Some(0.5), false),
    ];
    let order: Vec<&str> = rank(&rows).iter().map(|r| r.cell.as_str()).collect();
    assert_eq!(order, ["d", "c", "b", "a"]);
}

#[test]
fn seeds_past_2_63_are_swept_from_set_json_and_the_base_and_written_back() {
    let big = 1u64 << 63;
    let base = RunConfig {
        seed: u64::MAX,
        ..small()
    };
    // A base seed TOML cannot hold as an integer: planned (it panicked) and written back.
    let p = plan(&base, vec![parse_set("knee.mu=1e-3").unwrap()]).unwrap();
    assert_eq!(p.cells[0].config.seed, u64::MAX);
    assert_eq!(
        RunConfig::from_toml(&p.cells[0].config.to_toml()).unwrap(),
        p.cells[0].config
    );
    // --set and a JSON grid (Python's 2**63, past i64) as swept values.
    let set = plan(&small(), vec![parse_set(&format!("seed=1,{big}")).unwrap()]).unwrap();
    assert_eq!(set.cells[1].config.seed, big);
    let json = serde_json::json!({ "seed": [big, u64::MAX] });
    let p = plan(&small(), axes_from_json(&json).unwrap()).unwrap();
    assert_eq!(p.cells[0].config.seed, big);
    assert_eq!(p.cells[1].config.seed, u64::MAX);
    let back = parse_grid_toml(&grid_toml(&p.axes), GRID_FILE).unwrap();
    assert_eq!(plan(&small(), back).unwrap().axes, p.axes);
}

#[test]
fn a_value_given_twice_is_refused_naming_the_key() {
    let e = plan(&small(), vec![parse_set("seed=1,2,1").unwrap()]).unwrap_err();
    let e = e.to_string();
    assert!(
        e.contains("`seed`") && e.contains("twice") && e.contains("values 1 and 3"),
        "{e}"
    );
}

#[test]
fn a_grid_file_syntax_error_is_one_line_with_its_place() {
    let e = parse_grid_toml("seed = [1, 2\n[knee]\nmu = [1e-4]\n", "grid g.toml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("grid g.toml: line "), "{e}");
    assert!(
        !e.contains('|') && !e.contains('^') && !e.contains('\n'),
        "{e}"
    );
}

#[test]
fn a_lone_knee_layers_axis_segments_those_cells_joint_by_joint_and_says_so() {
    let p = plan(&small(), vec![parse_set("knee.layers=3,6").unwrap()]).unwrap();
    // c000 (3 layers) cannot share the hip's 6-layer segmentation; c001 (6) can.
    assert!(!p.cells[0].config.shared_segments && p.cells[1].config.shared_segments);
    assert_eq!(p.cells[0].config.knee.layers, 3);
    assert_eq!(p.cells[0].config.hip.layers, 6);
    assert_eq!(p.notes.len(), 1);
    assert!(
        p.notes[0].starts_with("1 of the 2 cells (c000)")
            && p.notes[0].contains("shared_segments = false")
            && p.notes[0].contains("hip.layers+knee.layers"),
        "{:?}",
        p.notes
    );
    // Both joints' layers together keep one segmentation; a swept shared_segments decides.
    let both = plan(
        &small(),
        vec![parse_set("hip.layers+knee.layers=3,5").unwrap()],
    )
    .unwrap();
    assert!(both.notes.is_empty() && both.cells.iter().all(|c| c.config.shared_segments));
    let told = vec![
        parse_set("knee.layers=3").unwrap(),
        parse_set("shared_segments=true").unwrap(),
    ];
    let e = plan(&small(), told).unwrap_err().to_string();
    assert!(e.contains("`hip.layers` = 6 and `knee.layers` = 3"), "{e}");
}
