//! `grp sweep` end to end: a 2 × 2 grid with `--episodes 20` on a small scenario, the same
//! rows for any `--threads`, a cell's model reproduced byte for byte by `grp train --config`,
//! bad keys refused with exit 3 before anything runs, and `--resume` after a Ctrl-C.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{grp_bin, grp_in, listing, s};
use serde_json::{Map, Value};

/// A small scenario: few swings, so that a cell takes about a second.
const BASE: &str = "[scenario]\ntrain_swings = 6\nvalidation_swings = 4\ntest_swings = 4\n";

fn base(dir: &Path) -> PathBuf {
    let p = dir.join("base.toml");
    std::fs::write(&p, BASE).unwrap();
    p
}

fn rows(dir: &Path) -> Vec<Map<String, Value>> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// A row without its one machine-dependent field.
fn without_time(mut r: Map<String, Value>) -> Map<String, Value> {
    r.remove("train_s");
    r
}

#[test]
fn a_2x2_sweep_writes_every_output_and_a_cell_is_reproduced_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = base(tmp.path());
    let args = |out: &str, threads: &str| {
        vec![
            "sweep".to_string(),
            "--set".into(),
            "knee.mu=3e-3,1e-2".into(),
            "--set".into(),
            "seed=1,2".into(),
            "--config".into(),
            s(&cfg).into(),
            "--episodes".into(),
            "20".into(),
            "--out".into(),
            out.into(),
            "--threads".into(),
            threads.into(),
            "--quiet".into(),
        ]
    };
    let a: Vec<String> = args("two", "2");
    let run = grp_in(
        tmp.path(),
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    run.expect_code(0);
    let dir = tmp.path().join("two");
    let got = rows(&dir);
    assert_eq!(got.len(), 4);
    let mut keys: Vec<&str> = got[0].keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "cell",
            "error",
            "fit",
            "model_hash",
            "overrides",
            "test",
            "train_s",
            "validation"
        ]
    );
    for (i, r) in got.iter().enumerate() {
        assert_eq!(r["cell"], format!("c00{i}"));
        assert_eq!(r["error"], Value::Null, "{r:?}");
        for set in ["validation", "test"] {
            let mut k: Vec<&str> = r[set]
                .as_object()
                .unwrap()
                .keys()
                .map(String::as_str)
                .collect();
            k.sort_unstable();
            assert_eq!(
                k,
                ["imitation_gap_deg", "max_deg", "mean_deg", "touchdowns"]
            );
        }
        let o = r["overrides"].as_object().unwrap();
        assert_eq!(o.len(), 2);
        assert_eq!(o["seed"], if i % 2 == 0 { 1 } else { 2 });
    }
    let files = listing(&dir);
    for f in [
        "base.toml",
        "grid.toml",
        "summary.md",
        "cells/c000/config.toml",
        "cells/c003/model.json",
        "strip_knee.mu.svg",
        "strip_knee.mu.png",
        "strip_seed.svg",
        "strip_seed.png",
    ] {
        assert!(files.iter().any(|x| x == f), "no {f} in {files:?}");
    }
    // The heat map of knee.mu × seed needs a validation error in each of its 4 squares.
    let heat = got.iter().all(|r| r["validation"]["mean_deg"].is_f64());
    for ext in ["svg", "png"] {
        let f = format!("score_heatmap.{ext}");
        assert_eq!(files.contains(&f), heat, "{f} in {files:?}");
    }
    assert!(!listing(tmp.path()).iter().any(|n| n.contains(".tmp-")));
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("**Best cell: c00"), "{summary}");
    assert!(
        summary.contains("4 of 4 cells finished (0 failed)"),
        "{summary}"
    );
    assert_eq!(summary.contains("No heat map"), !heat, "{summary}");

    // The same rows (apart from the time) with one thread.
    let a = args("one", "1");
    grp_in(
        tmp.path(),
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
    )
    .expect_code(0);
    let one: Vec<_> = rows(&tmp.path().join("one"))
        .into_iter()
        .map(without_time)
        .collect();
    let two: Vec<_> = got.into_iter().map(without_time).collect();
    assert_eq!(one, two);

    // grp train on a cell's config.toml gives its model.json, byte for byte.
    let cell = dir.join("cells/c002");
    grp_in(
        tmp.path(),
        &[
            "train",
            "--config",
            s(&cell.join("config.toml")),
            "--out",
            "again",
            "--no-eval",
            "--quiet",
        ],
    )
    .expect_code(0);
    let want = std::fs::read(cell.join("model.json")).unwrap();
    let again = std::fs::read(tmp.path().join("again/model.json")).unwrap();
    assert!(
        want == again,
        "grp train gave another model.json than the sweep's cell"
    );
}

