//! What `grp` does with bad input, through the built binary: bad flag values, broken configs,
//! corrupted model files and damaged MCAP logs each end with a one-line message that names the
//! flag, field or file, the documented exit code (README: 2 usage, 3 bad input file,
//! 4 output exists, 1 job failed), and no output left behind — no result directory, no
//! staging directory, no temporary file. Existing outputs are refused without `--force` and
//! replaced with it; a learner that diverges stops the run with episode, layer and a hint.

mod common;

use std::path::{Path, PathBuf};

use common::{Run, grp, listing, s, small_model};
use serde_json::Value;

const USAGE: i32 = 2;
const BAD_INPUT: i32 = 3;
const OUTPUT: i32 = 4;
const FAILED: i32 = 1;

/// Runs `args`, expects `code` and every one of `parts` in stderr, and that the temporary
/// directory still holds exactly what it held before.
#[track_caller]
fn fails(dir: &Path, args: &[&str], code: i32, parts: &[&str]) -> Run {
    let before = listing(dir);
    let r = grp(args);
    r.expect_code(code).stderr_has(parts);
    assert!(
        r.stderr.starts_with("error: "),
        "not a one-line error: {}",
        r.stderr
    );
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    assert_eq!(listing(dir), before, "{args:?} left files behind");
    r
}

fn simulate_args<'a>(extra: &[&'a str], out: &'a str) -> Vec<&'a str> {
    let mut v = vec![
        "simulate",
        "--alpha-tgt-deg",
        "60",
        "--hip-velocity",
        "-1",
        "--knee-velocity",
        "-3",
        "--out",
        out,
    ];
    v.extend_from_slice(extra);
    v
}

/// Replaces `--flag value` in a simulate command line (or adds it).
fn with_flag<'a>(mut v: Vec<&'a str>, flag: &'a str, value: &'a str) -> Vec<&'a str> {
    if let Some(i) = v.iter().position(|a| *a == flag) {
        v[i + 1] = value;
    } else {
        v.extend([flag, value]);
    }
    v
}

#[test]
fn bad_simulate_flags_are_usage_errors_that_name_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s.mcap");
    let base = simulate_args(&[], s(&out));
    let cases: &[(&str, &str, &[&str])] = &[
        ("--alpha-tgt-deg", "NaN", &["--alpha-tgt-deg", "finite"]),
        ("--alpha-tgt-deg", "inf", &["--alpha-tgt-deg", "finite"]),
        ("--alpha-tgt-deg", "200", &["--alpha-tgt-deg", "(0, 180)"]),
        ("--alpha-tgt-deg", "0", &["--alpha-tgt-deg", "(0, 180)"]),
        ("--alpha-tgt-deg", "-30", &["--alpha-tgt-deg"]),
        ("--hip-velocity", "NaN", &["--hip-velocity", "finite"]),
        ("--hip-velocity", "-1e6", &["--hip-velocity", "rad/s"]),
        ("--knee-velocity", "-1e400", &["--knee-velocity", "finite"]),
        ("--knee-velocity", "500", &["--knee-velocity", "rad/s"]),
        ("--dt-s", "0", &["dt_s", "strictly positive"]),
        ("--dt-s", "-0.001", &["dt_s", "strictly positive"]),
        ("--dt-s", "NaN", &["dt_s"]),
        ("--dt-s", "5", &["dt_s", "t_max_s"]),
        (
            "--dt-s",
            "1e-9",
            &["dt_s", "exceeds the bound of 1000000", "dt_s ≥ 1e-6"],
        ),
        ("--alpha-tgt-deg", "sixty", &["--alpha-tgt-deg", "invalid"]),
    ];
    for (flag, value, parts) in cases {
        let args = with_flag(base.clone(), flag, value);
        fails(tmp.path(), &args, USAGE, parts);
    }
    // --csv onto the MCAP itself, an output in a missing directory.
    let args = with_flag(base.clone(), "--csv", s(&out));
    fails(tmp.path(), &args, USAGE, &["--csv", "the same file"]);
    let deep = tmp.path().join("missing/dir/s.mcap");
    let args = simulate_args(&[], s(&deep));
    fails(
        tmp.path(),
        &args,
        OUTPUT,
        &["missing/dir", "does not exist"],
    );
}

