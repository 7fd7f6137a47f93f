//! `grp train`: demonstrations → hip and knee learners → model.json (+ evaluation).

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use grp_jobs::config::RunConfig;
use grp_jobs::jobs::{Demonstrations, Joint, train_pair_observed};
use grp_jobs::{logs, output};

use super::progress::Progress;
use super::train_progress::{TrainBars, nm};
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

    let bars = TrainBars::new(&progress, &run);
    let observer = |joint: Joint, m: &grp_core::EpisodeMetrics| bars.episode(joint, m);
    let stages = |e| bars.stage(e);
    let trained = train_pair_observed(&run, &demos, &observer, &stages)
        .with_context(|| {
            format!(
                "training failed; nothing was written to {}",
                args.run.out.display()
            )
        })
        .code(Code::Failed);
    bars.end();
    let trained = trained?;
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
        "trained hip and knee on {} swings in {:.1} s: {}",
        demos.swings.len(),
        started.elapsed().as_secs_f64(),
        live_layers(&models.hip, &models.knee)
    ));
    progress.println(format_args!(
        "torque fit of the final models over the training swings: RMSE hip {} N·m,\n  \
         knee {} N·m (the bars showed each episode's)",
        nm(report.hip.fit.rmse),
        nm(report.knee.fit.rmse)
    ));

    if let Some(c) = &report.switch_choice {
        let moved: Vec<String> = c
            .detectors
            .iter()
            .filter_map(|d| d.angle_deg.map(|a| format!("{} at {a:.0}°", d.layer)))
            .collect();
        let gap = |g: Option<f64>| g.map_or_else(|| "none".to_string(), |g| format!("{g:.3}°"));
        progress.println(format_args!(
            "switches chosen by closed loop: {};\n  \
             mean imitation gap on the training swings {} -> {}",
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
        eval::print_table(&report, &args.run.out.join("eval.json"));
    }
    let staging = out.dir().to_path_buf();
    let dir = out.commit().code(Code::Output)?;
    interrupt::keep(&staging);
    let mut files = vec!["model.json", "config.toml", "train.json", "train.mcap"];
    if !args.no_eval {
        files.extend(["eval.json", "eval.mcap"]);
    }
    let sizes: Vec<String> = ["train.mcap", "eval.mcap"]
        .into_iter()
        .filter(|f| files.contains(f))
        .map(|f| format!("{f} {}", eval::file_size(&dir.join(f))))
        .collect();
    super::outln!(
        "wrote {} into {} ({} on disk)",
        files.join(", "),
        dir.display(),
        sizes.join(", ")
    );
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

/// The layers of a pair that are live (any responsibility: reached by the latched rule, not
/// retired) of those configured, e.g. `5 of 6 layers live in each joint`.
pub fn live_layers(hip: &grp_core::Grp, knee: &grp_core::Grp) -> String {
    let (lh, mh, lk, mk) = (
        hip.live_layers(),
        hip.layers(),
        knee.live_layers(),
        knee.layers(),
    );
    if (lh, mh) == (lk, mk) {
        format!("{lh} of {mh} layers live in each joint")
    } else {
        format!("{lh} of {mh} hip layers live, {lk} of {mk} knee layers")
    }
}
