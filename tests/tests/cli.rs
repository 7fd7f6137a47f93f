//! The command line itself, through the built binary: single-joint model files (`--hip FILE
//! --knee FILE`) in `grp eval` and `grp simulate`, the same as the pair file they come from;
//! `--model` and its alias `--controller`; the velocity flags with their unit and their old
//! spelling; defaults in `--help`; `-q` and `--json` (every key documented in the README);
//! `grp train`'s closing line; the shortened hash of `grp inspect`'s table; `grp completions`
//! and `grp man`.

mod common;

use std::path::Path;

use common::{Run, grp, root, s, small_model};
use serde_json::Value;

fn json_of(r: &Run) -> Value {
    r.expect_code(0);
    serde_json::from_str(r.stdout.trim())
        .unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}):\n{}", r.stdout))
}

/// The README's "Output for scripts" section.
fn readme_scripts_section() -> String {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme
        .find("## Output for scripts")
        .expect("README has an \"Output for scripts\" section");
    let rest = &readme[start + 3..];
    rest[..rest.find("\n## ").unwrap_or(rest.len())].to_string()
}

/// Every top-level key of `v` is named (as `key`) in the README's section on JSON output.
#[track_caller]
fn keys_documented(v: &Value, command: &str) {
    let doc = readme_scripts_section();
    let obj = v.as_object().expect("a JSON object");
    assert!(!obj.is_empty());
    for k in obj.keys() {
        assert!(
            doc.contains(&format!("`{k}`")),
            "{command} --json key {k:?} is not documented in the README's \"Output for scripts\""
        );
    }
}

/// Writes the hip and the knee model of a pair file as two single-joint model files (what
/// `grp reproduce` writes into models/).
fn split_pair(model: &Path, dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let pair: Value = serde_json::from_str(&std::fs::read_to_string(model).unwrap()).unwrap();
    let (hip, knee) = (dir.join("hip-1.json"), dir.join("knee-2.json"));
    std::fs::write(&hip, serde_json::to_string_pretty(&pair["hip"]).unwrap()).unwrap();
    std::fs::write(&knee, serde_json::to_string_pretty(&pair["knee"]).unwrap()).unwrap();
    (hip, knee)
}

const SIM: [&str; 6] = [
    "--alpha-tgt-deg",
    "66",
    "--hip-velocity-rad-s",
    "-1.5",
    "--knee-velocity-rad-s",
    "-4",
];

#[test]
fn single_joint_files_drive_eval_and_simulate_like_their_pair_file() {
    let tmp = tempfile::tempdir().unwrap();
    let run = small_model(tmp.path(), "run");
    let model = run.join("model.json");
    let config = run.join("config.toml");
    let (hip, knee) = split_pair(&model, tmp.path());

    // grp eval: the pair file, and the two files in the pair's scenario, give the same report.
    let (ev1, ev2) = (tmp.path().join("ev1"), tmp.path().join("ev2"));
    let a = json_of(&grp(&[
        "eval",
        "--model",
        s(&model),
        "--swings",
        "3",
        "--out",
        s(&ev1),
        "--json",
        "--quiet",
    ]));
    let b = json_of(&grp(&[
        "eval",
        "--hip",
        s(&hip),
        "--knee",
        s(&knee),
        "--config",
        s(&config),
        "--swings",
        "3",
        "--out",
        s(&ev2),
        "--json",
        "--quiet",
    ]));
    for k in [
        "swings",
        "seed",
        "target",
        "learned",
        "imitation",
        "fit",
        "model_hash",
    ] {
        assert_eq!(a[k], b[k], "eval --json {k}");
    }
    assert_eq!(a["swings"], 3);
    assert_eq!(b["eval_json"], s(&ev2.join("eval.json")));
    keys_documented(&a, "eval");
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(ev2.join("eval.json")).unwrap()).unwrap();
    assert_eq!(
        file["learned"], b["learned"],
        "--json repeats eval.json's summary"
    );
    assert_eq!(
        std::fs::read(ev1.join("eval.json")).unwrap(),
        std::fs::read(ev2.join("eval.json")).unwrap()
    );

    // grp simulate: --model, its alias --controller, and --hip/--knee give the same swing.
    let sim = |extra: &[&str], out: &str| {
        let out = tmp.path().join(out);
        let mut args = vec!["simulate"];
        args.extend(SIM);
        args.extend(extra);
        args.extend(["--out", s(&out), "--json"]);
        json_of(&grp(&args))
    };
    let m = sim(&["--model", s(&model)], "m.mcap");
    let c = sim(&["--controller", s(&model)], "c.mcap");
    let j = sim(
        &["--hip", s(&hip), "--knee", s(&knee), "--config", s(&config)],
        "j.mcap",
    );
    for k in [
        "controller",
        "outcome",
        "duration_s",
        "steps",
        "alpha_end_deg",
        "error_deg",
    ] {
        assert_eq!(m[k], c[k], "simulate --json {k}");
        assert_eq!(m[k], j[k], "simulate --json {k}");
    }
    assert!(m["controller"].as_str().unwrap().starts_with("learned:"));
    keys_documented(&m, "simulate");
}