#[test]
fn bad_train_and_eval_flags_are_usage_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = s(&out);
    let cases: &[(&[&str], &[&str])] = &[
        (&["--threads", "0"], &["--threads"]),
        (&["--episodes", "0"], &["--episodes"]),
        (&["--hip-layers", "0"], &["--hip-layers"]),
        (&["--knee-layers", "0"], &["--knee-layers"]),
        (&["--knee-layers", "100000"], &["knee.layers", "1..=64"]),
        (&["--layers", "0"], &["--layers"]),
        (
            &["--layers", "3", "--knee-layers", "3"],
            &["--layers", "--knee-layers", "cannot be used with"],
        ),
        (&["--episodes", "-3"], &["-3"]),
        (&["--seed", "x"], &["--seed"]),
        (&["--bogus"], &["--bogus"]),
    ];
    for (extra, parts) in cases {
        let mut args = vec!["train", "--out", o];
        args.extend_from_slice(extra);
        fails(tmp.path(), &args, USAGE, parts);
    }
    let model = small_model(tmp.path(), "m").join("model.json");
    let ev = tmp.path().join("ev");
    for (extra, parts) in [
        (["--swings", "0"], ["--swings", "1..=100000"]),
        // Issue 14: these aborted (an allocation of 24 TB) and panicked (capacity overflow).
        (["--swings", "1000000000000"], ["--swings", "1..=100000"]),
        (
            ["--swings", "18446744073709551615"],
            ["--swings", "1..=100000"],
        ),
        (["--threads", "0"], ["--threads", "at least 1"]),
        (["--swings", "many"], ["--swings", "invalid"]),
    ] {
        let mut args = vec!["eval", "--model", s(&model), "--out", s(&ev)];
        args.extend_from_slice(&extra);
        fails(tmp.path(), &args, USAGE, &parts);
    }
    fails(tmp.path(), &["inspect"], USAGE, &["FILE"]);
}

#[test]
fn broken_configs_name_the_key_and_the_valid_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "unknown_top",
            "seed = 1\nbogus = 3\n",
            &["bogus", "`seed`, `scenario`, `hip`, `knee`", "line 2"],
        ),
        (
            "unknown_hip",
            "[hip]\nlayerz = 3\n",
            &[
                "hip.layerz",
                "unknown field `layerz`",
                "`layers`",
                "`episodes`",
            ],
        ),
        (
            "unknown_plant",
            "[scenario.plant]\nfoo = 1\n",
            &["scenario.plant.foo", "`thigh_mass_kg`"],
        ),
        (
            "wrong_type",
            "[hip]\nlayers = \"three\"\n",
            &["hip.layers", "invalid type", "string"],
        ),
        (
            "wrong_type_float",
            "[scenario]\ndt_s = \"fast\"\n",
            &["scenario.dt_s", "invalid type"],
        ),
        ("not_toml", "seed = \n", &["line 1", "seed"]),
        (
            "negative_dt",
            "[scenario]\ndt_s = -1\n",
            &["[scenario]", "dt_s", "strictly positive"],
        ),
        (
            "zero_swings",
            "[scenario]\ntrain_swings = 0\n",
            &["scenario.train_swings", "1..="],
        ),
        (
            "zero_test_swings",
            "[scenario]\ntest_swings = 0\n",
            &["scenario.test_swings"],
        ),
        (
            "inputs",
            "[knee]\ninputs = 3\n",
            &["knee.inputs", "must be 8"],
        ),
        ("nan_mu", "[hip]\nmu = nan\n", &["[hip]", "`mu`", "finite"]),
        (
            "alpha_range",
            "[scenario]\nalpha_tgt_range_deg = [50.0, 190.0]\n",
            &["alpha_tgt_range_deg", "(0, 180)"],
        ),
        ("episodes", "[hip]\nepisodes = 0\n", &["hip.episodes"]),
        // Issue 32: both keys named, and the fix.
        (
            "unequal_layers",
            "[hip]\nlayers = 3\n",
            &[
                "`hip.layers` = 3 and `knee.layers` = 6 differ",
                "grp train --layers M",
                "shared_segments = false",
            ],
        ),
        // Issue 14: each of these passed validation and aborted on a 32 GB allocation.
        (
            "tiny_dt",
            "[scenario]\ndt_s = 1e-9\n",
            &["`dt_s`", "exceeds the bound of 1000000"],
        ),
        (
            "huge_t_max",
            "[scenario]\nt_max_s = 1e6\n",
            &["`t_max_s`", "exceeds the bound of 1000000"],
        ),
        (
            "training_set",
            "[scenario]\ntrain_swings = 100000\n",
            &["scenario.train_swings", "5000000"],
        ),
    ];
    for (name, text, parts) in cases {
        let cfg = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let mut want = vec![s(&cfg)];
        want.extend_from_slice(parts);
        fails(
            tmp.path(),
            &["train", "--config", s(&cfg), "--out", s(&out)],
            BAD_INPUT,
            &want,
        );
    }
    let missing = tmp.path().join("missing.toml");
    fails(
        tmp.path(),
        &["train", "--config", s(&missing), "--out", s(&out)],
        BAD_INPUT,
        &[s(&missing), "cannot read config"],
    );
}

