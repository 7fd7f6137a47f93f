//! `grp reproduce`: every experiment of the paper, a report and figures (the experiments live
//! in [`grp_jobs::reproduce`]; this module owns the flags, progress bars and output directory).

use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use grp_jobs::jobs::{ControllerSummary, JobError};
use grp_jobs::output;
use grp_jobs::reproduce::{
    ClosedLoopSet, DEFAULT_EXTRA_TEST_SEED, DEFAULT_EXTRA_TEST_SWINGS, Plan, ReproduceError,
    Verdict, run_study_observed, write_outputs,
};

use super::progress::Progress;
use super::{
    Code, Failure, RunFlags, WithCode, episodes_help, interrupt, out_default, set_threads,
};

/// Options of `grp reproduce`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Trains hip-1, hip-3, knee-1, knee-3, knee-5 and knee-7 on the same demonstrations, evaluates
hip-1 + knee-3 in closed loop on the test swings and on extra test swings, and writes
results.json, report.md, models/ and figures (SVG + PNG) into DIR.
Exit code 0 also when a claim of the paper does not hold (the report says so).

Example:
  grp reproduce --out runs/reproduce-seed2 --seed 2",
    mut_arg("out", out_default("grp-reproduce")),
    mut_arg("config", |a| a.help(
        "A TOML run configuration (as written by `grp train`); built-in defaults when absent. \
         The six learners take its `[hip]` / `[knee]` settings with only `layers` changed"
    )),
    mut_arg("episodes", |a| a.help(episodes_help("every learner")))
)]
pub struct Args {
    #[command(flatten)]
    pub run: RunFlags,
    /// Extra closed-loop test swings from another seed (0: none).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_EXTRA_TEST_SWINGS)]
    pub extra_test_swings: usize,
    /// Seed of the extra test swings (must differ from the scenario's training and test seeds).
    #[arg(long, value_name = "S", default_value_t = DEFAULT_EXTRA_TEST_SEED)]
    pub extra_test_seed: u64,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
}

fn summary_line(label: &str, set: &ClosedLoopSet) {
    let fmt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.2}"));
    let c = |s: &ControllerSummary| {
        format!(
            "mean {}°, max {}°, {}/{} touchdowns",
            fmt(s.mean_deg),
            fmt(s.max_deg),
            s.touchdowns,
            set.swings
        )
    };
    println!(
        "closed loop, {label}: learned {} | target {} | imitation gap mean {}°",
        c(&set.report.learned),
        c(&set.report.target),
        fmt(set.report.imitation.mean_gap_deg)
    );
}

/// After a stop (Ctrl-C) during training: writes the models of the configurations that
/// finished (`models/NAME.json`, a `/` in a recipe's name written as `-`), `config.toml` and
/// `interrupted.json` (which finished, which were stopped) into the output directory, or
/// nothing if none finished. Exit 130.
fn keep_finished(
    out: output::StagingDir,
    args: &Args,
    plan: &Plan,
    finished: &[(String, grp_core::Grp)],
    stopped: &[String],
) -> Result<ExitCode, Failure> {
    if finished.is_empty() {
        eprintln!(
            "interrupted: no configuration had finished training, so no result was written ({} \
             is left as it was)",
            args.run.out.display()
        );
        return Ok(Code::Interrupted.into());
    }
    let files: Vec<String> = finished
        .iter()
        .map(|(name, _)| format!("models/{}.json", name.replace('/', "-")))
        .collect();
    let write = || -> Result<(), grp_jobs::output::OutputError> {
        let models = out.dir().join("models");
        std::fs::create_dir_all(&models).map_err(|source| output::OutputError::Io {
            path: models.clone(),
            source,
        })?;
        for ((_, model), file) in finished.iter().zip(&files) {
            output::write_atomic(&out.dir().join(file), model.to_json().as_bytes())?;
        }
        output::write_atomic(
            &out.dir().join("config.toml"),
            plan.run.config.to_toml().as_bytes(),
        )?;
        let note = serde_json::json!({
            "interrupted": true,
            "finished": finished.iter().zip(&files).map(|((name, _), file)| {
                serde_json::json!({"name": name, "model": file})
            }).collect::<Vec<_>>(),
            "stopped": stopped,
        });
        let text = serde_json::to_string_pretty(&note).expect("serialises") + "\n";
        output::write_atomic(&out.dir().join("interrupted.json"), text.as_bytes())
    };
    write()
        .with_context(|| format!("writing into {}", out.dir().display()))
        .code(Code::Output)?;
    let staging = out.dir().to_path_buf();
    let dir = out.commit().code(Code::Output)?;
    interrupt::keep(&staging);
    let names: Vec<&str> = finished.iter().map(|(n, _)| n.as_str()).collect();
    eprintln!(
        "interrupted: kept the {} configuration(s) that finished training ({}) in {}/models, \
         with interrupted.json listing the {} stopped; no report was written: re-run grp \
         reproduce for it",
        finished.len(),
        names.join(", "),
        dir.display(),
        stopped.len()
    );
    Ok(Code::Interrupted.into())
}

