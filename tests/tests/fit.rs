//! `grp fit` through the built binary: a CSV of two regimes (a = 2x while x < 0.5, then
//! a = −x, six episodes of 40 rows, labelled by regime) gives model.json, fit.json and the
//! layers figure, exit 0; a file that lacks a named column exits 3 naming the column and the
//! columns there are, and leaves no output directory. (The README's `grp fit` example runs in
//! py/tests/test_doc_examples.py, with every other example.)

mod common;

use std::path::Path;

use common::{grp, listing, s};
use serde_json::Value;

/// Six episodes of 40 rows: x rising from 0.2 (each episode a little higher), v its step,
/// a = 2x before x = 0.5 and −x after; the regime as the label.
fn write_demos(path: &Path) {
    let mut csv = String::from("run,x,v,a,regime\n");
    for e in 0..6 {
        for t in 0..40 {
            let x = 0.2 + 0.015 * f64::from(t) + 0.01 * f64::from(e);
            let (a, regime) = if x < 0.5 { (2.0 * x, 0) } else { (-x, 1) };
            csv.push_str(&format!("ep{e},{x},0.015,{a},{regime}\n"));
        }
    }
    std::fs::write(path, csv).unwrap();
}

/// Few episodes: the test checks the command and its files, not the fit's quality.
const QUICK: &str =
    "layers = 3\nepisodes = 40\nsegment_every = 10\nsegment_rounds = 2\nrefit_episodes = 20\n";

#[test]
fn fit_on_a_csv_writes_the_model_the_report_and_the_figure() {
    let dir = tempfile::tempdir().unwrap();
    let (demos, cfg, out) = (
        dir.path().join("demos.csv"),
        dir.path().join("quick.toml"),
        dir.path().join("fit"),
    );
    write_demos(&demos);
    std::fs::write(&cfg, QUICK).unwrap();
    let r = grp(&[
        "fit",
        "--demos",
        s(&demos),
        "--obs",
        "x,v",
        "--act",
        "a",
        "--episode",
        "run",
        "--labels",
        "regime",
        "--config",
        s(&cfg),
        "--seed",
        "3",
        "--out",
        s(&out),
        "--quiet",
    ]);
    r.expect_code(0);
    assert!(
        r.stdout.contains("wrote model.json, fit.json"),
        "{}",
        r.stdout
    );
    for f in [
        "model.json",
        "fit.json",
        "config.toml",
        "layers.svg",
        "layers.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing: {:?}", listing(&out));
    }
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    let episodes = report["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 6);
    assert_eq!(episodes[0]["layers"].as_array().unwrap().len(), 40);
    assert_eq!(report["outputs"][0]["name"], "a");
    assert!(report["modularity"].is_object(), "{report}");
    let svg = std::fs::read_to_string(out.join("layers.svg")).unwrap();
    assert!(
        svg.contains("episode 0") && svg.contains("<svg"),
        "{svg:.200}"
    );
}

#[test]
fn a_missing_column_exits_3_naming_it_and_leaves_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("demos.csv");
    write_demos(&demos);
    let out = dir.path().join("fit");
    let before = listing(dir.path());
    let r = grp(&[
        "fit",
        "--demos",
        s(&demos),
        "--obs",
        "x,speed",
        "--act",
        "a",
        "--out",
        s(&out),
    ]);
    r.expect_code(3).stderr_has(&[
        "no column \"speed\" (given to --obs)",
        "the file has: run, x, v, a, regime",
        "demos.csv",
    ]);
    assert!(!out.exists());
    assert_eq!(listing(dir.path()), before);
}

#[test]
fn a_log_of_grp_simulate_is_read_with_the_swing_leg_preset() {
    let dir = tempfile::tempdir().unwrap();
    let (log, out) = (dir.path().join("swing.mcap"), dir.path().join("fit"));
    grp(&[
        "simulate",
        "--alpha-tgt-deg",
        "70",
        "--hip-velocity-rad-s",
        "-2",
        "--knee-velocity-rad-s",
        "-4",
        "--out",
        s(&log),
        "--quiet",
    ])
    .expect_code(0);
    let r = grp(&[
        "fit",
        "--demos",
        s(&log),
        "--episodes",
        "5",
        "--out",
        s(&out),
    ]);
    r.expect_code(0)
        .stderr_has(&["--topic /swingleg/state", "--episode swing"]);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert_eq!(
        report["outputs"][1]["name"],
        "/swingleg/target.knee_torque_nm"
    );
    assert!(
        report["modularity"].is_object(),
        "the target's phases are the labels"
    );
}