#[test]
fn divergence_stops_training_with_episode_layer_and_hint_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("huge_mu.toml");
    // A learning rate 10^11 times the default overflows the first update of the hip model;
    // the knee learner (default mu, 1000 episodes) is stopped at once instead of running on.
    std::fs::write(&cfg, "[hip]\nmu = 1e6\n").unwrap();
    let out = tmp.path().join("run");
    let started = std::time::Instant::now();
    // --quiet: without a terminal the progress would be lines on stderr above the error.
    fails(
        tmp.path(),
        &["train", "--config", s(&cfg), "--out", s(&out), "--quiet"],
        FAILED,
        &[
            "hip",
            "overflow",
            "episode 0",
            "layer 0",
            "Hint:",
            "lower mu",
            "nothing was written",
        ],
    );
    assert!(
        started.elapsed().as_secs() < 60,
        "the other learner was not stopped"
    );
}

/// A small model file and its parsed JSON.
fn model_json(dir: &Path) -> (PathBuf, Value) {
    let path = small_model(dir, "model").join("model.json");
    let v = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    (path, v)
}

#[test]
fn corrupted_model_files_are_rejected_naming_file_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let (good, v) = model_json(tmp.path());
    let text = std::fs::read_to_string(&good).unwrap();
    let bad = tmp.path().join("bad.json");
    let mut cases: Vec<(&str, String, Vec<&str>)> = Vec::new();
    cases.push((
        "truncated",
        text[..text.len() / 2].to_string(),
        vec!["JSON", "truncated"],
    ));
    cases.push(("empty", String::new(), vec!["JSON"]));
    cases.push((
        "random",
        "\u{1}\u{2}garbage{{{".into(),
        vec!["not a valid model file"],
    ));
    let mut m = v.clone();
    m["hip"]["layers"][0]["generator"]
        .as_array_mut()
        .unwrap()
        .pop();
    cases.push((
        "shape",
        m.to_string(),
        vec!["hip", "layers[0].generator", "expected length 64"],
    ));
    let mut m = v.clone();
    m["knee"]["layers"].as_array_mut().unwrap().pop();
    cases.push(("layers", m.to_string(), vec!["knee", "layers"]));
    // JSON has no NaN: a hand-edited NaN is not JSON, a huge number is out of range, a null
    // is the wrong type; each names what is wrong.
    let gen0 = v["hip"]["layers"][0]["generator"][0].to_string();
    let needle = format!("\"generator\": [\n          {gen0}");
    assert!(
        text.contains(&needle),
        "layout of model.json changed; update the test"
    );
    cases.push((
        "nan",
        text.replacen(&needle, "\"generator\": [\n          NaN", 1),
        vec!["JSON", "line"],
    ));
    cases.push((
        "overflow",
        text.replacen(&needle, "\"generator\": [\n          1e999", 1),
        vec!["JSON", "out of range"],
    ));
    let mut m = v.clone();
    m["hip"]["layers"][0]["generator"][0] = Value::Null;
    cases.push((
        "null",
        m.to_string(),
        vec!["hip.layers[0].generator[0]", "null"],
    ));
    let mut m = v.clone();
    m["format_version"] = 99.into();
    cases.push((
        "version",
        m.to_string(),
        vec!["format version 99", "newer grp", "upgrade grp"],
    ));
    let mut m = v.clone();
    m["knee"]["format_version"] = 7.into();
    cases.push((
        "inner_version",
        m.to_string(),
        vec!["knee", "format_version"],
    ));
    let mut m = v.clone();
    m["format"] = "something-else".into();
    cases.push(("format", m.to_string(), vec!["format"]));
    let mut m = v.clone();
    let w = m["hip"]["layers"][0]["generator"][1].as_f64().unwrap();
    m["hip"]["layers"][0]["generator"][1] = (w + 1e-3).into();
    cases.push((
        "tampered_weight",
        m.to_string(),
        vec!["hip", "hash mismatch"],
    ));
    let mut m = v.clone();
    m["content_hash"] = "0".repeat(64).into();
    cases.push(("tampered_hash", m.to_string(), vec!["hash mismatch"]));
    let mut m = v.clone();
    m["scenario"]["dt_s"] = (-1.0).into();
    cases.push(("scenario", m.to_string(), vec!["scenario", "dt_s"]));
    // A small file that claims a huge input width (it used to abort on a 720 GB allocation).
    let mut m = v.clone();
    m["hip"]["config"]["inputs"] = 300_000.into();
    m["hip"]["normalisation"]["input_scale"] = Value::Array(vec![1.0.into(); 300_000]);
    cases.push((
        "huge_inputs",
        m.to_string(),
        vec!["hip", "layers[0].generator"],
    ));
    let mut m = v.clone();
    m["extra"] = 1.into();
    cases.push(("unknown_key", m.to_string(), vec!["extra"]));

    let ev = tmp.path().join("ev");
    let sim = tmp.path().join("s.mcap");
    for (name, content, parts) in &cases {
        std::fs::write(&bad, content).unwrap();
        let mut want = vec![s(&bad)];
        want.extend(parts.iter().copied());
        let r = fails(
            tmp.path(),
            &["eval", "--model", s(&bad), "--out", s(&ev)],
            BAD_INPUT,
            &want,
        );
        assert!(!r.stderr.trim().contains('\n'), "{name}: {}", r.stderr);
        let args = simulate_args(&["--controller", s(&bad)], s(&sim));
        fails(tmp.path(), &args, BAD_INPUT, &want);
    }
    std::fs::remove_file(&bad).unwrap();
    fails(
        tmp.path(),
        &["eval", "--model", s(&bad), "--out", s(&ev)],
        BAD_INPUT,
        &[s(&bad), "cannot read model"],
    );
}

