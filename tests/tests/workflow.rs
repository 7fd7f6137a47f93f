//! The `grp` workflow end to end, through the built binary: the paper's default training run
//! (hip 1 layer, knee 3 layers, 40 demonstration swings) on a reduced episode count with its
//! evaluation, then `grp eval`, `grp simulate` and `grp inspect` on what it wrote, every MCAP
//! file read back by the independent Python checker; and the determinism contract, `--threads 1`
//! and `--threads 2` writing byte-identical `model.json` and `eval.json`.

mod common;

use common::{check_mcap_with_python, grp, listing, s};
use serde_json::Value;

fn json(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[track_caller]
fn assert_summary(v: &Value, swings: usize) {
    for who in ["target", "learned"] {
        let c = &v[who];
        for k in ["mean_deg", "max_deg", "touchdowns", "timeouts", "diverged"] {
            assert!(c.get(k).is_some(), "eval.json {who} has no {k}: {c}");
        }
        let n = c["touchdowns"].as_u64().unwrap()
            + c["timeouts"].as_u64().unwrap()
            + c["diverged"].as_u64().unwrap();
        assert_eq!(n as usize, swings, "{who}: outcomes do not add up");
    }
    let per = v["swings"].as_array().unwrap();
    assert_eq!(per.len(), swings);
    for sw in per {
        for k in ["alpha_tgt_deg", "hip_velocity", "knee_velocity"] {
            assert!(sw[k].is_f64(), "swing without {k}: {sw}");
        }
        for who in ["target", "learned"] {
            assert!(
                sw[who]["outcome"].is_string(),
                "swing without outcome: {sw}"
            );
        }
    }
    // The target controller lands every test swing of the paper's scenario.
    assert_eq!(v["target"]["touchdowns"].as_u64(), Some(swings as u64));
}

#[test]
fn default_train_then_eval_simulate_inspect() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let r = grp(&["train", "--out", s(&run), "--episodes", "20", "--quiet"]);
    r.expect_code(0);
    assert!(
        r.stdout.contains("trained hip and knee on 40 swings")
            && r.stdout.contains("6 of 6 layers live in each joint"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout.contains("mean error"),
        "no evaluation table:\n{}",
        r.stdout
    );
    assert_eq!(
        listing(&run),
        [
            "config.toml",
            "eval.json",
            "eval.mcap",
            "model.json",
            "train.json",
            "train.mcap"
        ]
    );
    // Nothing but the result directory was created (no staging or temporary files).
    assert_eq!(listing(tmp.path()).len(), 7, "{:?}", listing(tmp.path()));
    let train = json(&run.join("train.json"));
    assert_eq!(train["interrupted"], Value::Bool(false));
    assert_eq!(train["hip"]["episodes"].as_array().unwrap().len(), 20);
    assert_eq!(train["knee"]["episodes"].as_array().unwrap().len(), 20);
    let model = json(&run.join("model.json"));
    assert_eq!(model["format"], "grp-swingleg-model");
    assert_eq!(train["model_hash"], model["content_hash"]);
    // The switches were chosen after training, and the summary says what that did.
    let choice = &train["switch_choice"];
    assert_eq!(
        choice["candidates"].as_u64(),
        Some(64 * (choice["detectors"].as_array().unwrap().len() as u64))
    );
    assert!(
        r.stdout.contains("switches chosen by closed loop: "),
        "{}",
        r.stdout
    );
    assert_summary(&json(&run.join("eval.json")), 20);
    // The resolved config repeats the run.
    let cfg = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(cfg.contains("episodes = 20"), "{cfg}");

    // grp eval on the model, elsewhere, with another test set.
    let ev = tmp.path().join("eval");
    let model_path = run.join("model.json");
    grp(&[
        "eval",
        "--model",
        s(&model_path),
        "--swings",
        "3",
        "--seed",
        "9",
        "--out",
        s(&ev),
        "--quiet",
    ])
    .expect_code(0);
    assert_eq!(listing(&ev), ["eval.json", "eval.mcap"]);
    assert_summary(&json(&ev.join("eval.json")), 3);

    // Beyond 20 swings the table shows the first 5 and the worst 5, numbered as in eval.mcap
    // (2i the target, 2i + 1 the learned pair), and says where the rest is; every line but
    // the one naming the files fits 80 columns.
    let many = tmp.path().join("eval-many");
    let r = grp(&[
        "eval",
        "--model",
        s(&model_path),
        "--swings",
        "26",
        "--log",
        "none",
        "--out",
        s(&many),
        "--quiet",
    ]);
    r.expect_code(0);
    let rows: Vec<&str> = r
        .stdout
        .lines()
        .filter(|l| {
            l.split_whitespace()
                .nth(1)
                .is_some_and(|c| c == "target" || c == "learned")
        })
        .collect();
    assert_eq!(rows.len(), 2 * 10, "{}", r.stdout);
    assert!(
        rows[0].trim_start().starts_with("0  target"),
        "{}",
        r.stdout
    );
    assert!(
        rows[1].trim_start().starts_with("1  learned"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout.contains("… 16 more of the 26 test swings in "),
        "{}",
        r.stdout
    );
    for line in r.stdout.lines().filter(|l| !l.starts_with("wrote ")) {
        assert!(line.chars().count() <= 80, "{line}\n{}", r.stdout);
    }
    let all = json(&many.join("eval.json"));
    assert_eq!(all["swings"].as_array().unwrap().len(), 26);

    // --log summary: the same eval.json, a log of one message per swing that inspect reads;
    // --log none: no log at all.
    for (mode, files) in [
        ("summary", &["eval.json", "eval.mcap"][..]),
        ("none", &["eval.json"][..]),
    ] {
        let dir = tmp.path().join(format!("eval-{mode}"));
        let args = [
            "eval",
            "--model",
            s(&model_path),
            "--swings",
            "3",
            "--seed",
            "9",
        ];
        grp(&[&args[..], &["--out", s(&dir), "--quiet", "--log", mode]].concat()).expect_code(0);
        assert_eq!(listing(&dir), files, "--log {mode}");
        assert_eq!(
            std::fs::read(dir.join("eval.json")).unwrap(),
            std::fs::read(ev.join("eval.json")).unwrap(),
            "--log {mode}"
        );
        if mode == "summary" {
            let log = dir.join("eval.mcap");
            let full = std::fs::metadata(ev.join("eval.mcap")).unwrap().len();
            assert!(std::fs::metadata(&log).unwrap().len() * 20 < full);
            let r = grp(&["inspect", s(&log)]);
            r.expect_code(0);
            assert!(r.stdout.contains("/swingleg/swing"), "{}", r.stdout);
            assert!(!r.stdout.contains("/swingleg/state"), "{}", r.stdout);
        }
    }

    // grp simulate, with the target controller and with the model, MCAP and CSV.
    let sim_t = tmp.path().join("target.mcap");
    let csv = tmp.path().join("target.csv");
    let r = grp(&[
        "simulate",
        "--alpha-tgt-deg",
        "70",
        "--hip-velocity",
        "-2",
        "--knee-velocity",
        "-4",
        "--out",
        s(&sim_t),
        "--csv",
        s(&csv),
    ]);
    r.expect_code(0);
    assert!(r.stdout.contains("outcome touchdown"), "{}", r.stdout);
    assert!(
        r.stdout.contains(&format!("wrote {} (", sim_t.display()))
            && r.stdout.contains(&format!(") and {}", csv.display())),
        "{}",
        r.stdout
    );
    let csv_text = std::fs::read_to_string(&csv).unwrap();
    // ASCII headers; the target's phase (1–4) on every row.
    let header: Vec<&str> = csv_text.lines().next().unwrap().split(',').collect();
    assert!(header.iter().all(|h| h.is_ascii()), "{header:?}");
    assert_eq!(&header[..2], ["t_s", "hip_angle_rad"]);
    let phase = header
        .iter()
        .position(|h| *h == "phase")
        .expect("a phase column");
    assert!(!header.contains(&"hip_layer"));
    let phases: std::collections::BTreeSet<&str> = csv_text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(phase).unwrap())
        .collect();
    assert_eq!(phases.into_iter().collect::<Vec<_>>(), ["1", "2", "3", "4"]);
    assert!(csv_text.lines().count() > 100);
    let sim_l = tmp.path().join("learned.mcap");
    let csv_l = tmp.path().join("learned.csv");
    grp(&[
        "simulate",
        "--alpha-tgt-deg",
        "60",
        "--hip-velocity",
        "-1",
        "--knee-velocity",
        "-3",
        "--controller",
        s(&model_path),
        "--out",
        s(&sim_l),
        "--csv",
        s(&csv_l),
    ])
    .expect_code(0);
    // A learned pair: no phase, the layer in charge of each joint, which only advances.
    let csv_text = std::fs::read_to_string(&csv_l).unwrap();
    let header: Vec<&str> = csv_text.lines().next().unwrap().split(',').collect();
    assert!(!header.contains(&"phase"), "{header:?}");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (hl, kl) = (col("hip_layer"), col("knee_layer"));
    let layers: Vec<(usize, usize)> = csv_text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (v[hl].parse().unwrap(), v[kl].parse().unwrap())
        })
        .collect();
    assert_eq!(layers[0], (0, 0));
    assert!(
        layers
            .windows(2)
            .all(|w| w[1].0 >= w[0].0 && w[1].1 >= w[0].1)
    );
    assert!(layers.last().unwrap().1 > 0, "the knee never switched");

    // grp inspect on every log: topics, swings, checks.
    let train_mcap = run.join("train.mcap");
    let eval_mcap = run.join("eval.mcap");
    let eval2_mcap = ev.join("eval.mcap");
    let logs = [&train_mcap, &eval_mcap, &eval2_mcap, &sim_t, &sim_l];
    for log in logs {
        let r = grp(&["inspect", s(log)]);
        r.expect_code(0);
        for part in [
            "/swingleg/state",
            "/tf",
            "/swingleg/scene",
            "swings:",
            ": ok",
        ] {
            assert!(
                r.stdout.contains(part),
                "inspect {}: no {part:?}\n{}",
                log.display(),
                r.stdout
            );
        }
    }
    assert!(
        grp(&["inspect", s(&train_mcap)])
            .stdout
            .contains("swings: 40")
    );
    assert!(grp(&["inspect", s(&sim_l)]).stdout.contains("/grp/knee"));
    check_mcap_with_python(&logs.map(|p| p.as_path()));
}