#[test]
fn bad_keys_and_values_are_refused_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = base(tmp.path());
    std::fs::write(tmp.path().join("grid.toml"), "[knee]\nmuu = [1e-3]\n").unwrap();
    std::fs::write(tmp.path().join("scalar.toml"), "seed = 3\n").unwrap();
    for (extra, code, named) in [
        (vec!["--set", "knee.muu=1e-3,1e-2"], 3, "knee.muu"),
        (vec!["--set", "knee.mu=fast"], 3, "knee.mu"),
        (vec!["--set", "knee.layers=0,3"], 3, "knee.layers"),
        (vec!["--set", "seed=1", "--set", "seed=2"], 3, "seed"),
        (vec!["--grid", "grid.toml"], 3, "knee.muu"),
        (vec!["--grid", "scalar.toml"], 3, "seed"),
        (vec!["--grid", "missing.toml"], 3, "missing.toml"),
        (vec!["--set", "knee.mu"], 2, "KEY=V1,V2"),
        (vec![], 2, "--set"),
    ] {
        let mut args = vec!["sweep", "--config", s(&cfg), "--out", "out", "--quiet"];
        args.extend(&extra);
        let run = grp_in(tmp.path(), &args);
        run.expect_code(code).stderr_has(&["error:", named]);
        assert_eq!(run.stderr.lines().count(), 1, "{extra:?}: {}", run.stderr);
        assert!(!tmp.path().join("out").exists(), "{extra:?} left an output");
    }
}

#[test]
fn an_interrupted_sweep_is_resumed_and_keeps_its_finished_cells() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = base(tmp.path());
    let args = [
        "sweep",
        "--set",
        "seed=1,2,3",
        "--config",
        s(&cfg),
        "--episodes",
        "20",
        "--out",
        "sw",
        "--threads",
        "1",
        "--quiet",
    ];
    let mut child = Command::new(grp_bin())
        .args(args)
        .current_dir(tmp.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Ctrl-C once the first cell's line is in the staged results.
    let started = Instant::now();
    loop {
        let staged = listing(tmp.path())
            .into_iter()
            .find(|n| n.starts_with(".sw.tmp-") && n.ends_with("results.jsonl"));
        if let Some(f) = staged
            && std::fs::read_to_string(tmp.path().join(f)).is_ok_and(|t| !t.is_empty())
        {
            break;
        }
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended early");
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no cell after 120 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("--resume"), "{stderr}");
    let dir = tmp.path().join("sw");
    let kept = std::fs::read_to_string(dir.join("results.jsonl")).unwrap();
    let k = kept.lines().count();
    assert!((1..3).contains(&k), "{k} cells kept:\n{kept}");
    for r in rows(&dir) {
        let id = r["cell"].as_str().unwrap();
        assert!(dir.join("cells").join(id).join("model.json").is_file());
    }
    assert!(
        std::fs::read_to_string(dir.join("summary.md"))
            .unwrap()
            .contains(&format!("{k} of 3 cells finished"))
    );

    // A resume with another grid is refused and leaves the directory alone.
    let mut other = args;
    other[2] = "seed=1,2";
    let mut other = other.to_vec();
    other.push("--resume");
    grp_in(tmp.path(), &other)
        .expect_code(2)
        .stderr_has(&["--resume", "another grid"]);

    let mut resume = args.to_vec();
    resume.push("--resume");
    let run = grp_in(tmp.path(), &resume);
    run.expect_code(0).stderr_has(&[&format!(
        "{k} of 3 cells already finished, {} to run",
        3 - k
    )]);
    let all = std::fs::read_to_string(dir.join("results.jsonl")).unwrap();
    assert_eq!(all.lines().count(), 3);
    // The finished cells' lines are kept as they were.
    for line in kept.lines() {
        assert!(all.lines().any(|l| l == line), "line lost: {line}");
    }
    let ids: Vec<String> = rows(&dir)
        .iter()
        .map(|r| r["cell"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(ids, ["c000", "c001", "c002"]);
    assert!(!listing(tmp.path()).iter().any(|n| n.contains(".tmp-")));
}

/// Every file under `dir` with its bytes (for "left exactly as it was").
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    listing(dir)
        .into_iter()
        .filter(|f| dir.join(f).is_file())
        .map(|f| {
            let b = std::fs::read(dir.join(&f)).unwrap();
            (f, b)
        })
        .collect()
}

/// The staging directory of `out` in `parent` (`.NAME.tmp-PID`), if any.
fn staging_of(parent: &Path, name: &str) -> Option<PathBuf> {
    std::fs::read_dir(parent)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(&format!(".{name}.tmp-"))
        })
}