#[test]
fn damaged_mcap_files_are_rejected_by_inspect() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good.mcap");
    let args = simulate_args(&[], s(&good));
    grp(&args).expect_code(0);
    grp(&["inspect", s(&good)]).expect_code(0);
    let bytes = std::fs::read(&good).unwrap();
    let bad = tmp.path().join("bad.mcap");
    let mut cases: Vec<(String, Vec<u8>)> = vec![
        ("empty".into(), Vec::new()),
        ("magic only".into(), bytes[..8].to_vec()),
        ("truncated".into(), bytes[..bytes.len() * 2 / 3].to_vec()),
        (
            "no footer".into(),
            bytes[..bytes.len().saturating_sub(20)].to_vec(),
        ),
        ("not mcap".into(), b"{\"not\": \"an mcap\"}".to_vec()),
    ];
    // Random bytes (a fixed LCG), with and without the MCAP magic in front.
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 33) as u8
    };
    let random: Vec<u8> = (0..4096).map(|_| next()).collect();
    cases.push(("random".into(), random.clone()));
    let mut with_magic = bytes[..8].to_vec();
    with_magic.extend(&random);
    with_magic.extend(&bytes[bytes.len() - 8..]);
    cases.push(("random with magic".into(), with_magic));
    // One flipped byte at spread-out positions: every one is caught (CRCs, structure).
    for k in 1..8 {
        let at = bytes.len() * k / 8;
        let mut b = bytes.clone();
        b[at] ^= 0x5a;
        cases.push((format!("flipped byte at {at}"), b));
    }
    for (name, content) in &cases {
        std::fs::write(&bad, content).unwrap();
        let r = fails(tmp.path(), &["inspect", s(&bad)], BAD_INPUT, &[s(&bad)]);
        assert!(
            r.stdout.is_empty(),
            "{name}: inspect printed a report:\n{}",
            r.stdout
        );
    }
    let missing = tmp.path().join("missing.mcap");
    fails(
        tmp.path(),
        &["inspect", s(&missing)],
        BAD_INPUT,
        &[s(&missing)],
    );
}

