//! The repository stands alone: no tracked file refers to a path outside it or to a document
//! that is not in it, and every reference to a section of `docs/spec.md` names an anchor that
//! exists there.
//!
//! The files are the ones `git ls-files` lists (without git, e.g. in an unpacked archive, the
//! files under the root minus build outputs and what `.gitignore` leaves out). The forbidden
//! strings are assembled at run time, so that this file does not contain them itself.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// Directories never walked when git is not available (build outputs, caches, run outputs).
const SKIP_DIRS: [&str; 8] = [
    ".git",
    "target",
    ".venv",
    "__pycache__",
    "node_modules",
    "corpus",
    "artifacts",
    "runs",
];

fn walk(dir: &Path, base: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if path.is_dir() {
            if !SKIP_DIRS.contains(&name.as_str()) && !name.starts_with("target-") {
                walk(&path, base, out);
            }
        } else if let Ok(rel) = path.strip_prefix(base) {
            out.push(rel.to_path_buf());
        }
    }
}

/// The repository's files, relative to the root.
fn tracked_files(root: &Path) -> Vec<PathBuf> {
    let git = Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output();
    match git {
        Ok(o) if o.status.success() && !o.stdout.is_empty() => o
            .stdout
            .split(|&b| b == 0)
            .filter(|p| !p.is_empty())
            .map(|p| PathBuf::from(String::from_utf8_lossy(p).into_owned()))
            .filter(|p| root.join(p).is_file())
            .collect(),
        _ => {
            eprintln!("git ls-files unavailable: checking every file under {root:?}");
            let mut out = Vec::new();
            walk(root, root, &mut out);
            out
        }
    }
}

/// The text of a file, or `None` for a binary one (it holds a NUL byte).
fn text_of(path: &Path) -> Option<String> {
    let bytes = std::fs::read(path).ok()?;
    if bytes.contains(&0) {
        return None;
    }
    Some(String::from_utf8_lossy(&bytes).into_owned())
}

/// The strings no file may contain, with what to write instead.
fn forbidden() -> Vec<(String, &'static str)> {
    vec![
        (
            ["..", "/shared"].concat(),
            "a path outside the repository; refer to a file in it",
        ),
        (
            ["/wo", "rk/"].concat(),
            "an absolute path of the machine the project was written on",
        ),
        (
            ["ECOSYSTEM", ".md"].concat(),
            "a document that is not in the repository; say what it says, or drop it",
        ),
        (
            ["FINDINGS", ".md"].concat(),
            "a document that is not in the repository; say what it says, or drop it",
        ),
    ]
}

/// The team-internal specification's name, as a whole upper-case word.
fn internal_spec_name() -> String {
    ["SP", "EC"].concat()
}

/// Byte offsets where `word` occurs as a whole word (no letter, digit or `_` on either side).
fn whole_word(text: &str, word: &str) -> Vec<usize> {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    text.match_indices(word)
        .filter(|&(i, _)| {
            let before = text[..i].chars().next_back();
            let after = text[i + word.len()..].chars().next();
            !before.is_some_and(is_word) && !after.is_some_and(is_word)
        })
        .map(|(i, _)| i)
        .collect()
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset].matches('\n').count() + 1
}

/// GitHub's anchor for a Markdown heading: lower case, spaces to `-`, other punctuation dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// The anchors of a Markdown document's headings (outside code fences), in order.
fn anchors(markdown: &str) -> Vec<String> {
    let mut fenced = false;
    let mut out = Vec::new();
    for line in markdown.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            let title = line.trim_start_matches('#');
            if title.starts_with(' ') {
                out.push(slug(title));
            }
        }
    }
    out
}

/// The anchors that follow `marker` in `text` (`spec.md#plant` → `plant`), with byte offsets.
/// A marker followed by no anchor name (`spec.md#<anchor>` in a note on the convention) is not a
/// reference.
fn anchor_refs<'a>(text: &'a str, marker: &str) -> Vec<(usize, &'a str)> {
    text.match_indices(marker)
        .map(|(i, _)| {
            let start = i + marker.len();
            let len = text[start..]
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '_'))
                .unwrap_or(text.len() - start);
            (i, &text[start..start + len])
        })
        .filter(|(_, anchor)| !anchor.is_empty())
        .collect()
}