/// Runs `grp reproduce`.
pub fn run(args: Args) -> Result<ExitCode, Failure> {
    args.run.check()?;
    let cfg = args.run.resolve()?;
    let plan = Plan::new(cfg, args.extra_test_swings, args.extra_test_seed).map_err(|e| {
        let code = if args.run.config.is_some() && !matches!(e, ReproduceError::Options(_)) {
            Code::BadInput
        } else {
            Code::Usage
        };
        Failure {
            code,
            error: anyhow::Error::new(e),
        }
    })?;
    set_threads(args.run.threads)?;
    let out = output::StagingDir::new(&args.run.out, args.run.force).code(Code::Output)?;
    interrupt::remove_on_exit(out.dir());
    interrupt::install();
    let started = Instant::now();

    let progress = Progress::new(args.quiet);
    let bars: Vec<_> = plan
        .learners()
        .iter()
        .map(|e| {
            let bar = progress.bar(&e.name, e.config.config().episodes as u64);
            // A learner's merge and split pause its episodes: its time still moves.
            bar.tick_steadily();
            bar
        })
        .collect();
    let references: Vec<_> = plan
        .learners()
        .iter()
        .map(|e| e.config.config().reference)
        .collect();
    let observer = |i: usize, m: &grp_core::EpisodeMetrics| {
        // The segment RMSE of the episode (`train_progress::episode_message`), not the final
        // fit that the summary and the report give.
        bars[i].set(
            m.episode as u64 + 1,
            super::train_progress::episode_message(references[i], m),
        );
        if interrupt::requested() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    // After the training, a spinner per step: the last one ends with the study.
    let current: std::sync::Mutex<Option<super::progress::Bar>> = std::sync::Mutex::new(None);
    let step = |name: &str| {
        let mut cur = current.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(b) = cur.take() {
            b.finish();
        }
        for b in &bars {
            b.abandon();
        }
        // "recipe defaults": the prefix "recipe", the recipe's name as the message.
        let (prefix, msg) = match name.split_once(' ') {
            Some(("recipe", r)) => ("recipe", r.to_string()),
            _ => (name, String::new()),
        };
        *cur = Some(progress.spinner(prefix, &msg));
    };
    let study = run_study_observed(&plan, &observer, &step);
    if let Some(b) = current.lock().unwrap_or_else(|e| e.into_inner()).take() {
        b.finish();
    }
    let study = match study {
        // A signal after the last episode: the study is complete; it is written (below) and
        // the exit code says it was interrupted.
        Ok(s) => s,
        Err(ReproduceError::Stopped { finished, stopped }) => {
            for b in &bars {
                b.abandon();
            }
            return keep_finished(out, &args, &plan, &finished, &stopped);
        }
        Err(ReproduceError::Job(JobError::Interrupted)) => {
            for b in &bars {
                b.abandon();
            }
            eprintln!(
                "interrupted: no result was written ({} is left as it was)",
                args.run.out.display()
            );
            return Ok(Code::Interrupted.into());
        }
        Err(e) => {
            return Err(Failure {
                code: Code::Failed,
                error: anyhow::Error::new(e).context("grp reproduce"),
            });
        }
    };
    // Each bar stays where its learner stopped (a learner that diverged stops early).
    for b in &bars {
        b.abandon();
    }
    write_outputs(out.dir(), &plan, &study).map_err(|e| Failure {
        code: match e {
            ReproduceError::Plot(_) | ReproduceError::Results(_) => Code::Failed,
            _ => Code::Output,
        },
        error: anyhow::Error::new(e).context(format!("writing into {}", out.dir().display())),
    })?;
    let staging = out.dir().to_path_buf();
    let dir = out.commit().code(Code::Output)?;
    interrupt::keep(&staging);
    let elapsed = started.elapsed().as_secs_f64();

    let r = &study.results;
    println!(
        "grp reproduce: {} configurations, seed {}, {} / {} episodes (hip / knee), {:.1} s",
        r.configurations.len(),
        r.run_config.seed,
        r.run_config.hip.episodes,
        r.run_config.knee.episodes,
        elapsed
    );
    let times: Vec<String> = r
        .configurations
        .iter()
        .zip(&study.train_seconds)
        .map(|(c, t)| format!("{} {t:.1}", c.name))
        .collect();
    println!("training wall time (s): {}", times.join(", "));
    let fits: Vec<String> = r
        .configurations
        .iter()
        .map(|c| match &c.trained {
            Some(t) => format!("{} {:.2}", c.name, t.fit.rmse),
            None => format!("{} failed", c.name),
        })
        .collect();
    println!(
        "torque fit RMSE over the training swings (N·m): {}",
        fits.join(", ")
    );
    if let Some(cl) = &r.closed_loop {
        let pair = format!("{} + {}", cl.hip, cl.knee);
        summary_line(&format!("{pair}, {} test swings", cl.test.swings), &cl.test);
        if let Some(extra) = &cl.extra {
            summary_line(
                &format!(
                    "{pair}, {} extra test swings (seed {})",
                    extra.swings, extra.seed
                ),
                extra,
            );
        }
    }
    summary_line(
        &format!("linear BC, {} test swings", r.linear_bc.test.swings),
        &r.linear_bc.test,
    );
    let nmis: Vec<String> = r
        .configurations
        .iter()
        .filter_map(|c| {
            c.modularity
                .as_ref()
                .map(|m| format!("{} {:.3}", c.name, m.nmi))
        })
        .collect();
    println!(
        "NMI(arg-max layer, target phase), test swings: {} (equal time bins {:.3}, k-means {:.3})",
        nmis.join(", "),
        r.modularity_reference.time_bins.nmi,
        r.modularity_reference.kmeans.nmi
    );
    let count = |v: Verdict| r.claims.iter().filter(|c| c.verdict == v).count();
    println!(
        "claims of the paper: {} hold, {} partly, {} do not, {} not tested",
        count(Verdict::Yes),
        count(Verdict::Partly),
        count(Verdict::No),
        count(Verdict::NotTested)
    );
    println!("report: {}", dir.join("report.md").display());
    if interrupt::requested() {
        eprintln!(
            "interrupted after every configuration had finished: the complete result is in {}",
            dir.display()
        );
        return Ok(Code::Interrupted.into());
    }
    let failed = r.failed();
    if !failed.is_empty() {
        eprintln!(
            "error: training failed for {} (see {}); the report marks what could not be tested",
            failed.join(", "),
            dir.join("results.json").display()
        );
        return Ok(Code::Failed.into());
    }
    Ok(ExitCode::SUCCESS)
}
