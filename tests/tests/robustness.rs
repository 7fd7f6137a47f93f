//! Disturbances on the command line: the push flags change the evaluation and reach the log,
//! bad values are refused by flag, and `grp eval --suite robustness` writes its table, JSON and
//! figure at a small size.

mod common;

use common::{grp, s, small_model};
use serde_json::Value;

fn json_of(out: &str) -> Value {
    serde_json::from_str(out.trim()).unwrap()
}

#[test]
fn push_flags_change_the_evaluation_and_a_bad_one_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let model = small_model(tmp.path(), "run").join("model.json");
    let eval = |dir: &str, extra: &[&str]| {
        let out = tmp.path().join(dir);
        let mut args = vec![
            "eval",
            "--model",
            s(&model),
            "--swings",
            "4",
            "--out",
            s(&out),
            "--json",
            "--quiet",
            "--log",
            "none",
        ];
        args.extend_from_slice(extra);
        json_of(&grp(&args).expect_code(0).stdout)
    };
    let free = eval("free", &[]);
    let zero = eval(
        "zero",
        &["--noise-angle-rad", "0", "--noise-velocity-rad-s", "0"],
    );
    assert_eq!(free["learned"], zero["learned"]);
    assert_eq!(free["imitation"], zero["imitation"]);
    let pushed = eval("pushed", &["--push-hip-nm", "150", "--push-knee-nm", "40"]);
    assert_ne!(free["target"], pushed["target"]);
    grp(&[
        "eval",
        "--model",
        s(&model),
        "--out",
        s(&tmp.path().join("bad")),
        "--push-hip-nm",
        "-3",
    ])
    .expect_code(2)
    .stderr_has(&["disturbance.push.hip_nm", "-3"]);
    grp(&[
        "eval",
        "--model",
        s(&model),
        "--out",
        s(&tmp.path().join("bad2")),
        "--mass-scale",
        "0",
    ])
    .expect_code(2)
    .stderr_has(&["plant_scale.thigh_mass"]);
    // grp simulate logs the push on /swingleg/disturbance.
    let mcap = tmp.path().join("pushed.mcap");
    grp(&[
        "simulate",
        "--alpha-tgt-deg",
        "70",
        "--hip-velocity-rad-s",
        "-2",
        "--knee-velocity-rad-s",
        "-4",
        "--push-knee-nm",
        "30",
        "--out",
        s(&mcap),
        "--quiet",
    ])
    .expect_code(0);
    let inspect = json_of(&grp(&["inspect", s(&mcap), "--json"]).expect_code(0).stdout);
    let topics: Vec<&str> = inspect["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["topic"].as_str().unwrap())
        .collect();
    assert!(topics.contains(&"/swingleg/disturbance"), "{topics:?}");
}

#[test]
fn the_robustness_suite_writes_its_table_json_and_figure() {
    let tmp = tempfile::tempdir().unwrap();
    let model = small_model(tmp.path(), "run").join("model.json");
    let out = tmp.path().join("suite");
    let r = grp(&[
        "eval",
        "--model",
        s(&model),
        "--suite",
        "robustness",
        "--swings",
        "3",
        "--out",
        s(&out),
        "--quiet",
    ]);
    r.expect_code(0);
    assert!(
        r.stdout.contains("| hip 800 + knee 300 N·m |"),
        "{}",
        r.stdout
    );
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("robustness.json")).unwrap())
            .unwrap();
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 20);
    for row in rows {
        let g = &row["grp"];
        let n = g["touchdowns"].as_u64().unwrap()
            + g["timeouts"].as_u64().unwrap()
            + g["diverged"].as_u64().unwrap();
        assert_eq!(n, 3, "{row}");
    }
    for f in ["robustness.md", "robustness.svg", "robustness.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The suite sets its own disturbances.
    grp(&[
        "eval",
        "--model",
        s(&model),
        "--suite",
        "robustness",
        "--out",
        s(&out),
        "--force",
        "--push-hip-nm",
        "5",
    ])
    .expect_code(2)
    .stderr_has(&["--push-hip-nm", "--suite"]);
    // A second run refuses to replace them without --force.
    grp(&[
        "eval",
        "--model",
        s(&model),
        "--suite",
        "robustness",
        "--swings",
        "3",
        "--out",
        s(&out),
        "--quiet",
    ])
    .expect_code(4);
}