#[test]
fn the_checks_find_what_they_look_for() {
    let name = internal_spec_name();
    let text = format!("the {name}'s list\nSPECIAL\n{name}IFIED and {name}_X\n({name} §1)");
    let hits: Vec<usize> = whole_word(&text, &name)
        .into_iter()
        .map(|o| line_of(&text, o))
        .collect();
    assert_eq!(hits, [1, 4]);
    assert_eq!(
        slug("Active layers and switches"),
        "active-layers-and-switches"
    );
    assert_eq!(
        slug(" Departures from the paper"),
        "departures-from-the-paper"
    );
    assert_eq!(
        slug("Scenario, touchdown (rule)"),
        "scenario-touchdown-rule"
    );
    let md = "# Title\n\n## Plant\n```text\n## not a heading\n```\n### Landing error\n#tag\n";
    assert_eq!(anchors(md), ["title", "plant", "landing-error"]);
    let refs = anchor_refs(
        "see `docs/spec.md#plant`, [x](spec.md#claims), spec.md#<anchor>.",
        "spec.md#",
    );
    let names: Vec<&str> = refs.iter().map(|r| r.1).collect();
    assert_eq!(names, ["plant", "claims"]);
    assert!(forbidden().iter().all(|(s, _)| !s.is_empty()));
}

#[test]
fn no_file_refers_outside_the_repository() {
    let root = root();
    let files = tracked_files(&root);
    assert!(
        files.iter().any(|f| f == Path::new("docs/spec.md")),
        "docs/spec.md is not among the {} files listed",
        files.len()
    );
    let name = internal_spec_name();
    let mut problems = Vec::new();
    for file in &files {
        let Some(text) = text_of(&root.join(file)) else {
            continue;
        };
        for (pattern, why) in forbidden() {
            for (i, _) in text.match_indices(pattern.as_str()) {
                problems.push(format!(
                    "{}:{}: `{pattern}`: {why}",
                    file.display(),
                    line_of(&text, i)
                ));
            }
        }
        for i in whole_word(&text, &name) {
            problems.push(format!(
                "{}:{}: `{name}` names a document that is not in the repository: cite the \
                 section of docs/spec.md instead (docs/spec.md#<anchor>)",
                file.display(),
                line_of(&text, i)
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "{} reference(s) outside the repository:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn every_spec_anchor_exists() {
    let root = root();
    let spec = std::fs::read_to_string(root.join("docs/spec.md")).expect("docs/spec.md exists");
    let list = anchors(&spec);
    let known: BTreeSet<&str> = list.iter().map(String::as_str).collect();
    assert_eq!(
        known.len(),
        list.len(),
        "docs/spec.md has two headings with the same anchor: {list:?}"
    );
    let mut problems = Vec::new();
    let mut seen = 0;
    for file in tracked_files(&root) {
        let Some(text) = text_of(&root.join(&file)) else {
            continue;
        };
        let mut refs = anchor_refs(&text, "spec.md#");
        if file == Path::new("docs/spec.md") {
            // Links within the file, and the anchors its convention note lists.
            refs.extend(anchor_refs(&text, "](#"));
            refs.extend(anchor_refs(&text, "`#"));
        }
        for (i, anchor) in refs {
            seen += 1;
            if !known.contains(anchor) {
                problems.push(format!(
                    "{}:{}: `#{anchor}` is not a heading of docs/spec.md",
                    file.display(),
                    line_of(&text, i)
                ));
            }
        }
    }
    assert!(seen > 0, "no reference to a section of docs/spec.md found");
    assert!(
        problems.is_empty(),
        "{} reference(s) to missing sections (anchors: {}):\n{}",
        problems.len(),
        list.join(", "),
        problems.join("\n")
    );
}