fn lines_in(p: &Path) -> usize {
    std::fs::read_to_string(p).map_or(0, |t| t.lines().count())
}

/// Starts `grp ARGS` in `cwd` and SIGKILLs it once `ready()` holds (checked every 20 ms).
fn kill_9_when(cwd: &Path, args: &[&str], ready: impl Fn() -> bool) {
    let mut child = Command::new(grp_bin())
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !ready() {
        if let Some(st) = child.try_wait().unwrap() {
            panic!("grp ended ({st}) before it could be killed");
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "not ready after 120 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-KILL", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let st = child.wait().unwrap();
    assert_eq!(st.code(), None, "grp was not killed by the signal");
}

fn sweep_args<'a>(cfg: &'a Path, seeds: &'a str, resume: bool) -> Vec<&'a str> {
    let mut a = vec![
        "sweep",
        "--set",
        seeds,
        "--config",
        s(cfg),
        "--episodes",
        "20",
        "--out",
        "sw",
        "--threads",
        "1",
        "--quiet",
    ];
    if resume {
        a.push("--resume");
    }
    a
}

#[test]
fn a_killed_resume_leaves_the_old_directory_as_it_was_and_is_resumed_itself() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = base(tmp.path());
    let dir = tmp.path().join("sw");
    grp_in(tmp.path(), &sweep_args(&cfg, "seed=1,2,3,4", false)).expect_code(0);
    // Two cells to run again: c001 has no line (it was running when a sweep was stopped),
    // c003's model.json is damaged (a disk error, an edit), which is not a finished cell.
    let text = std::fs::read_to_string(dir.join("results.jsonl")).unwrap();
    let without: String = text
        .lines()
        .filter(|l| !l.contains("\"cell\":\"c001\""))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("results.jsonl"), without).unwrap();
    std::fs::write(dir.join("cells/c003/model.json"), "{\"trunc").unwrap();
    let before = contents(&dir);
    // A second name of the old results file: whatever the resume does, its bytes must stay.
    let witness = tmp.path().join("witness.jsonl");
    std::fs::hard_link(dir.join("results.jsonl"), &witness).unwrap();
    let witnessed = std::fs::read(&witness).unwrap();

    // Killed (SIGKILL) once the resume has finished c001, the first cell it runs.
    let parent = tmp.path().to_path_buf();
    kill_9_when(tmp.path(), &sweep_args(&cfg, "seed=1,2,3,4", true), || {
        staging_of(&parent, "sw").is_some_and(|st| {
            std::fs::read_to_string(st.join("results.jsonl"))
                .is_ok_and(|t| t.contains("\"cell\":\"c001\""))
        })
    });
    assert_eq!(
        contents(&dir),
        before,
        "the killed resume changed the old directory"
    );
    assert_eq!(std::fs::read(&witness).unwrap(), witnessed);

    // The next resume continues what the killed one had done (3 finished: 2 + its 1).
    let run = grp_in(tmp.path(), &sweep_args(&cfg, "seed=1,2,3,4", true));
    run.expect_code(0)
        .stderr_has(&["3 of 4 cells already finished, 1 to run"]);
    assert_eq!(rows(&dir).len(), 4);
    for r in rows(&dir) {
        assert_eq!(r["error"], Value::Null, "{r:?}");
    }
    let model = std::fs::read_to_string(dir.join("cells/c003/model.json")).unwrap();
    assert!(model.len() > 100, "c003 was not run again: {model}");
    assert_eq!(std::fs::read(&witness).unwrap(), witnessed);
    assert!(!listing(tmp.path()).iter().any(|n| n.contains(".tmp-")));
}

