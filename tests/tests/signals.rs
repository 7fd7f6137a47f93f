//! SIGTERM (what `timeout`, systemd and batch schedulers send) is handled like Ctrl-C (issue
//! 14, defect 5), through the built binary and a real `kill -TERM`: `grp train` stops at the end
//! of an episode, keeps the models trained so far and exits with 130; `grp eval` exits at once
//! with 130 and leaves no temporary file. What a killed run (SIGKILL) could not remove is removed
//! by the next run writing the same output.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{grp, grp_bin, listing, s, small_model};

const INTERRUPTED: i32 = 130;
/// Above Linux's largest PID (2²²): never a live process.
const DEAD_PID: u32 = 999_999_999;

fn spawn(dir: &Path, args: &[&str]) -> Child {
    Command::new(grp_bin())
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start grp")
}

/// Waits (at most 60 s) until an entry under `dir` starts with `prefix`.
fn wait_for(dir: &Path, prefix: &str, child: &mut Child) {
    let started = Instant::now();
    while !listing(dir).iter().any(|n| n.starts_with(prefix)) {
        if let Some(st) = child.try_wait().unwrap() {
            panic!("grp ended with {st} before creating {prefix}*");
        }
        assert!(started.elapsed() < Duration::from_secs(60), "no {prefix}*");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn sigterm(child: &Child) {
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(st.success());
}

/// Waits (at most 120 s) and returns exit code (None: killed by the signal) and stderr.
fn finish(mut child: Child) -> (Option<i32>, String) {
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("grp did not stop within 120 s of SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    (out.status.code(), stderr)
}

#[test]
fn sigterm_during_train_keeps_the_models_trained_so_far() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("long.toml");
    std::fs::write(
        &cfg,
        "[scenario]\ntrain_swings = 6\ntest_swings = 4\n[hip]\nepisodes = 1000000\n[knee]\nepisodes = 1000000\n",
    )
    .unwrap();
    let mut child = spawn(
        tmp.path(),
        &["train", "--config", s(&cfg), "--out", "run", "--quiet"],
    );
    wait_for(tmp.path(), ".run.tmp-", &mut child);
    std::thread::sleep(Duration::from_millis(1500));
    sigterm(&child);
    let (code, stderr) = finish(child);
    assert_eq!(code, Some(INTERRUPTED), "{stderr}");
    assert!(stderr.contains("interrupted: kept the models"), "{stderr}");
    let run = tmp.path().join("run");
    for f in ["model.json", "config.toml", "train.json", "train.mcap"] {
        assert!(run.join(f).is_file(), "{f} missing: {:?}", listing(&run));
    }
    assert_eq!(
        listing(tmp.path())
            .iter()
            .filter(|n| !n.contains('/'))
            .collect::<Vec<_>>(),
        ["long.toml", "run"]
    );
}

#[test]
fn sigterm_during_eval_exits_and_leaves_no_temporary_file() {
    let tmp = tempfile::tempdir().unwrap();
    let model = small_model(tmp.path(), "m").join("model.json");
    let mut child = spawn(
        tmp.path(),
        &[
            "eval",
            "--model",
            s(&model),
            "--swings",
            "60",
            "--out",
            "e",
            "--quiet",
        ],
    );
    let out = tmp.path().join("e");
    wait_for(tmp.path(), "e/eval.mcap.tmp-", &mut child);
    sigterm(&child);
    let (code, stderr) = finish(child);
    assert_eq!(code, Some(INTERRUPTED), "{stderr}");
    // The directory eval created is removed with its temporary files.
    assert!(!out.exists(), "{:?}", listing(&out));
}

#[test]
fn what_a_killed_run_left_is_removed_by_the_next_run() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = small_model(tmp.path(), "m");
    let model = dir.join("model.json");
    // A train killed with SIGKILL leaves its staging directory; an eval its temporary files.
    let stale_dir = tmp.path().join(format!(".run.tmp-{DEAD_PID}"));
    std::fs::create_dir(&stale_dir).unwrap();
    std::fs::write(stale_dir.join("train.mcap"), vec![0u8; 1000]).unwrap();
    let stale_files = [
        dir.join(format!("eval.mcap.tmp-{DEAD_PID}")),
        dir.join(format!(".eval.json.tmp-{DEAD_PID}")),
    ];
    for f in &stale_files {
        std::fs::write(f, "stale").unwrap();
    }
    // Not stale: a kept result and another output's staging.
    let kept = tmp.path().join(format!("run.kept-{DEAD_PID}"));
    let other = tmp.path().join(format!(".other.tmp-{DEAD_PID}"));
    std::fs::create_dir(&kept).unwrap();
    std::fs::create_dir(&other).unwrap();

    grp(&["eval", "--model", s(&model), "--quiet"]).expect_code(0);
    for f in &stale_files {
        assert!(!f.exists(), "{} left", f.display());
    }
    let cfg = tmp.path().join("m.toml");
    grp(&[
        "train",
        "--config",
        s(&cfg),
        "--out",
        s(&tmp.path().join("run")),
        "--no-eval",
        "--quiet",
    ])
    .expect_code(0);
    assert!(!stale_dir.exists());
    assert!(kept.is_dir() && other.is_dir());
}
