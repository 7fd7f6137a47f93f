//! `grp reproduce` end to end on a reduced budget: it must write `results.json`, `report.md`,
//! the models and every figure as SVG and PNG, and the report must show exactly the numbers of
//! `results.json` — every number in a table cell of the report is some numeric value of the
//! JSON formatted as the report formats numbers, and the key cells (each configuration's
//! torque-fit RMSE, the closed-loop landing errors, the verdicts) are the corresponding JSON
//! values. No expected number is typed here: all come from the run's own JSON. The results
//! must not depend on the thread count, and an existing output is refused without `--force`.

use std::collections::HashSet;
use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

const CONFIGS: [&str; 6] = ["hip-1", "hip-3", "knee-1", "knee-3", "knee-5", "knee-7"];
const FIGURES: [&str; 5] = [
    "fig4_hip",
    "fig5_knee",
    "fig6_weights",
    "modularity",
    "landing_error",
];

fn grp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grp"))
        .args(args)
        .output()
        .expect("the grp binary runs")
}

fn run_ok(args: &[&str]) -> Output {
    let out = grp(args);
    assert!(
        out.status.success(),
        "grp {args:?} failed with {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Every way the report formats a number: integers as they are, floats with 0 to 3 decimals
/// and in `{:.3e}` notation.
fn formatted_numbers(v: &Value, out: &mut HashSet<String>) {
    match v {
        Value::Number(n) => {
            if let Some(i) = n.as_u64() {
                out.insert(i.to_string());
            } else if let Some(i) = n.as_i64() {
                out.insert(i.to_string());
            }
            if let Some(f) = n.as_f64() {
                for s in [
                    format!("{f:.0}"),
                    format!("{f:.1}"),
                    format!("{f:.2}"),
                    format!("{f:.3}"),
                    format!("{f:.3e}"),
                ] {
                    out.insert(s);
                }
            }
        }
        Value::Array(a) => a.iter().for_each(|x| formatted_numbers(x, out)),
        Value::Object(o) => o.values().for_each(|x| formatted_numbers(x, out)),
        _ => {}
    }
}

/// The numbers written in a piece of text: digits not glued to a word (so `C4` and `π^k` names
/// are not numbers but `hip-1`'s 1 is), with a sign after a space, decimals and an exponent.
fn numbers_in(text: &str) -> Vec<String> {
    let c: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        if !c[i].is_ascii_digit() {
            i += 1;
            continue;
        }
        let glued = i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_' || c[i - 1] == '.');
        let signed = i > 0
            && (c[i - 1] == '-' || c[i - 1] == '−')
            && (i == 1 || c[i - 2].is_whitespace() || c[i - 2] == '(');
        let mut j = i;
        while j < c.len() && c[j].is_ascii_digit() {
            j += 1;
        }
        if j + 1 < c.len() && c[j] == '.' && c[j + 1].is_ascii_digit() {
            j += 1;
            while j < c.len() && c[j].is_ascii_digit() {
                j += 1;
            }
        }
        if j + 1 < c.len() && c[j] == 'e' {
            let k = if c[j + 1] == '-' { j + 2 } else { j + 1 };
            if k < c.len() && c[k].is_ascii_digit() {
                j = k;
                while j < c.len() && c[j].is_ascii_digit() {
                    j += 1;
                }
            }
        }
        if !glued {
            let s: String = c[i..j].iter().collect();
            out.push(if signed { format!("-{s}") } else { s });
        }
        i = j;
    }
    out
}

/// A markdown table: header cells and rows of cells.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn column(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name:?} in {:?}", self.header))
    }

    fn row(&self, first: &str) -> &[String] {
        self.rows
            .iter()
            .find(|r| r[0] == first)
            .unwrap_or_else(|| panic!("no row {first:?}"))
    }
}