#[test]
fn existing_outputs_are_refused_without_force_and_replaced_with_it() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("small.toml");
    std::fs::write(&cfg, common::SMALL_CONFIG).unwrap();
    let run = tmp.path().join("run");
    std::fs::create_dir(&run).unwrap();
    std::fs::write(run.join("old.txt"), "keep me").unwrap();
    let train = |force: bool| {
        let mut a = vec!["train", "--config", s(&cfg), "--out", s(&run), "--quiet"];
        if force {
            a.push("--force");
        }
        grp(&a)
    };
    fails(
        tmp.path(),
        &["train", "--config", s(&cfg), "--out", s(&run)],
        OUTPUT,
        &[s(&run), "already exists", "--force"],
    );
    assert_eq!(
        std::fs::read_to_string(run.join("old.txt")).unwrap(),
        "keep me"
    );
    train(true).expect_code(0);
    assert!(!run.join("old.txt").exists(), "--force did not replace");
    assert!(run.join("model.json").is_file());
    // Only the result directory and the config: no staging or old copies left over.
    assert_eq!(listing(tmp.path()).len(), 2 + listing(&run).len());

    // grp eval into a directory holding an eval.json, grp simulate onto an existing file.
    let model = run.join("model.json");
    fails(
        tmp.path(),
        &["eval", "--model", s(&model), "--out", s(&run)],
        OUTPUT,
        &["eval.json", "already exists", "--force"],
    );
    // Issue 32: without --out, the default directory's eval.json (grp train's) is kept and the
    // evaluation goes to the first free eval-N in it, said on stderr.
    let before = std::fs::read(run.join("eval.json")).unwrap();
    for n in [2, 3] {
        let sub = run.join(format!("eval-{n}"));
        grp(&["eval", "--model", s(&model), "--quiet", "--log", "none"])
            .expect_code(0)
            .stderr_has(&["already holds eval.json", s(&sub), "--force"]);
        assert!(sub.join("eval.json").is_file() && !sub.join("eval.mcap").exists());
    }
    assert_eq!(std::fs::read(run.join("eval.json")).unwrap(), before);
    grp(&["eval", "--model", s(&model), "--force", "--quiet"]).expect_code(0);
    assert!(
        !run.join("eval-4").exists(),
        "--force writes into the model's directory"
    );
    let sim = tmp.path().join("s.mcap");
    std::fs::write(&sim, "old").unwrap();
    let args = simulate_args(&[], s(&sim));
    fails(tmp.path(), &args, OUTPUT, &[s(&sim), "already exists"]);
    assert_eq!(std::fs::read_to_string(&sim).unwrap(), "old");
    let args = simulate_args(&["--force"], s(&sim));
    grp(&args).expect_code(0);
    grp(&["inspect", s(&sim)]).expect_code(0);
}

