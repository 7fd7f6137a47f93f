//! `grp train`: demonstrations → hip and knee learners → model.json (+ evaluation).

use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use grp_jobs::config::RunConfig;
use grp_jobs::jobs::{Demonstrations, Joint, train_pair};
use grp_jobs::{logs, output};

use super::progress::Progress;
use super::{Code, Failure, RunFlags, WithCode, eval, interrupt, out_default, set_threads, usage};

/// Options of `grp train`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  grp train --out runs/seed3 --seed 3 --layers 5\n  \
                  grp train --out runs/knee5 --knee-layers 5   # each joint segmented on its own",
    mut_arg("out", out_default("grp-out"))
)]
pub struct Args {
    #[command(flatten)]
    pub run: RunFlags,
    #[arg(
        long,
        value_name = "M",
        conflicts_with_all = ["hip_layers", "knee_layers"],
        help = layers_help()
    )]
    pub layers: Option<usize>,
    /// Layers of the hip model (paper: 1 or 3). When it differs from the knee's, each joint is
    /// segmented on its own (shared_segments = false, said on stderr).
    #[arg(long, value_name = "M")]
    pub hip_layers: Option<usize>,
    /// Layers of the knee model (paper: 1, 3, 5 or 7). When it differs from the hip's, each
    /// joint is segmented on its own (shared_segments = false, said on stderr).
    #[arg(long, value_name = "M")]
    pub knee_layers: Option<usize>,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
    /// Skip the closed-loop evaluation on the test swings.
    #[arg(long)]
    pub no_eval: bool,
}

/// Help of `--layers`, with the built-in default.
fn layers_help() -> String {
    format!(
        "Layers of both models, segmented together as by default [default: the config's; {} \
         without --config]",
        grp_jobs::config::DEFAULT_LAYERS
    )
}

/// Loads the configuration file (or defaults) and applies the flags; with the note of
/// [`RunConfig::set_layers`] when layer flags that differ turned the shared segmentation off.
pub fn resolve_config(args: &Args) -> Result<(RunConfig, Option<String>), Failure> {
    let mut cfg = args.run.resolve()?;
    let (hip, knee) = match args.layers {
        Some(m) => (Some(m), Some(m)),
        None => (args.hip_layers, args.knee_layers),
    };
    let given: Vec<String> = [
        ("--hip-layers", args.hip_layers),
        ("--knee-layers", args.knee_layers),
    ]
    .iter()
    .filter_map(|(flag, v)| v.map(|v| format!("{flag} {v}")))
    .collect();
    let note = cfg.set_layers(hip, knee, &given.join(" "));
    Ok((cfg, note))
}

