//! Hyper-parameter study: trains and evaluates every combination of a grid, in parallel.
//!
//! ```text
//! cargo run --release -p grp-cli --example study -- [--base FILE.toml] [--swings N] \
//!     --set knee.mu=1e-5,3e-5 --set knee.responsibility=sigmoid,softmax ...
//! ```
//! Each `--set PATH=V1,V2,...` sets a key of the run config (TOML path, dot-separated; values
//! parsed as TOML, bare words as strings; `a.x+b.x=...` sets both paths to each value). Prints one JSON line per combination and a markdown
//! table at the end. Every combination uses the same demonstrations and is scored in closed loop
//! on the scenario's **validation** swings (`validation_swings` from `validation_seed`; override
//! with `--swings N` and `--validation-seed S`), never on the test swings, which are kept to
//! score the chosen setting once (`grp reproduce`, `grp eval`).

use std::time::Instant;

use grp_cli::config::RunConfig;
use grp_cli::jobs::{Demonstrations, Joint, evaluate, train_pair};
use rayon::prelude::*;
use serde_json::json;
use swingleg_sim::sample_initial_conditions;

fn parse_value(v: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("x = {v}"))
        .ok()
        .and_then(|t| t.get("x").cloned())
        .unwrap_or_else(|| toml::Value::String(v.to_string()))
}

fn set(table: &mut toml::Table, path: &str, value: toml::Value) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().expect("non-empty path");
    let mut t = table;
    for p in parts {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("a table");
    }
    t.insert(last.to_string(), value);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut base = RunConfig::default();
    let mut grid: Vec<(String, Vec<String>)> = Vec::new();
    let mut swings: Option<usize> = None;
    let mut validation_seed: Option<u64> = None;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--base" => {
                base =
                    RunConfig::from_toml(&std::fs::read_to_string(&args[i + 1]).unwrap()).unwrap();
                i += 1;
            }
            "--swings" => {
                swings = Some(args[i + 1].parse().unwrap());
                i += 1;
            }
            "--validation-seed" => {
                validation_seed = Some(args[i + 1].parse().unwrap());
                i += 1;
            }
            "--set" => {
                let (k, v) = args[i + 1].split_once('=').expect("--set PATH=V1,V2");
                grid.push((k.to_string(), v.split(',').map(str::to_string).collect()));
                i += 1;
            }
            other => {
                eprintln!(
                    "unknown argument {other}; usage: study [--base FILE.toml] [--swings N] [--validation-seed S] --set PATH=V1,V2 ..."
                );
                std::process::exit(2);
            }
        }
        i += 1;
    }
    let mut combos: Vec<Vec<(String, String)>> = vec![vec![]];
    for (k, vs) in &grid {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                vs.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((k.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    let base_run = base.validate().unwrap();
    let sc = &base_run.scenario;
    let demos = Demonstrations::generate(sc, &sc.training_set()).unwrap();
    let (n, seed) = (
        swings.unwrap_or(base.scenario.validation_swings),
        validation_seed.unwrap_or(base.scenario.validation_seed),
    );
    if n == 0 {
        eprintln!("no validation swings: set scenario.validation_swings or pass --swings N");
        std::process::exit(2);
    }
    if seed == base.scenario.test_seed || seed == base.scenario.train_seed {
        eprintln!(
            "--validation-seed {seed} is the training or test seed: selecting on those swings would score the choice on the data it was made on"
        );
        std::process::exit(2);
    }
    let ics = sample_initial_conditions(sc, n, seed);
    eprintln!("selecting on {n} validation swings (seed {seed})");
    let started = Instant::now();
    let rows: Vec<(String, serde_json::Value)> = combos
        .par_iter()
        .map(|combo| {
            let mut table = toml::Table::try_from(&base).unwrap();
            for (k, v) in combo {
                for path in k.split('+') {
                    set(&mut table, path, parse_value(v));
                }
            }
            let label = combo
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" ");
            let cfg: RunConfig = match table.try_into() {
                Ok(c) => c,
                Err(e) => return (label, json!({"error": e.to_string()})),
            };
            let run = match cfg.validate() {
                Ok(r) => r,
                Err(e) => return (label, json!({"error": e.to_string()})),
            };
            let t0 = Instant::now();
            let trained =
                match train_pair(&run, &demos, &|_, _| std::ops::ControlFlow::Continue(())) {
                    Ok(t) => t,
                    Err(e) => return (label, json!({"error": e.to_string()})),
                };
            let m = &trained.models;
            let hip_fit = grp_core::fit_report(&m.hip, &demos.sequences(Joint::Hip)).unwrap();
            let knee_fit = grp_core::fit_report(&m.knee, &demos.sequences(Joint::Knee)).unwrap();
            let ev = evaluate(sc, &m.hip, &m.knee, &ics).unwrap();
            let row = json!({
                "hip_rmse": hip_fit.rmse, "hip_rmse_ref": hip_fit.rmse_reference,
                "knee_rmse": knee_fit.rmse, "knee_rmse_ref": knee_fit.rmse_reference,
                "knee_gen_rmse": knee_fit.rmse_generator,
                "knee_mean_pi": knee_fit.mean_responsibility,
                "learned": ev.report.learned, "target": ev.report.target,
                "imitation": ev.report.imitation, "fit": ev.report.fit,
                "seconds": t0.elapsed().as_secs_f64(),
            });
            eprintln!("{label}: {row}");
            (label, row)
        })
        .collect();
    println!(
        "| setting | hip RMSE | knee RMSE (π) | knee RMSE (r_RP) | validation mean err° | max err° | touchdowns | gap° |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for (label, r) in &rows {
        if let Some(e) = r.get("error") {
            println!("| {label} | error: {e} | | | | | | |");
            continue;
        }
        let f = |v: &serde_json::Value| v.as_f64().map_or("-".into(), |x| format!("{x:.2}"));
        println!(
            "| {label} | {} | {} | {} | {} | {} | {}/{} | {} |",
            f(&r["hip_rmse"]),
            f(&r["knee_rmse"]),
            f(&r["knee_rmse_ref"]),
            f(&r["learned"]["mean_deg"]),
            f(&r["learned"]["max_deg"]),
            r["learned"]["touchdowns"],
            ics.len(),
            f(&r["imitation"]["mean_gap_deg"])
        );
    }
    eprintln!(
        "{} combinations in {:.1} s",
        rows.len(),
        started.elapsed().as_secs_f64()
    );
}
