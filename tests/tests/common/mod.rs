//! Shared helpers of the end-to-end tests: find (or build) the `grp` binary, run it, check its
//! MCAP files with the independent Python checker, and list what a failed run left behind.
//!
//! # Which binary
//!
//! `GRP_BIN`, when set, is used as is. Otherwise the binary is `grp` in the same target profile
//! directory as this test executable (`<target>/<profile>/deps/<test>` → `<target>/<profile>/grp`),
//! which is where `cargo build --bins` (run by `scripts/test` before the tests) puts it, for any
//! `CARGO_TARGET_DIR`. If that file is missing or older than any source it is built from (the
//! sources and manifests of `grp-cli`, `grp-jobs`, `grp-fit`, `grp-core`, `swingleg-sim`, the root
//! manifest and the lock file), the helper runs `cargo build --bin grp` for the same profile and target
//! directory first, so a bare `cargo nextest run --workspace` or `cargo test` never runs a
//! stale binary. (Neither cargo nor nextest holds the build lock while tests run.)

#![allow(dead_code)] // each test file uses a different subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::SystemTime;

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

fn newest_mtime(path: &Path, newest: &mut SystemTime) {
    let Ok(meta) = std::fs::metadata(path) else {
        return;
    };
    if meta.is_dir() {
        if let Ok(entries) = std::fs::read_dir(path) {
            for e in entries.flatten() {
                newest_mtime(&e.path(), newest);
            }
        }
    } else if let Ok(m) = meta.modified()
        && m > *newest
    {
        *newest = m;
    }
}

fn sources_mtime() -> SystemTime {
    let root = root();
    let mut newest = SystemTime::UNIX_EPOCH;
    for p in ["Cargo.toml", "Cargo.lock"] {
        newest_mtime(&root.join(p), &mut newest);
    }
    for krate in ["grp-cli", "grp-jobs", "grp-fit", "grp-core", "swingleg-sim"] {
        for p in ["src", "schemas", "Cargo.toml"] {
            newest_mtime(&root.join("crates").join(krate).join(p), &mut newest);
        }
    }
    newest
}

/// The `grp` binary (see the module docs).
pub fn grp_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(p) = std::env::var_os("GRP_BIN") {
            return PathBuf::from(p);
        }
        let exe = std::env::current_exe().expect("test executable path");
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("test executable in <target>/<profile>/deps")
            .to_path_buf();
        let bin = profile_dir.join(format!("grp{}", std::env::consts::EXE_SUFFIX));
        let fresh = std::fs::metadata(&bin)
            .and_then(|m| m.modified())
            .is_ok_and(|m| m >= sources_mtime());
        if !fresh {
            let target_dir = profile_dir.parent().expect("profile dir has a parent");
            let profile = match profile_dir.file_name().and_then(|n| n.to_str()) {
                Some("debug") => "dev".to_string(),
                Some(other) => other.to_string(),
                None => "dev".to_string(),
            };
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            eprintln!(
                "building {} (missing or older than its sources)",
                bin.display()
            );
            let status = Command::new(cargo)
                .args(["build", "--bin", "grp", "--profile", &profile])
                .env("CARGO_TARGET_DIR", target_dir)
                .current_dir(root())
                .status()
                .expect("run cargo build");
            assert!(status.success(), "cargo build --bin grp failed");
        }
        assert!(bin.is_file(), "no grp binary at {}", bin.display());
        bin
    })
}

/// What a finished `grp` run gave.
#[derive(Debug)]
pub struct Run {
    /// Exit code (None when killed by a signal).
    pub code: Option<i32>,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl Run {
    fn of(out: Output) -> Run {
        Run {
            code: out.status.code(),
            stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        }
    }

    /// Panics with the whole run unless it exited with `code`.
    #[track_caller]
    pub fn expect_code(&self, code: i32) -> &Run {
        assert_eq!(
            self.code,
            Some(code),
            "expected exit code {code}\n--- stdout\n{}\n--- stderr\n{}",
            self.stdout,
            self.stderr
        );
        assert!(
            !self.stderr.contains("panicked"),
            "grp panicked:\n{}",
            self.stderr
        );
        self
    }

    /// Panics unless stderr contains every one of `parts`.
    #[track_caller]
    pub fn stderr_has(&self, parts: &[&str]) -> &Run {
        for p in parts {
            assert!(
                self.stderr.contains(p),
                "stderr does not mention {p:?}:\n{}",
                self.stderr
            );
        }
        self
    }
}

/// Runs `grp ARGS` in `cwd` (progress bars are off anyway: stderr is a pipe).
pub fn grp_in(cwd: &Path, args: &[&str]) -> Run {
    let out = Command::new(grp_bin())
        .args(args)
        .current_dir(cwd)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("run grp");
    Run::of(out)
}

/// Runs `grp ARGS` in the workspace root.
pub fn grp(args: &[&str]) -> Run {
    grp_in(&root(), args)
}

/// A path as a `&str` argument.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

/// Every entry under `dir` (recursively), sorted, relative to `dir`.
pub fn listing(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<String>) {
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let p = e.path();
                out.push(
                    p.strip_prefix(base)
                        .unwrap_or(&p)
                        .to_string_lossy()
                        .into_owned(),
                );
                if p.is_dir() {
                    walk(base, &p, out);
                }
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// A small run configuration (few swings, few episodes) for tests that need a model quickly.
pub const SMALL_CONFIG: &str = "\
seed = 5

[scenario]
train_swings = 6
test_swings = 4

[hip]
layers = 2
episodes = 3

[knee]
layers = 2
episodes = 3
";

/// Trains the small configuration into `dir/name` (no evaluation) and returns the directory.
pub fn small_model(dir: &Path, name: &str) -> PathBuf {
    let cfg = dir.join(format!("{name}.toml"));
    std::fs::write(&cfg, SMALL_CONFIG).unwrap();
    let out = dir.join(name);
    grp(&[
        "train",
        "--config",
        s(&cfg),
        "--out",
        s(&out),
        "--no-eval",
        "--quiet",
    ])
    .expect_code(0);
    out
}

/// The Python interpreter of the independent MCAP checker: `GRP_TEST_PYTHON` (set by
/// `scripts/test` to the test venv's, which must then work), else the first of the workspace
/// `.venv`'s python and `python3` that can import `mcap` and `jsonschema`; None when there is none.
pub fn checker_python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("GRP_TEST_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let candidates = [root().join(".venv/bin/python"), PathBuf::from("python3")];
    candidates.into_iter().find(|py| {
        Command::new(py)
            .args(["-c", "import mcap, jsonschema"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

/// Checks MCAP files with `tests/python/mcap_check.py` (CRCs, summary, indexes, every message
/// against its channel's schema). Skips, saying so, only when `GRP_TEST_PYTHON` is unset and no
/// Python with `mcap` and `jsonschema` is found.
#[track_caller]
pub fn check_mcap_with_python(files: &[&Path]) {
    let Some(py) = checker_python() else {
        eprintln!(
            "SKIPPED the independent MCAP check of {files:?}: GRP_TEST_PYTHON is unset and no \
             python with `mcap` and `jsonschema` was found (pip install -r tests/python/requirements.txt)"
        );
        return;
    };
    let out = Command::new(&py)
        .arg(root().join("tests/python/mcap_check.py"))
        .args(files)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", py.display()));
    assert!(
        out.status.success(),
        "mcap_check.py rejected {files:?}:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
