//! The layering of the workspace: the libraries under the `grp` binary and the `grp_model` wheel
//! depend on no command-line crate (README, "Layout"), and no source file in `crates/*/src` is
//! longer than [`MAX_SOURCE_LINES`].
//!
//! `cargo tree` is run offline on the workspace's own lock file: it reads the manifests and
//! `Cargo.lock`, downloads nothing and builds nothing.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// Crates only the binary may link: argument parsing, progress bars, signal handling, and the
/// binary itself.
const CLI_ONLY: [&str; 6] = [
    "clap",
    "clap_complete",
    "clap_mangen",
    "indicatif",
    "ctrlc",
    "grp-cli",
];

/// The names of the packages `package` depends on through normal (not dev or build) edges,
/// itself included.
fn normal_dependencies(package: &str) -> Vec<String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(root())
        .args([
            "tree",
            "--offline",
            "--locked",
            "-e",
            "normal",
            "--prefix",
            "none",
        ])
        .args(["--format", "{p}", "-p", package])
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree -p {package} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .expect("UTF-8")
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_owned)
        .collect()
}

fn assert_no_cli_crates(package: &str) {
    let deps = normal_dependencies(package);
    assert!(
        deps.iter().any(|d| d == package),
        "cargo tree did not list {package} itself: {deps:?}"
    );
    let cli: Vec<&String> = deps
        .iter()
        .filter(|d| CLI_ONLY.contains(&d.as_str()))
        .collect();
    assert!(
        cli.is_empty(),
        "{package} depends on the command-line crates {cli:?}; they belong in grp-cli only"
    );
}

#[test]
fn the_wheel_links_no_command_line_crate() {
    assert_no_cli_crates("grp-model-py");
}

#[test]
fn the_libraries_link_no_command_line_crate() {
    for package in ["swingleg-sim", "grp-core", "grp-fit", "grp-jobs"] {
        assert_no_cli_crates(package);
    }
}

/// The demonstration-file readers (grp-fit's `files` feature), which only the binary turns on.
const FILE_READERS: [&str; 5] = ["csv", "parquet", "arrow-array", "npyz", "zip"];

#[test]
fn the_wheel_and_the_libraries_link_no_demonstration_file_reader() {
    for package in ["grp-model-py", "grp-fit", "grp-jobs"] {
        let deps = normal_dependencies(package);
        let readers: Vec<&String> = deps
            .iter()
            .filter(|d| FILE_READERS.contains(&d.as_str()))
            .collect();
        assert!(
            readers.is_empty(),
            "{package} links the file readers {readers:?}; only grp-cli turns on grp-fit/files"
        );
    }
    let deps = normal_dependencies("grp-cli");
    for name in FILE_READERS {
        assert!(deps.iter().any(|d| d == name), "grp-cli lacks {name}");
    }
}

#[test]
fn the_binary_is_where_the_command_line_crates_are() {
    // The check above can only fail if the names it looks for are the ones cargo prints.
    let deps = normal_dependencies("grp-cli");
    for name in ["clap", "indicatif", "ctrlc", "grp-jobs"] {
        assert!(
            deps.iter().any(|d| d == name),
            "grp-cli lacks {name}: {deps:?}"
        );
    }
}

/// Longest source file a reader is asked to hold in mind (lines), in `crates/*/src` and the
/// bindings' `py/src`.
const MAX_SOURCE_LINES: usize = 700;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir)
        .expect("readable source directory")
        .flatten()
    {
        let path = e.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|x| x == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn no_source_file_is_longer_than_a_reader_can_hold() {
    let root = root();
    let mut files = Vec::new();
    for krate in std::fs::read_dir(root.join("crates"))
        .expect("crates/")
        .flatten()
    {
        let src = krate.path().join("src");
        if src.is_dir() {
            rust_files(&src, &mut files);
        }
    }
    rust_files(&root.join("py/src"), &mut files);
    assert!(files.len() > 20, "too few sources found: {files:?}");
    let mut long = Vec::new();
    for f in &files {
        let rel = f
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let n = std::fs::read_to_string(f)
            .expect("UTF-8 source")
            .lines()
            .count();
        if n > MAX_SOURCE_LINES {
            long.push(format!("{rel}: {n} lines"));
        }
    }
    assert!(
        long.is_empty(),
        "source files over {MAX_SOURCE_LINES} lines (split them into modules): {long:?}"
    );
}
