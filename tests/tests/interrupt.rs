//! Ctrl-C during `grp train`, through the built binary and a real SIGINT (`kill -INT`): the
//! first one stops both learners at the end of their current episode, the run writes the models
//! as trained so far (a loadable `model.json`), says so on stderr, and exits with 130; a second
//! one exits at once, leaving neither a result directory nor a staging directory behind.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{grp_bin, listing, s};

/// Starts a training run that would take hours, in `dir`.
fn start_long_training(dir: &Path, out: &Path) -> Child {
    let cfg = dir.join("long.toml");
    // Few swings so that the demonstrations and the final MCAP are quick; many episodes.
    std::fs::write(
        &cfg,
        "[scenario]\ntrain_swings = 6\ntest_swings = 4\n[hip]\nlayers = 3\nepisodes = 1000000\n[knee]\nlayers = 3\nepisodes = 1000000\n",
    )
    .unwrap();
    Command::new(grp_bin())
        .args(["train", "--config", s(&cfg), "--out", s(out), "--quiet"])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start grp train")
}

/// Waits until the run has created its staging directory (the Ctrl-C handler is installed
/// right after), then a little longer so that training is under way.
fn wait_until_training(dir: &Path, child: &mut Child) {
    let started = Instant::now();
    loop {
        if listing(dir).iter().any(|n| n.starts_with(".run.tmp-")) {
            break;
        }
        if let Some(st) = child.try_wait().unwrap() {
            panic!("grp train ended early with {st}");
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no staging directory after 60 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
}

fn sigint(child: &Child) {
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(st.success());
}

/// Waits (at most 120 s) and returns exit code, stdout, stderr.
fn finish(mut child: Child) -> (Option<i32>, String, String) {
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("grp did not stop within 120 s of Ctrl-C");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn ctrl_c_keeps_the_models_trained_so_far() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let mut child = start_long_training(tmp.path(), &out);
    wait_until_training(tmp.path(), &mut child);
    sigint(&child);
    let (code, _stdout, stderr) = finish(child);
    assert_eq!(code, Some(130), "stderr:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("interrupted: kept the models"), "{stderr}");
    assert!(stderr.contains("evaluation skipped"), "{stderr}");
    assert!(stderr.contains(s(&out)), "{stderr}");
    assert_eq!(
        listing(&out),
        ["config.toml", "model.json", "train.json", "train.mcap"]
    );
    // Nothing else in the parent: no staging directory, no temporary file.
    assert_eq!(
        listing(tmp.path()).len(),
        2 + 4,
        "{:?}",
        listing(tmp.path())
    );

    // The model is complete and loads; train.json says how far each learner got.
    let train: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("train.json")).unwrap()).unwrap();
    assert_eq!(train["interrupted"], serde_json::Value::Bool(true));
    let hip_done = train["hip"]["episodes"].as_array().unwrap().len();
    let knee_done = train["knee"]["episodes"].as_array().unwrap().len();
    assert!((1..1_000_000).contains(&hip_done), "{hip_done}");
    assert!((1..1_000_000).contains(&knee_done), "{knee_done}");
    assert!(
        stderr.contains(&format!("hip {hip_done} of 1000000 episodes")),
        "{stderr}"
    );
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("model.json")).unwrap()).unwrap();
    assert_eq!(
        model["hip"]["episodes_trained"].as_u64(),
        Some(hip_done as u64)
    );
    assert_eq!(
        model["knee"]["episodes_trained"].as_u64(),
        Some(knee_done as u64)
    );
    let model_path = out.join("model.json");
    let ev = tmp.path().join("ev");
    common::grp(&[
        "eval",
        "--model",
        s(&model_path),
        "--out",
        s(&ev),
        "--swings",
        "2",
        "--quiet",
    ])
    .expect_code(0);
    common::grp(&["inspect", s(&out.join("train.mcap"))]).expect_code(0);
}

