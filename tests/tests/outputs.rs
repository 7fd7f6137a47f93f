//! Outputs are never replaced without `--force` (issue 14, defects 2 and 6), through the built
//! binary: an output that appears while a run is going (another run, the user) is left as it
//! is, the run ends with exit 4 and names where it kept its result; `--force` refuses what is
//! not a regular file or a directory; two outputs that are one file, and an input that is an
//! output, are refused before any work.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{grp, grp_bin, listing, s, small_model};

const USAGE: i32 = 2;
const OUTPUT: i32 = 4;

/// Waits (at most 60 s) until an entry of `dir` starts with `prefix`.
fn wait_for(dir: &Path, prefix: &str, child: &mut Child) {
    let started = Instant::now();
    while !listing(dir).iter().any(|n| n.starts_with(prefix)) {
        if let Some(st) = child.try_wait().unwrap() {
            panic!("grp ended with {st} before creating {prefix}*");
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no {prefix}* after 60 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Waits (at most 120 s) and returns exit code and stderr.
fn finish(child: Child) -> (Option<i32>, String) {
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    (out.status.code(), stderr)
}

fn spawn(dir: &Path, args: &[&str]) -> Child {
    Command::new(grp_bin())
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start grp")
}

/// The one entry of `dir` whose name starts with `prefix`.
fn kept(dir: &Path, prefix: &str) -> std::path::PathBuf {
    let found: Vec<_> = listing(dir)
        .into_iter()
        .filter(|n| n.starts_with(prefix) && !n.contains('/'))
        .collect();
    assert_eq!(found.len(), 1, "{prefix}*: {found:?}");
    dir.join(&found[0])
}

#[test]
fn a_result_directory_that_appears_during_train_is_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("long.toml");
    std::fs::write(
        &cfg,
        "[scenario]\ntrain_swings = 6\ntest_swings = 4\n[hip]\nepisodes = 1000000\n[knee]\nepisodes = 1000000\n",
    )
    .unwrap();
    let run = tmp.path().join("run");
    let mut child = spawn(
        tmp.path(),
        &["train", "--config", s(&cfg), "--out", "run", "--quiet"],
    );
    wait_for(tmp.path(), ".run.tmp-", &mut child);
    // The user (or another run) creates the output meanwhile.
    std::fs::create_dir(&run).unwrap();
    std::fs::write(run.join("mine.txt"), "the user's").unwrap();
    std::thread::sleep(Duration::from_millis(500));
    // Ctrl-C: the run keeps what it trained and commits it, which must not replace `run`.
    assert!(
        Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let (code, stderr) = finish(child);
    assert_eq!(code, Some(OUTPUT), "{stderr}");
    assert_eq!(listing(&run), ["mine.txt"]);
    assert_eq!(
        std::fs::read_to_string(run.join("mine.txt")).unwrap(),
        "the user's"
    );
    let kept = kept(tmp.path(), "run.kept-");
    assert!(kept.join("model.json").is_file(), "{:?}", listing(&kept));
    let name = kept.file_name().unwrap().to_str().unwrap();
    assert!(
        stderr.contains("appeared") && stderr.contains(name),
        "{stderr}"
    );
    // Nothing else is left: no staging directory.
    assert_eq!(
        listing(tmp.path())
            .iter()
            .filter(|n| !n.contains('/'))
            .count(),
        3
    );
}

#[test]
fn eval_files_that_appear_during_eval_are_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let model = small_model(tmp.path(), "m").join("model.json");
    let out = tmp.path().join("e");
    std::fs::create_dir(&out).unwrap();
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
    // The log is being written: the user drops an eval.json and an eval.mcap in.
    wait_for(&out, "eval.mcap.tmp-", &mut child);
    std::fs::write(out.join("eval.json"), "the user's json").unwrap();
    std::fs::write(out.join("eval.mcap"), "the user's mcap").unwrap();
    let (code, stderr) = finish(child);
    assert_eq!(code, Some(OUTPUT), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(out.join("eval.mcap")).unwrap(),
        "the user's mcap"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("eval.json")).unwrap(),
        "the user's json"
    );
    let kept = kept(&out, "eval.mcap.kept-");
    let name = kept.file_name().unwrap().to_str().unwrap();
    assert!(stderr.contains(&format!("e/{name}")), "{stderr}");
    grp(&["inspect", s(&kept)]).expect_code(0);
}

#[cfg(unix)]
#[test]
fn force_refuses_what_is_not_a_regular_file_or_a_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let sock = tmp.path().join("s.mcap");
    let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    let sim = |out: &str| {
        grp(&[
            "simulate",
            "--alpha-tgt-deg",
            "60",
            "--hip-velocity",
            "-1",
            "--knee-velocity",
            "-3",
            "--dt-s",
            "0.01",
            "--out",
            out,
            "--force",
        ])
    };
    sim(s(&sock))
        .expect_code(OUTPUT)
        .stderr_has(&[s(&sock), "is a socket", "even with --force"]);
    let file = tmp.path().join("f");
    std::fs::write(&file, "f").unwrap();
    let link = tmp.path().join("l.mcap");
    std::os::unix::fs::symlink(&file, &link).unwrap();
    sim(s(&link))
        .expect_code(OUTPUT)
        .stderr_has(&["symbolic link"]);
    grp(&["train", "--out", s(&file), "--force", "--episodes", "1"])
        .expect_code(OUTPUT)
        .stderr_has(&["a regular file, not a directory"]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "f");
    assert_eq!(listing(tmp.path()), ["f", "l.mcap", "s.mcap"]);
}

#[test]
fn outputs_that_are_one_file_and_inputs_that_are_outputs_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let sim = |extra: &[&str]| {
        let mut a = vec![
            "simulate",
            "--alpha-tgt-deg",
            "60",
            "--hip-velocity",
            "-1",
            "--knee-velocity",
            "-3",
            "--dt-s",
            "0.01",
        ];
        a.extend_from_slice(extra);
        common::grp_in(tmp.path(), &a)
    };
    sim(&["--out", "x.mcap", "--csv", "./x.mcap"])
        .expect_code(USAGE)
        .stderr_has(&["--out x.mcap and --csv ./x.mcap are the same file"]);
    std::fs::create_dir(tmp.path().join("d")).unwrap();
    sim(&["--out", "x.mcap", "--csv", "d/../x.mcap", "--force"])
        .expect_code(USAGE)
        .stderr_has(&["the same file"]);
    assert!(listing(tmp.path()) == ["d"], "{:?}", listing(tmp.path()));

    let dir = small_model(tmp.path(), "m");
    let model = dir.join("model.json");
    let before = std::fs::read(&model).unwrap();
    sim(&[
        "--controller",
        s(&model),
        "--out",
        "m/./model.json",
        "--force",
    ])
    .expect_code(USAGE)
    .stderr_has(&["the input would be overwritten"]);
    // A model named eval.json, evaluated into its own directory.
    let renamed = dir.join("eval.json");
    std::fs::rename(&model, &renamed).unwrap();
    grp(&["eval", "--model", s(&renamed), "--force", "--quiet"])
        .expect_code(USAGE)
        .stderr_has(&["--model", "the input would be overwritten"]);
    assert_eq!(std::fs::read(&renamed).unwrap(), before);
}