#[test]
fn one_and_two_threads_write_identical_model_and_eval() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("small.toml");
    std::fs::write(
        &cfg,
        "[scenario]\ntrain_swings = 8\ntest_swings = 6\n[hip]\nlayers = 3\n[knee]\nlayers = 3\n",
    )
    .unwrap();
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let out = tmp.path().join(format!("t{threads}"));
        grp(&[
            "train",
            "--config",
            s(&cfg),
            "--episodes",
            "6",
            "--seed",
            "11",
            "--threads",
            threads,
            "--out",
            s(&out),
            "--quiet",
        ])
        .expect_code(0);
        outs.push(out);
    }
    for file in ["model.json", "eval.json", "config.toml"] {
        let a = std::fs::read(outs[0].join(file)).unwrap();
        let b = std::fs::read(outs[1].join(file)).unwrap();
        assert!(a == b, "{file} differs between --threads 1 and --threads 2");
    }
    // And a standalone eval of the same model with either pool size.
    let model = outs[0].join("model.json");
    for threads in ["1", "2"] {
        let ev = tmp.path().join(format!("e{threads}"));
        grp(&[
            "eval",
            "--model",
            s(&model),
            "--threads",
            threads,
            "--out",
            s(&ev),
            "--quiet",
        ])
        .expect_code(0);
    }
    assert_eq!(
        std::fs::read(tmp.path().join("e1/eval.json")).unwrap(),
        std::fs::read(tmp.path().join("e2/eval.json")).unwrap()
    );
    assert_eq!(
        std::fs::read(tmp.path().join("e1/eval.json")).unwrap(),
        std::fs::read(outs[0].join("eval.json")).unwrap(),
        "grp eval does not reproduce the evaluation of grp train"
    );
}