#[test]
fn a_killed_sweep_keeps_its_finished_cells_for_resume_under_a_lock() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = base(tmp.path());
    let parent = tmp.path().to_path_buf();
    kill_9_when(tmp.path(), &sweep_args(&cfg, "seed=1,2,3", false), || {
        staging_of(&parent, "sw").is_some_and(|st| lines_in(&st.join("results.jsonl")) >= 1)
    });
    let staged = staging_of(tmp.path(), "sw").expect("the killed sweep's staging");
    let kept = contents(&staged);
    // A new run without --resume does not throw the finished cells away.
    grp_in(tmp.path(), &sweep_args(&cfg, "seed=1,2,3", false))
        .expect_code(4)
        .stderr_has(&["finished cell", "--resume", "--force"]);
    assert_eq!(contents(&staged), kept);

    // A resume takes it over; a second resume meanwhile is refused by the lock.
    let mut first = Command::new(grp_bin())
        .args(sweep_args(&cfg, "seed=1,2,3", true))
        .current_dir(tmp.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mine = format!(".sw.tmp-{}", first.id());
    let started = Instant::now();
    while !tmp.path().join(&mine).is_dir() {
        assert!(
            first.try_wait().unwrap().is_none(),
            "the resume ended early"
        );
        assert!(started.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(10));
    }
    let second = grp_in(tmp.path(), &sweep_args(&cfg, "seed=1,2,3", true));
    let out = first.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("of 3 cells already finished"), "{stderr}");
    second
        .expect_code(4)
        .stderr_has(&["another grp sweep", "wait"]);
    let dir = tmp.path().join("sw");
    assert_eq!(rows(&dir).len(), 3);
    assert!(!listing(tmp.path()).iter().any(|n| n.contains(".tmp-")));
}

#[test]
fn seeds_past_2_63_train_sweep_and_reproduce() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("small.toml");
    std::fs::write(&cfg, common::SMALL_CONFIG).unwrap();
    let big = "9223372036854775808";
    // grp train writes a config.toml with the seed (as a string) that it reads back.
    grp_in(
        tmp.path(),
        &[
            "train",
            "--config",
            s(&cfg),
            "--seed",
            big,
            "--out",
            "a",
            "--no-eval",
            "--quiet",
        ],
    )
    .expect_code(0);
    let written = std::fs::read_to_string(tmp.path().join("a/config.toml")).unwrap();
    assert!(written.contains(&format!("seed = \"{big}\"")), "{written}");
    grp_in(
        tmp.path(),
        &[
            "train",
            "--config",
            "a/config.toml",
            "--out",
            "b",
            "--no-eval",
            "--quiet",
        ],
    )
    .expect_code(0);
    assert!(
        std::fs::read(tmp.path().join("a/model.json")).unwrap()
            == std::fs::read(tmp.path().join("b/model.json")).unwrap(),
        "the run was not reproduced from its config.toml"
    );
    // grp sweep with such a base seed (it panicked with exit 101), and as swept values.
    grp_in(
        tmp.path(),
        &[
            "sweep",
            "--config",
            s(&cfg),
            "--seed",
            big,
            "--set",
            "knee.mu=1e-3",
            "--out",
            "s1",
            "--quiet",
        ],
    )
    .expect_code(0);
    let max = u64::MAX.to_string();
    let set = format!("seed={big},{max}");
    grp_in(
        tmp.path(),
        &[
            "sweep",
            "--config",
            s(&cfg),
            "--set",
            &set,
            "--out",
            "s2",
            "--quiet",
        ],
    )
    .expect_code(0);
    let rows = rows(&tmp.path().join("s2"));
    assert_eq!(rows.len(), 2);
    let c1 = std::fs::read_to_string(tmp.path().join("s2/cells/c001/config.toml")).unwrap();
    assert!(c1.contains(&format!("seed = \"{max}\"")), "{c1}");
}
