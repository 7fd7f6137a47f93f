//! `grp fit`: anyone's demonstrations (CSV, Parquet, NPZ, MCAP) → model.json, fit.json and
//! layers.svg (`docs/fit-files.md`).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use grp_fit::files::{Columns, read_demos};
use grp_fit::{Demos, FitConfig, FitProgress, fit};
use grp_jobs::mcaplog::{TOPIC_STATE, TOPIC_TARGET};
use grp_jobs::output;

use super::progress::Progress;
use super::{Code, Failure, WithCode, interrupt, set_threads, usage};

/// Options of `grp fit`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    grp fit --demos demos.csv --obs x --act a --episode run --out runs/fit-csv\n  \
    grp fit --demos runs/default/train.mcap --out runs/fit-swings\n\n\
    File conventions (columns, arrays, MCAP fields, episodes): docs/fit-files.md")]
pub struct Args {
    /// The demonstrations: a .csv, .parquet, .npz or .mcap file.
    #[arg(long, value_name = "FILE")]
    pub demos: PathBuf,
    /// Output directory (must not exist, unless --force).
    #[arg(long, value_name = "DIR", default_value = "grp-fit")]
    pub out: PathBuf,
    /// Replace an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Observation columns, comma-separated (`x,v`; `obs*` for every column starting with
    /// `obs`; MCAP: message fields `a.b[2]` or `/topic.field`). NPZ default: `observations`.
    #[arg(long, value_name = "COLS", value_delimiter = ',')]
    pub obs: Vec<String>,
    /// Action columns, comma-separated, as for --obs. NPZ default: `actions`.
    #[arg(long, value_name = "COLS", value_delimiter = ',')]
    pub act: Vec<String>,
    /// The column that tells the episode: consecutive rows with the same value are one episode
    /// [default: the whole file is one episode; NPZ: its `episode`, `episode_starts` or `lengths`
    /// array].
    #[arg(long, value_name = "COL")]
    pub episode: Option<String>,
    /// A column of integer labels (the expert's phase) to score the layers against; never used
    /// to train.
    #[arg(long, value_name = "COL")]
    pub labels: Option<String>,
    /// MCAP: the topic whose messages are the rows [default: that of the first --obs field
    /// written /topic.field].
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
    /// A TOML fit configuration (FitConfig's fields: layers, episodes, mu, …; as written to
    /// DIR/config.toml); built-in defaults when absent.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Seed of the learners (initial weights, episode order).
    #[arg(long, value_name = "N", default_value_t = grp_jobs::config::DEFAULT_SEED)]
    pub seed: u64,
    /// Training episodes (passes over the demonstrations) [default: the config's].
    #[arg(long, value_name = "N")]
    pub episodes: Option<usize>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The columns for a log `grp eval`, `grp train` or `grp simulate` wrote, when no --obs or --act
/// is given: each `/swingleg/state` message is a row with the leg's five state variables as
/// observations; the actions are the target (brain) controller's torques on `/swingleg/target`
/// at the same step, with its phase as labels (the commanded torques on `/swingleg/state` when
/// the file has no target channel); the episode is the swing.
pub fn swingleg_preset(topics: &[String]) -> Option<Columns> {
    if !topics.iter().any(|t| t == TOPIC_STATE) {
        return None;
    }
    let s = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let target = topics.iter().any(|t| t == TOPIC_TARGET);
    let (act, labels) = if target {
        let t = |f: &str| format!("{TOPIC_TARGET}.{f}");
        (
            vec![t("hip_torque_nm"), t("knee_torque_nm")],
            Some(t("phase")),
        )
    } else {
        (s(&["hip_torque_nm", "knee_torque_nm"]), None)
    };
    Some(Columns {
        obs: s(&[
            "leg_angle_rad",
            "hip_angle_rad",
            "hip_velocity_rad_s",
            "knee_angle_rad",
            "knee_velocity_rad_s",
        ]),
        act,
        episode: Some("swing".into()),
        labels,
        topic: Some(TOPIC_STATE.into()),
    })
}

/// The columns of the flags, or the swing-leg preset for a project log given without them.
fn columns(args: &Args) -> Result<Columns, Failure> {
    let cols = Columns {
        obs: args.obs.clone(),
        act: args.act.clone(),
        episode: args.episode.clone(),
        labels: args.labels.clone(),
        topic: args.topic.clone(),
    };
    let mcap = args
        .demos
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    if !(mcap && cols.obs.is_empty() && cols.act.is_empty()) {
        return Ok(cols);
    }
    let topics = grp_fit::files::mcap_topics(&args.demos).code(Code::BadInput)?;
    let Some(preset) = swingleg_preset(&topics) else {
        return Ok(cols);
    };
    if args.quiet {
        return Ok(preset);
    }
    eprintln!(
        "a swing-leg log: reading --topic {} --obs {} --act {} --episode swing{}",
        TOPIC_STATE,
        preset.obs.join(","),
        preset.act.join(","),
        preset
            .labels
            .as_ref()
            .map(|l| format!(" --labels {l}"))
            .unwrap_or_default()
    );
    Ok(preset)
}

/// The fit configuration of `--config` (defaults without it) with `--episodes` laid over it.
fn config(path: Option<&Path>, episodes: Option<usize>) -> Result<FitConfig, Failure> {
    let mut cfg = match path {
        None => FitConfig::default(),
        Some(path) => {
            let text = grp_jobs::input::read_text(path, grp_jobs::input::Kind::Config)
                .code(Code::BadInput)?;
            toml::from_str::<FitConfig>(&text)
                .with_context(|| format!("invalid fit config {}", path.display()))
                .code(Code::BadInput)?
        }
    };
    if let Some(n) = episodes {
        cfg.episodes = n;
    }
    Ok(cfg)
}

/// Runs `grp fit`.
pub fn run(args: Args) -> Result<ExitCode, Failure> {
    for (flag, v) in [("--threads", args.threads), ("--episodes", args.episodes)] {
        if v == Some(0) {
            return Err(usage(format!("{flag} must be at least 1")));
        }
    }
    super::distinct_files(&[("--demos", &args.demos, false), ("--out", &args.out, true)])?;
    let cfg = config(args.config.as_deref(), args.episodes)?;
    // The file is read before the output directory exists: a bad file leaves nothing behind.
    let cols = columns(&args)?;
    let demos: Demos = read_demos(&args.demos, &cols).code(Code::BadInput)?;
    set_threads(args.threads)?;
    let out = output::StagingDir::new(&args.out, args.force).code(Code::Output)?;
    interrupt::remove_on_exit(out.dir());
    interrupt::install();
    let started = Instant::now();

    let progress = Progress::new(args.quiet);
    let bar = progress.bar("fit episodes", cfg.episodes as u64);
    let mut observer = |p: &FitProgress<'_>| {
        bar.set_position(p.done as u64);
        let rmse: Vec<String> = p.metrics.iter().map(|m| format!("{:.3}", m.rmse)).collect();
        bar.set_message(format!("online RMSE {} (scaled)", rmse.join(" ")));
        if interrupt::requested() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let fitted = fit(&demos, &cfg, args.seed, &mut observer)
        .with_context(|| {
            format!(
                "fitting {} failed; nothing was written to {}",
                args.demos.display(),
                args.out.display()
            )
        })
        .code(Code::Failed)?;
    bar.abandon();

    output::write_atomic(&out.path("model.json"), fitted.model.to_json().as_bytes())
        .code(Code::Output)?;
    let report = serde_json::to_string_pretty(&fitted.report).expect("serialises") + "\n";
    output::write_atomic(&out.path("fit.json"), report.as_bytes()).code(Code::Output)?;
    let toml = toml::to_string(&cfg).expect("a FitConfig serialises to TOML");
    output::write_atomic(&out.path("config.toml"), toml.as_bytes()).code(Code::Output)?;
    let layers: Vec<Vec<usize>> = fitted
        .report
        .episodes
        .iter()
        .map(|e| e.layers.clone())
        .collect();
    let title = format!(
        "{}: layer in charge, first episodes",
        args.demos
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    );
    grp_jobs::plot::layer_steps(&title, &layers, &out.path("layers")).code(Code::Output)?;

    let r = &fitted.report;
    let fits: Vec<String> = r
        .outputs
        .iter()
        .map(|o| {
            format!(
                "{} RMSE {:.4} ({:.3} of its std)",
                o.name, o.rmse, o.relative_rmse
            )
        })
        .collect();
    progress.println(format_args!(
        "fitted {} live layer(s) on {} episode(s) of {} in {:.1} s: {}{}",
        r.live_layers,
        demos.episodes().len(),
        args.demos.display(),
        started.elapsed().as_secs_f64(),
        fits.join(", "),
        r.modularity
            .as_ref()
            .map(|m| format!("; against the labels NMI {:.3}, ARI {:.3}", m.nmi, m.ari))
            .unwrap_or_default()
    ));
    let staging = out.dir().to_path_buf();
    let dir = out.commit().code(Code::Output)?;
    interrupt::keep(&staging);
    let files = "model.json, fit.json, config.toml, layers.svg, layers.png";
    super::outln!("wrote {files} into {}", dir.display());
    if fitted.stopped_early || interrupt::requested() {
        eprintln!(
            "interrupted: kept the model as fitted so far ({} of {} episodes) in {}",
            r.episodes_trained,
            cfg.episodes,
            dir.display()
        );
        return Ok(Code::Interrupted.into());
    }
    Ok(ExitCode::SUCCESS)
}