#[test]
fn second_ctrl_c_exits_at_once_and_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let mut child = start_long_training(tmp.path(), &out);
    wait_until_training(tmp.path(), &mut child);
    sigint(&child);
    std::thread::sleep(Duration::from_millis(30));
    sigint(&child);
    let (code, _stdout, stderr) = finish(child);
    assert_eq!(code, Some(130), "stderr:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Either the second press came in time (nothing at all is left), or the run had already
    // committed its result (then it is complete). Never a staging directory or a temp file.
    let left = listing(tmp.path());
    assert!(
        !left
            .iter()
            .any(|n| n.contains(".tmp-") || n.contains(".old-")),
        "{left:?}"
    );
    if out.exists() {
        assert!(out.join("model.json").is_file(), "{left:?}\n{stderr}");
    } else {
        assert!(stderr.contains("exiting now"), "{stderr}");
        assert_eq!(left, ["long.toml"]);
    }
}

/// One Ctrl-C of `grp reproduce` keeps the configurations that finished: here the hip learners
/// (3 episodes) finish at once and the knee learners (a million episodes) never would. The run
/// exits 130 and leaves the hip models (`models/hip-1.json`, `models/hip-3.json` and the
/// recipes' hip learners, loadable, 3 episodes each), `config.toml` and `interrupted.json`
/// naming the stopped knee learners, and nothing else.
#[test]
fn ctrl_c_of_reproduce_keeps_the_configurations_that_finished() {
    let tmp = tempfile::tempdir().unwrap();
    let (cfg, out) = (tmp.path().join("c.toml"), tmp.path().join("rep"));
    std::fs::write(
        &cfg,
        // The hip's and the knee's episodes differ: each joint is segmented on its own.
        "shared_segments = false\n[scenario]\ntrain_swings = 4\ntest_swings = 2\n\
         validation_swings = 2\n[hip]\nepisodes = 3\n[knee]\nepisodes = 1000000\n",
    )
    .unwrap();
    // A thread per learner (six configurations and three recipes' pairs), so that the hip
    // learners do not wait for the knee's.
    let mut child = Command::new(grp_bin())
        .args(["reproduce", "--config", s(&cfg), "--out", s(&out)])
        .args(["--threads", "12", "--extra-test-swings", "2", "--quiet"])
        .current_dir(tmp.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start grp reproduce");
    let started = Instant::now();
    while !listing(tmp.path())
        .iter()
        .any(|n| n.starts_with(".rep.tmp-"))
    {
        assert!(
            child.try_wait().unwrap().is_none(),
            "grp reproduce ended early"
        );
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no staging directory after 60 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_secs(5));
    sigint(&child);
    let (code, _stdout, stderr) = finish(child);
    assert_eq!(code, Some(130), "stderr:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let files = listing(&out);
    assert!(
        files.starts_with(&[
            "config.toml".into(),
            "interrupted.json".into(),
            "models".into()
        ]),
        "{files:?}"
    );
    let models: Vec<&String> = files.iter().filter(|f| f.starts_with("models/")).collect();
    assert_eq!(models.len() + 3, files.len(), "{files:?}");
    for want in ["models/hip-1.json", "models/hip-3.json"] {
        assert!(files.iter().any(|f| f == want), "{want} missing: {files:?}");
    }
    for m in &models {
        assert!(
            m.contains("hip-") && !m.contains("knee"),
            "a stopped learner was kept: {m}"
        );
        let model: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(m)).unwrap()).unwrap();
        assert_eq!(model["episodes_trained"].as_u64(), Some(3), "{m}");
    }
    let interrupted = std::fs::read_to_string(out.join("interrupted.json")).unwrap();
    for name in ["knee-1", "knee-3", "knee-5", "knee-7"] {
        assert!(interrupted.contains(name), "{interrupted}");
    }
    // Nothing else next to it: no staging directory left.
    assert_eq!(listing(tmp.path()).len(), 1 + files.len() + 1);
}