/// Issue 14, defect 8: a missing file given to `inspect` is not "damaged"; an output name too
/// long for its temporary file is refused before any work, naming the output.
#[test]
fn messages_name_the_real_cause() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("missing.mcap");
    let r = fails(
        tmp.path(),
        &["inspect", s(&missing)],
        BAD_INPUT,
        &[s(&missing), "cannot read", "No such file"],
    );
    assert!(!r.stderr.contains("damaged"), "{}", r.stderr);
    let long = tmp.path().join(format!("{}.mcap", "a".repeat(240)));
    let args = simulate_args(&[], s(&long));
    let r = fails(
        tmp.path(),
        &args,
        OUTPUT,
        &[s(&long), "245 bytes", "at most 238 bytes"],
    );
    assert!(!r.stderr.contains(".tmp-"), "{}", r.stderr);
    let args = ["train", "--out", s(&long), "--episodes", "1"];
    fails(tmp.path(), &args, OUTPUT, &["245 bytes"]);
}

/// Issue 14, defects 4 and 8: a wrong value in a model file names its field; NaN, Infinity
/// and a byte order mark are told apart from a truncated file; input files past their size
/// cap are refused from their size, naming the cap (sparse files: no disk, no memory).
#[test]
fn model_messages_name_the_field_and_oversized_inputs_are_refused_naming_the_cap() {
    let tmp = tempfile::tempdir().unwrap();
    let (good, v) = model_json(tmp.path());
    let text = std::fs::read_to_string(&good).unwrap();
    let bad = tmp.path().join("bad.json");
    let out = tmp.path().join("e");
    let eval = |content: &[u8], parts: &[&str]| {
        std::fs::write(&bad, content).unwrap();
        let r = fails(
            tmp.path(),
            &["eval", "--model", s(&bad), "--out", s(&out)],
            BAD_INPUT,
            parts,
        );
        assert!(!r.stderr.contains("truncated"), "{}", r.stderr);
    };
    let mut neg = v.clone();
    neg["hip"]["config"]["layers"] = Value::from(-5);
    eval(
        neg.to_string().as_bytes(),
        &["`hip`", "config.layers", "-5"],
    );
    let mut neg = v.clone();
    neg["scenario"]["train_swings"] = Value::from(-3);
    eval(neg.to_string().as_bytes(), &["scenario.train_swings", "-3"]);
    let dt = "\"dt_s\": ";
    assert!(text.contains(dt));
    for token in ["NaN", "Infinity", "-Infinity"] {
        let at = text.find(dt).unwrap() + dt.len();
        let end = at + text[at..].find([',', '\n']).unwrap();
        let edited = format!("{}{token}{}", &text[..at], &text[end..]);
        eval(
            edited.as_bytes(),
            &["is not a JSON number", "`dt_s`", "NaN or infinity"],
        );
    }
    eval(format!("\u{feff}{text}").as_bytes(), &["byte order mark"]);
    eval(b"{\"format\": \xff}", &["not UTF-8", "offset 11"]);

    // Caps: a model file and a config past theirs; an MCAP log has none (it is streamed): a
    // 4 GiB one without its end is read at its two ends and called truncated, not loaded.
    let big = tmp.path().join("big.json");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(32 * 1024 * 1024 + 1)
        .unwrap();
    fails(
        tmp.path(),
        &["eval", "--model", s(&big), "--out", s(&out)],
        BAD_INPUT,
        &[s(&big), "33554433 bytes", "32 MiB", "MAX_MODEL_FILE_BYTES"],
    );
    let toml = tmp.path().join("big.toml");
    std::fs::File::create(&toml)
        .unwrap()
        .set_len(1024 * 1024 + 1)
        .unwrap();
    fails(
        tmp.path(),
        &["train", "--config", s(&toml), "--out", s(&out)],
        BAD_INPUT,
        &[s(&toml), "1 MiB", "MAX_CONFIG_FILE_BYTES"],
    );
    let mcap = tmp.path().join("big.mcap");
    std::fs::write(&mcap, b"\x89MCAP0\r\n").unwrap();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&mcap)
        .unwrap()
        .set_len((4u64 << 30) + 1)
        .unwrap();
    fails(
        tmp.path(),
        &["inspect", s(&mcap)],
        BAD_INPUT,
        &[s(&mcap), "truncated", "no end magic"],
    );
    for f in [big, toml, mcap] {
        std::fs::remove_file(f).unwrap();
    }
}