/// Runs `grp train`.
pub fn run(args: Args) -> Result<ExitCode, Failure> {
    for (flag, v) in [
        ("--layers", args.layers),
        ("--hip-layers", args.hip_layers),
        ("--knee-layers", args.knee_layers),
    ] {
        if v == Some(0) {
            return Err(usage(format!("{flag} must be at least 1")));
        }
    }
    args.run.check()?;
    let (cfg, note) = resolve_config(&args)?;
    let run = cfg.validate().map_err(|e| {
        let (code, context) = match &args.run.config {
            Some(path) => (
                Code::BadInput,
                format!(
                    "invalid config {} (or the flags given with it)",
                    path.display()
                ),
            ),
            None => (Code::Usage, "invalid flag value".to_string()),
        };
        Failure {
            code,
            error: anyhow::Error::new(e).context(context),
        }
    })?;
    if let Some(note) = note {
        eprintln!("note: {note}");
    }
    set_threads(args.run.threads)?;
    let out = output::StagingDir::new(&args.run.out, args.run.force).code(Code::Output)?;
    interrupt::remove_on_exit(out.dir());
    interrupt::install();
    let started = Instant::now();
    let progress = Progress::new(args.quiet);

    let sc = &run.scenario;
    let ics = sc.training_set();
    let bar = progress.bar("demonstrations", ics.len() as u64);
    let demos = Demonstrations::for_run(&run).code(Code::Failed)?;
    bar.set_position(ics.len() as u64);
    bar.finish();

    let (choosing, episodes) = (run.config.chooses_switches(), run.knee.config().episodes);
    let hip_bar = progress.bar("hip episodes", run.hip.config().episodes as u64);
    let knee_bar = progress.bar("knee episodes", run.knee.config().episodes as u64);
    let observer = |joint: Joint, m: &grp_core::EpisodeMetrics| {
        let bar = match joint {
            Joint::Hip => &hip_bar,
            Joint::Knee => &knee_bar,
        };
        bar.set_position(m.episode as u64 + 1);
        // The RMSE of this episode's online predictions (each made before its update), not
        // the final models' fit that the summary line gives.
        // After the last episode the switches are chosen by closed loop, which takes a while.
        let next = if choosing && m.episode + 1 == episodes {
            "; choosing the switches by closed loop"
        } else {
            ""
        };
        bar.set_message(format!(
            "online RMSE {:.2} N·m, γ {:.3e}{next}",
            m.rmse, m.gamma
        ));
        // Stop at the end of this episode on Ctrl-C (`train_pair` also stops a learner when the
        // other one has failed).
        if interrupt::requested() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let trained = train_pair(&run, &demos, &observer)
        .with_context(|| {
            format!(
                "training failed; nothing was written to {}",
                args.run.out.display()
            )
        })
        .code(Code::Failed)?;
    // Each bar stays where its learner stopped (all episodes, or where Ctrl-C stopped it).
    hip_bar.abandon();
    knee_bar.abandon();
    // Ctrl-C after the last episode: keep the finished models, skip the evaluation.
    let interrupted = trained.stopped_early || interrupt::requested();

    let models = &trained.models;
    output::write_atomic(&out.path("model.json"), models.to_json().as_bytes())
        .code(Code::Output)?;
    output::write_atomic(&out.path("config.toml"), run.config.to_toml().as_bytes())
        .code(Code::Output)?;
    let report = trained.report(&demos, interrupted).code(Code::Failed)?;
    output::write_atomic(
        &out.path("train.json"),
        (serde_json::to_string_pretty(&report).expect("serialises") + "\n").as_bytes(),
    )
    .code(Code::Output)?;
    logs::write_demonstrations(&out.path("train.mcap"), &run, models, &demos).code(Code::Output)?;

    progress.println(format_args!(
        "trained hip ({} layer(s)) and knee ({} layer(s)) on {} swings in {:.1} s",
        models.hip.layers(),
        models.knee.layers(),
        demos.swings.len(),
        started.elapsed().as_secs_f64()
    ));
    progress.println(format_args!(
        "torque fit of the final models over the training swings: hip RMSE {:.2} N·m, knee RMSE \
         {:.2} N·m (not the online RMSE of the episodes, which the progress bars and train.json \
         show)",
        report.hip.fit.rmse, report.knee.fit.rmse
    ));

    if let Some(c) = &report.switch_choice {
        let moved: Vec<String> = c
            .detectors
            .iter()
            .filter_map(|d| d.angle_deg.map(|a| format!("{} at {a:.0}°", d.layer)))
            .collect();
        let gap = |g: Option<f64>| g.map_or_else(|| "none".to_string(), |g| format!("{g:.3}°"));
        progress.println(format_args!(
            "switches chosen by closed loop on the training swings: {}; training gap {} -> {}",
            if moved.is_empty() {
                "all kept as calibrated".to_string()
            } else {
                format!("re-chose detector {}", moved.join(", "))
            },
            gap(c.training_gap_before_deg),
            gap(c.training_gap_after_deg)
        ));
    }
    if interrupted {
        let staging = out.dir().to_path_buf();
        let dir = out.commit().code(Code::Output)?;
        interrupt::keep(&staging);
        eprintln!(
            "interrupted: kept the models as trained so far (hip {} of {} episodes, knee {} of {} \
             episodes) with config.toml, train.json (\"interrupted\": true) and train.mcap in {}; \
             evaluation skipped (run `grp eval --model {}` for it)",
            trained.hip_history.len(),
            run.hip.config().episodes,
            trained.knee_history.len(),
            run.knee.config().episodes,
            dir.display(),
            dir.join("model.json").display()
        );
        return Ok(Code::Interrupted.into());
    }
    if !args.no_eval {
        let ics = sc.test_set();
        let report = eval::evaluate_into(
            out.dir(),
            &run.scenario,
            models,
            &grp_jobs::policy::Guard::default(),
            &ics,
            &progress,
            None,
            grp_jobs::logs::LogMode::Full,
        )?;
        eval::print_table(&report);
    }
    let staging = out.dir().to_path_buf();
    let dir = out.commit().code(Code::Output)?;
    interrupt::keep(&staging);
    let mut files = vec!["model.json", "config.toml", "train.json", "train.mcap"];
    if !args.no_eval {
        files.extend(["eval.json", "eval.mcap"]);
    }
    super::outln!("wrote {} into {}", files.join(", "), dir.display());
    if interrupt::requested() {
        // Ctrl-C during the evaluation, which runs to its end (a few seconds): all is kept.
        eprintln!(
            "interrupted during the evaluation, which was completed: everything was kept in {}",
            dir.display()
        );
        return Ok(Code::Interrupted.into());
    }
    Ok(ExitCode::SUCCESS)
}