#[test]
fn model_flags_are_checked_with_the_flag_to_use_instead() {
    let tmp = tempfile::tempdir().unwrap();
    let run = small_model(tmp.path(), "run");
    let model = run.join("model.json");
    let (hip, knee) = split_pair(&model, tmp.path());
    let out = tmp.path().join("o.mcap");
    let sim = |extra: &[&str]| {
        let mut args = vec!["simulate"];
        args.extend(SIM);
        args.extend(extra);
        args.extend(["--out", s(&out)]);
        grp(&args)
    };
    // A single-joint file where the pair is expected, and the other way round: exit 3.
    sim(&["--model", s(&hip)])
        .expect_code(3)
        .stderr_has(&["the model of one joint", "--hip FILE --knee FILE"]);
    grp(&["eval", "--model", s(&hip), "--out", s(tmp.path())])
        .expect_code(3)
        .stderr_has(&["--hip FILE --knee FILE"]);
    sim(&["--hip", s(&model), "--knee", s(&knee)])
        .expect_code(3)
        .stderr_has(&["--hip", "is a model pair file", "--model instead"]);
    // Usage: one of the two without the other, both forms at once, --config without --hip,
    // --hip/--knee without --out in eval.
    sim(&["--hip", s(&hip)])
        .expect_code(2)
        .stderr_has(&["--knee"]);
    sim(&["--model", s(&model), "--hip", s(&hip), "--knee", s(&knee)]).expect_code(2);
    sim(&["--config", s(&run.join("config.toml"))])
        .expect_code(2)
        .stderr_has(&["--hip"]);
    grp(&["eval", "--hip", s(&hip), "--knee", s(&knee)])
        .expect_code(2)
        .stderr_has(&["--out"]);
    grp(&["eval", "--out", s(tmp.path())]).expect_code(2);
    assert!(!out.exists());
}

#[test]
fn velocity_flags_carry_their_unit_and_keep_the_old_spelling() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a.mcap"), tmp.path().join("b.mcap"));
    let new = json_of(&grp(&[
        "simulate",
        "--alpha-tgt-deg",
        "70",
        "--hip-velocity-rad-s",
        "-2",
        "--knee-velocity-rad-s",
        "-4",
        "--out",
        s(&a),
        "--json",
    ]));
    let old = json_of(&grp(&[
        "simulate",
        "--alpha-tgt-deg",
        "70",
        "--hip-velocity",
        "-2",
        "--knee-velocity",
        "-4",
        "--out",
        s(&b),
        "--json",
    ]));
    assert_eq!(new, {
        let mut o = old.clone();
        o["mcap"] = new["mcap"].clone();
        o
    });
    assert_eq!(new["outcome"], "touchdown");
    assert_eq!(new["controller"], "target");
    assert!(new["csv"].is_null());
    let help = grp(&["simulate", "--help"]);
    help.expect_code(0);
    for part in [
        "--hip-velocity-rad-s <V>",
        "--knee-velocity-rad-s <W>",
        "[alias: --hip-velocity]",
        "[alias: --knee-velocity]",
        "[alias: --controller]",
    ] {
        assert!(
            help.stdout.contains(part),
            "no {part:?} in:\n{}",
            help.stdout
        );
    }
    // An error names the flag as it is now spelt.
    grp(&[
        "simulate",
        "--alpha-tgt-deg",
        "70",
        "--hip-velocity",
        "1000",
        "--knee-velocity",
        "-4",
        "--out",
        s(&b),
    ])
    .expect_code(2)
    .stderr_has(&["--hip-velocity-rad-s must be within"]);
}

#[test]
fn help_shows_the_defaults_of_episodes_seed_and_swings() {
    for (cmd, parts) in [
        (
            "train",
            &[
                "[default: the config's; 1000 without --config]",
                "[default: the config's; 1 without --config]",
            ][..],
        ),
        (
            "reproduce",
            &[
                "[default: the config's; 1000 without --config]",
                "[default: the config's; 1 without --config]",
            ][..],
        ),
        (
            "eval",
            &[
                "[default: the scenario's test set size, 20 in the built-in scenario]",
                "[default: the scenario's test seed, 20240002 in the built-in scenario]",
            ][..],
        ),
    ] {
        let help = grp(&[cmd, "--help"]);
        help.expect_code(0);
        // clap wraps nothing here (no terminal); the text is on one line.
        for p in parts {
            assert!(
                help.stdout.contains(p),
                "grp {cmd} --help has no {p:?}:\n{}",
                help.stdout
            );
        }
    }
}