fn split_row(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    let mut cells = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(ch) = chars.next() {
        match ch {
            '\\' if chars.peek() == Some(&'|') => {
                cells.last_mut().unwrap().push('|');
                chars.next();
            }
            '|' => cells.push(String::new()),
            _ => cells.last_mut().unwrap().push(ch),
        }
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

fn tables(md: &str) -> Vec<Table> {
    let mut out = Vec::new();
    let mut lines = md.lines().peekable();
    while let Some(line) = lines.next() {
        if !line.starts_with('|') {
            continue;
        }
        let header = split_row(line);
        let sep = lines.next().expect("a separator row");
        assert!(sep.starts_with("| ---"), "not a separator: {sep}");
        let mut rows = Vec::new();
        while let Some(l) = lines.peek().filter(|l| l.starts_with('|')) {
            let r = split_row(l);
            assert_eq!(r.len(), header.len(), "row {l:?} has the wrong cell count");
            rows.push(r);
            lines.next();
        }
        out.push(Table { header, rows });
    }
    out
}

fn three_decimals(v: &Value) -> String {
    format!("{:.3}", v.as_f64().unwrap())
}

fn two_decimals(v: &Value) -> String {
    v.as_f64()
        .map_or_else(|| "—".to_string(), |f| format!("{f:.2}"))
}

fn check_figure(dir: &Path, stem: &str) {
    let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg")))
        .unwrap_or_else(|e| panic!("{stem}.svg: {e}"));
    assert!(svg.contains("<svg"), "{stem}.svg is not an SVG");
    let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{stem}.png is not a PNG"
    );
}

/// The claims get the ids C1–C17, in order, whatever trained or was evaluated: the run's own
/// results, then the same results with parts missing (no extra test swings, no recipes, a
/// failed configuration, every configuration failed), the claims computed again.
fn claim_ids_do_not_depend_on_what_ran(dir: &Path) {
    use grp_jobs::reproduce::{Claim, Results, Verdict, claims};
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let full = Results::from_json(&text).unwrap();
    let want: Vec<String> = (1..=17).map(|i| format!("C{i}")).collect();
    let ids = |cs: &[Claim]| cs.iter().map(|c| c.id.clone()).collect::<Vec<_>>();
    assert_eq!(ids(&full.claims), want);
    assert_eq!(claims(&full), full.claims);
    let mut no_extra = full.clone();
    no_extra.closed_loop.as_mut().unwrap().extra = None;
    let mut no_recipes = full.clone();
    no_recipes.recipes.clear();
    let mut knee5_failed = full.clone();
    let k5 = knee5_failed
        .configurations
        .iter_mut()
        .find(|c| c.name == "knee-5")
        .unwrap();
    k5.trained = None;
    k5.error = Some("diverged".into());
    knee5_failed.switching = None;
    let mut all_failed = full.clone();
    for c in &mut all_failed.configurations {
        c.trained = None;
        c.error = Some("diverged".into());
    }
    all_failed.switching = None;
    all_failed.closed_loop = None;
    all_failed.recipes.clear();
    for (what, r, untested) in [
        ("no extra test swings", &no_extra, &["C14", "C15"][..]),
        ("no recipes", &no_recipes, &["C16", "C17"][..]),
        ("knee-5 failed", &knee5_failed, &["C8", "C9", "C11"][..]),
        (
            "every configuration failed",
            &all_failed,
            &want.iter().map(String::as_str).collect::<Vec<_>>()[..],
        ),
    ] {
        let got = claims(r);
        assert_eq!(ids(&got), want, "{what}");
        for (c, f) in got.iter().zip(&full.claims) {
            if untested.contains(&c.id.as_str()) {
                assert_eq!(c.verdict, Verdict::NotTested, "{what}: {c:?}");
            } else {
                // A claim that could be tested is the same claim as in the full run.
                assert_eq!(c, f, "{what}");
            }
        }
    }
}

#[test]
fn reproduce_writes_a_report_that_shows_the_json_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let d = dir.to_str().unwrap();
    let out = run_ok(&[
        "reproduce",
        "--out",
        d,
        "--quiet",
        "--episodes",
        "10",
        "--extra-test-swings",
        "10",
    ]);
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.contains("report.md"), "stdout: {stdout}");

    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for stem in FIGURES {
        check_figure(&dir, stem);
        assert!(md.contains(&format!("({stem}.svg)")), "report lacks {stem}");
    }
    for name in CONFIGS {
        let model = std::fs::read_to_string(dir.join(format!("models/{name}.json"))).unwrap();
        assert!(model.contains("content_hash"), "models/{name}.json");
    }
    assert!(dir.join("models/closed_loop.json").is_file());
    assert!(dir.join("config.toml").is_file());

    // Every number in every table cell is a number of results.json, formatted.
    let mut known = HashSet::new();
    formatted_numbers(&json, &mut known);
    let tabs = tables(&md);
    assert_eq!(
        tabs.len(),
        6,
        "claims, configurations, modularity, contingency, closed-loop and recipes tables"
    );
    // The recipes side by side; the defaults' pair is the model `grp train` writes.
    let recipes = json["recipes"].as_array().expect("recipes");
    let names: Vec<&str> = recipes
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["paper", "per_step", "defaults"]);
    let train_dir = tmp.path().join("train");
    run_ok(&[
        "train",
        "--out",
        train_dir.to_str().unwrap(),
        "--episodes",
        "10",
        "--quiet",
    ]);
    let pair: Value =
        serde_json::from_str(&std::fs::read_to_string(train_dir.join("model.json")).unwrap())
            .unwrap();
    assert_eq!(recipes[2]["model_hash"], pair["content_hash"]);
    assert!(md.contains("## Recipes side by side"));
    for t in &tabs {
        for cell in t.header.iter().chain(t.rows.iter().flatten()) {
            for n in numbers_in(cell) {
                assert!(
                    known.contains(&n),
                    "report cell {cell:?} shows {n}, which is no value of results.json"
                );
            }
        }
    }

    // The claims: one row per claim of the JSON, with its result and verdict.
    let claims = json["claims"].as_array().unwrap();
    let ct = &tabs[0];
    assert_eq!(ct.rows.len(), claims.len());
    for (row, c) in ct.rows.iter().zip(claims) {
        assert_eq!(row[0], c["id"].as_str().unwrap());
        assert_eq!(row[2], c["ours"].as_str().unwrap());
        let verdict = c["verdict"].as_str().unwrap().replace('_', " ");
        assert_eq!(row[3], verdict);
    }

    claim_ids_do_not_depend_on_what_ran(&dir);

    // Each configuration's torque fit.
    let cfgs = json["configurations"].as_array().unwrap();
    let t = &tabs[1];
    let (rmse, rmse_ref) = (
        t.column("RMSE, predicted π (N·m)"),
        t.column("RMSE, reference r_RP (N·m)"),
    );
    for (name, c) in CONFIGS.iter().zip(cfgs) {
        assert_eq!(c["name"], *name);
        let fit = &c["trained"]["fit"];
        let row = t.row(name);
        assert_eq!(row[rmse], two_decimals(&fit["rmse"]), "{name}");
        assert_eq!(
            row[rmse_ref],
            two_decimals(&fit["rmse_reference"]),
            "{name}"
        );
    }

    // Module–phase agreement: one row per configuration and per reference partition.
    let t = &tabs[2];
    let (nmi, ari) = (t.column("NMI"), t.column("ARI"));
    for (name, c) in CONFIGS.iter().zip(cfgs) {
        let m = &c["modularity"];
        for k in [
            "nmi",
            "ari",
            "contingency",
            "switches_per_swing",
            "active_layers_per_swing",
        ] {
            assert!(m.get(k).is_some(), "{name}: modularity has no {k}");
        }
        let row = t.row(name);
        assert_eq!(row[nmi], three_decimals(&m["nmi"]), "{name}");
        assert_eq!(row[ari], three_decimals(&m["ari"]), "{name}");
        let cells: f64 = m["contingency"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|r| r.as_array().unwrap())
            .map(|v| v.as_f64().unwrap())
            .sum();
        assert!(
            (cells - 1.0).abs() < 1e-9,
            "{name}: contingency sums to {cells}"
        );
    }
    let refs = &json["modularity_reference"];
    assert_eq!(
        t.row("reference: equal time bins")[nmi],
        three_decimals(&refs["time_bins"]["nmi"])
    );
    assert_eq!(
        t.row("reference: k-means on the features")[nmi],
        three_decimals(&refs["kmeans"]["nmi"])
    );

    // The closed-loop rows: GRP and linear BC on the validation, test and extra swings.
    let t = &tabs[4];
    let row = |set: &str, who: &str| -> &[String] {
        let (cs, cw) = (t.column("set"), t.column("controller"));
        t.rows
            .iter()
            .find(|r| r[cs] == set && r[cw] == who)
            .unwrap_or_else(|| panic!("no closed-loop row {set} / {who}"))
    };
    for (grp, bc) in [(&json["closed_loop"], &json["linear_bc"])] {
        for set in ["validation", "test", "extra"] {
            for (who, src) in [("GRP", grp), ("linear BC", bc)] {
                let s = &src[set];
                assert_eq!(s["set"], set);
                let rep = &s["report"];
                let r = row(set, who);
                assert_eq!(r[t.column("swings")], s["swings"].to_string());
                assert_eq!(
                    r[t.column("mean (°)")],
                    two_decimals(&rep["learned"]["mean_deg"]),
                    "{set} {who}"
                );
                assert_eq!(
                    r[t.column("max (°)")],
                    two_decimals(&rep["learned"]["max_deg"])
                );
                assert_eq!(
                    r[t.column("touchdowns")],
                    rep["learned"]["touchdowns"].to_string()
                );
                assert_eq!(
                    r[t.column("gap mean (°)")],
                    two_decimals(&rep["imitation"]["mean_gap_deg"])
                );
                assert_eq!(
                    r[t.column("fit knee (N·m)")],
                    two_decimals(&rep["fit"]["knee_rmse_nm"])
                );
                let tr = row(set, "target");
                assert_eq!(
                    tr[t.column("mean (°)")],
                    two_decimals(&rep["target"]["mean_deg"])
                );
                assert_eq!(
                    tr[t.column("signed mean (°)")],
                    two_decimals(&rep["target"]["signed_mean_deg"])
                );
            }
        }
    }
    assert_eq!(json["closed_loop"]["extra"]["swings"], 10);
    assert_eq!(json["format_version"], 2);

    // An existing output is refused (exit 4) without --force.
    let again = grp(&["reproduce", "--out", d, "--quiet", "--episodes", "1"]);
    assert_eq!(again.status.code(), Some(4));
}

#[test]
fn reproduce_results_do_not_depend_on_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for threads in ["1", "2"] {
        let dir = tmp.path().join(format!("t{threads}"));
        run_ok(&[
            "reproduce",
            "--out",
            dir.to_str().unwrap(),
            "--quiet",
            "--episodes",
            "3",
            "--extra-test-swings",
            "3",
            "--threads",
            threads,
        ]);
        files.push(std::fs::read(dir.join("results.json")).unwrap());
    }
    assert!(
        files[0] == files[1],
        "results.json differs between 1 and 2 threads"
    );
}