#[test]
fn quiet_json_inspect_and_the_closing_line_of_train() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("small.toml");
    std::fs::write(&cfg, common::SMALL_CONFIG).unwrap();
    let run = tmp.path().join("run");
    let r = grp(&[
        "train",
        "--config",
        s(&cfg),
        "--out",
        s(&run),
        "--no-eval",
        "--quiet",
    ]);
    r.expect_code(0);
    // The closing line names the files and the size the log takes on disk.
    let last = r.stdout.lines().last().unwrap_or_default();
    let size = std::fs::metadata(run.join("train.mcap")).unwrap().len() as f64;
    let size = if size < 1e6 {
        format!("{:.0} kB", size / 1e3)
    } else {
        format!("{:.1} MB", size / 1e6)
    };
    assert_eq!(
        last,
        format!(
            "wrote model.json, config.toml, train.json, train.mcap into {} (train.mcap {size} on \
             disk)",
            run.display()
        ),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout
            .contains("torque fit of the final models over the training swings")
    );

    // simulate -q: nothing on stdout, the log written.
    let log = tmp.path().join("l.mcap");
    let model = run.join("model.json");
    let mut args = vec!["simulate"];
    args.extend(SIM);
    args.extend(["--model", s(&model), "--out", s(&log), "-q"]);
    let r = grp(&args);
    r.expect_code(0);
    assert_eq!(r.stdout, "");
    assert!(log.is_file());

    // inspect: the table shortens the 64-hex hash; --json has it in full; -q only checks.
    let pair: Value = serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let hash = pair["content_hash"].as_str().unwrap();
    assert_eq!(hash.len(), 64);
    let table = grp(&["inspect", s(&log)]);
    table.expect_code(0);
    assert!(
        table.stdout.contains(&format!("learned:{}…", &hash[..12])),
        "{}",
        table.stdout
    );
    let swings_table = &table.stdout[table.stdout.find("swings:").unwrap()..];
    assert!(!swings_table.contains(hash), "{swings_table}");
    let widest = swings_table
        .lines()
        .map(|l| l.chars().count())
        .max()
        .unwrap();
    assert!(widest <= 120, "the swings table is {widest} columns wide");
    let v = json_of(&grp(&["inspect", s(&log), "--json"]));
    assert_eq!(v["swings"][0]["controller"], format!("learned:{hash}"));
    assert_eq!(v["swings"].as_array().unwrap().len(), 1);
    assert!(v["messages"].as_u64().unwrap() > 100);
    let topics: Vec<&str> = v["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["topic"].as_str().unwrap())
        .collect();
    assert!(topics.contains(&"/grp/knee"), "{topics:?}");
    keys_documented(&v, "inspect");
    let q = grp(&["inspect", "-q", s(&log)]);
    q.expect_code(0);
    assert_eq!(q.stdout, "");
    let bad = tmp.path().join("bad.mcap");
    let bytes = std::fs::read(&log).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let q = grp(&["inspect", "--quiet", s(&bad)]);
    q.expect_code(3);
    assert_eq!(q.stdout, "");
    grp(&["inspect", "-q", "--json", s(&log)]).expect_code(2);
}

#[test]
fn completions_and_man_pages_come_from_the_flags() {
    for shell in ["bash", "zsh", "fish", "powershell", "elvish"] {
        let r = grp(&["completions", shell]);
        r.expect_code(0);
        for part in ["simulate", "hip-velocity-rad-s", "reproduce", "completions"] {
            assert!(r.stdout.contains(part), "{shell} completions lack {part:?}");
        }
    }
    // The bash script is valid bash.
    let bash = grp(&["completions", "bash"]).stdout;
    let tmp = tempfile::tempdir().unwrap();
    let script = tmp.path().join("grp.bash");
    std::fs::write(&script, &bash).unwrap();
    let st = std::process::Command::new("bash")
        .arg("-n")
        .arg(&script)
        .status()
        .expect("run bash");
    assert!(st.success(), "bash -n rejects the completion script");
    grp(&["completions", "tcsh"]).expect_code(2);

    let man = grp(&["man"]);
    man.expect_code(0);
    assert!(man.stdout.contains(".TH grp 1"), "{}", man.stdout);
    for sub in [
        "train",
        "eval",
        "simulate",
        "inspect",
        "reproduce",
        "completions",
    ] {
        assert!(man.stdout.contains(sub), "grp(1) does not list {sub}");
    }
    let page = grp(&["man", "simulate"]);
    page.expect_code(0);
    assert!(page.stdout.contains(".TH grp-simulate 1"));
    assert!(
        page.stdout.contains("hip\\-velocity\\-rad\\-s"),
        "{}",
        page.stdout
    );
    grp(&["man", "nope"])
        .expect_code(2)
        .stderr_has(&["no subcommand \"nope\"", "train"]);
}
