//! `grp eval`: the learned controller and the target controller from the same initial
//! conditions, in closed loop.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use grp_jobs::config::MAX_SWINGS;
use grp_jobs::jobs::{ControllerSummary, EvalReport, StreamError, evaluate_streaming};
use grp_jobs::logs::{EvalLog, LogMode};
use grp_jobs::model_file::ModelPair;
use grp_jobs::output;
use grp_jobs::policy::Guard;
use swingleg_sim::{InitialCondition, Scenario, sample_initial_conditions};

use super::disturbance::DisturbanceArgs;
use super::progress::Progress;
use super::{Code, Failure, WithCode, distinct_files, interrupt, models, set_threads, usage};

/// Options of `grp eval`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  grp eval --model runs/default/model.json --swings 200 --seed 7 --out runs/eval200\n  grp eval --hip runs/reproduce/models/hip-3.json --knee runs/reproduce/models/knee-5.json --config runs/reproduce/config.toml --out runs/eval-h3k5"
)]
pub struct Args {
    /// The model pair file written by `grp train` (or models/closed_loop.json of `grp
    /// reproduce`).
    #[arg(
        long,
        visible_alias = "controller",
        value_name = "FILE",
        required_unless_present = "hip",
        conflicts_with_all = ["hip", "knee", "config"]
    )]
    pub model: Option<PathBuf>,
    #[arg(long, value_name = "FILE", requires = "knee", help = models::HIP_HELP)]
    pub hip: Option<PathBuf>,
    #[arg(long, value_name = "FILE", requires = "hip", help = models::KNEE_HELP)]
    pub knee: Option<PathBuf>,
    #[arg(long, value_name = "FILE.toml", requires = "hip", help = models::CONFIG_HELP)]
    pub config: Option<PathBuf>,
    #[arg(long, value_name = "N", help = swings_help())]
    pub swings: Option<usize>,
    #[arg(long, help = test_seed_help())]
    pub seed: Option<u64>,
    /// Output directory for eval.json and eval.mcap (default: the directory of --model, or
    /// when that already holds them, its first free eval-2, eval-3, …; required with
    /// --hip/--knee).
    #[arg(long, value_name = "DIR", required_unless_present = "model")]
    pub out: Option<PathBuf>,
    /// Replace existing eval.json / eval.mcap.
    #[arg(long)]
    pub force: bool,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// How much goes into eval.mcap: `full` (every step of every swing, about 0.29 MB on disk
    /// per test swing), `summary` (one message per swing) or `none` (no eval.mcap).
    #[arg(long, value_enum, value_name = "MODE", default_value = "full")]
    pub log: LogArg,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print the summary as one JSON object on stdout instead of the table (keys in the
    /// README, "Output for scripts").
    #[arg(long)]
    pub json: bool,
    /// Run a standard suite instead of one evaluation: `robustness` scores the target, the
    /// model and linear behaviour cloning (fitted on the model's training swings) under pushes of
    /// growing size on the hip, the knee and both, sensor noise and plant scales, and writes
    /// robustness.json, robustness.md and robustness.svg/png (`--swings` defaults to 200 there).
    #[arg(long, value_enum, value_name = "SUITE", conflicts_with_all = ["json", "log"])]
    pub suite: Option<SuiteArg>,
    #[command(flatten)]
    pub disturbance: DisturbanceArgs,
}

/// The values of `--suite`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SuiteArg {
    /// Pushes, noise and plant scales (`docs/disturbances.md`).
    Robustness,
}

/// Swings per condition of `--suite robustness` unless `--swings` says otherwise.
pub const SUITE_SWINGS: usize = 200;

/// The values of `--log`: [`LogMode`] as the command line spells and documents it (the library
/// does not depend on clap).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LogArg {
    /// Every step: states, the target controller's terms, each layer's values, the leg's pose
    /// (about 0.29 MB on disk per test swing, its target and learned swings together, at the
    /// default 1 ms step: 57.5 MB for 200 test swings of the default model).
    Full,
    /// One `/swingleg/swing` message per swing: initial condition, outcome, landing error.
    Summary,
    /// No log file.
    None,
}

impl From<LogArg> for LogMode {
    fn from(arg: LogArg) -> Self {
        match arg {
            LogArg::Full => LogMode::Full,
            LogArg::Summary => LogMode::Summary,
            LogArg::None => LogMode::None,
        }
    }
}

fn swings_help() -> String {
    format!(
        "Number of test swings [default: the scenario's test set size, {} in the built-in \
         scenario]",
        swingleg_sim::ScenarioConfig::default().test_swings
    )
}

fn test_seed_help() -> String {
    format!(
        "Seed of the test initial conditions [default: the scenario's test seed, {} in the \
         built-in scenario]",
        swingleg_sim::ScenarioConfig::default().test_seed
    )
}

/// The temporary file [`grp_jobs::mcaplog::LogWriter`] writes before renaming it onto `path`
/// (`<file name>.tmp-<pid>`, [`output::visible_temp_path`]), to remove on Ctrl-C.
pub fn mcap_temp_path(path: &Path) -> PathBuf {
    output::visible_temp_path(path)
}

/// Reads and validates a model file.
pub fn load_model(path: &Path) -> Result<ModelPair, Failure> {
    let text =
        grp_jobs::input::read_text(path, grp_jobs::input::Kind::Model).code(Code::BadInput)?;
    ModelPair::from_json(&text)
        .with_context(|| format!("invalid model file {}", path.display()))
        .code(Code::BadInput)
}

/// Runs the evaluation and writes `eval.json` and (unless `log` is [`LogMode::None`])
/// `eval.mcap` into `dir`. The swings are logged as they are produced, in order, and dropped
/// ([`evaluate_streaming`]): memory does not grow with the swing count beyond the summaries.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_into(
    dir: &Path,
    sc: &Scenario,
    models: &ModelPair,
    guard: &Guard,
    ics: &[InitialCondition],
    progress: &Progress,
    force: Option<bool>,
    log: LogMode,
) -> Result<EvalReport, Failure> {
    let (json_path, mcap_path) = (dir.join("eval.json"), dir.join("eval.mcap"));
    if let Some(force) = force {
        output::check_absent(&json_path, force).code(Code::Output)?;
        if log != LogMode::None {
            output::check_absent(&mcap_path, force).code(Code::Output)?;
        }
    }
    for p in [output::temp_path(&json_path), mcap_temp_path(&mcap_path)] {
        interrupt::remove_on_exit(&p);
    }
    let force = force.unwrap_or(false);
    let mut writer = match log {
        LogMode::None => None,
        mode => Some(EvalLog::create(&mcap_path, sc, models, mode, force).code(Code::Output)?),
    };
    let encoder = writer.as_ref().map(EvalLog::encoder);
    let bar = progress.bar("evaluation", ics.len() as u64);
    let record = log == LogMode::Full;
    // What has landed on disk so far (the temporary file; compressed chunks, a chunk behind).
    let on_disk = mcap_temp_path(&mcap_path);
    let report = evaluate_streaming(
        sc,
        &models.hip,
        &models.knee,
        guard,
        ics,
        record,
        |i, s| encoder.as_ref().map(|e| e.encode(i, s)).transpose(),
        |_, _, enc| {
            if let (Some(w), Some(enc)) = (writer.as_mut(), enc) {
                w.write(enc)?;
                if let Ok(m) = std::fs::metadata(&on_disk) {
                    bar.set_message(format!("{} on disk", megabytes(m.len())));
                }
            }
            bar.inc(1);
            Ok(())
        },
    )
    .map_err(|e| match e {
        StreamError::Job(e) => Failure {
            code: Code::Failed,
            error: e.into(),
        },
        StreamError::Sink(e) => Failure {
            code: Code::Output,
            error: e.into(),
        },
    })?;
    bar.finish();
    if let Some(w) = writer {
        w.finish().code(Code::Output)?;
    }
    let json = serde_json::to_string_pretty(&report).expect("serialises") + "\n";
    output::write_file(&json_path, json.as_bytes(), force).code(Code::Output)?;
    Ok(report)
}

/// A size in MB (10⁶ bytes) with one decimal, or in kB below 1 MB.
pub fn megabytes(bytes: u64) -> String {
    if bytes < 1_000_000 {
        format!("{:.0} kB", bytes as f64 / 1e3)
    } else {
        format!("{:.1} MB", bytes as f64 / 1e6)
    }
}

/// The size of the file at `path` on disk, e.g. `287.5 MB` (`size unknown` if it cannot be
/// read).
pub fn file_size(path: &Path) -> String {
    std::fs::metadata(path).map_or_else(|_| "size unknown".into(), |m| megabytes(m.len()))
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.2}"))
}

/// Test swings the per-swing table shows in full; beyond it shows the first and the worst
/// [`TABLE_SHOWN`] of them.
pub const TABLE_ALL: usize = 20;

/// The first and the worst swings the table shows when there are more than [`TABLE_ALL`].
pub const TABLE_SHOWN: usize = 5;

/// The test swings the per-swing table shows, in order: all up to [`TABLE_ALL`], else the first
/// [`TABLE_SHOWN`] and the [`TABLE_SHOWN`] worst of the rest (the largest imitation gap; a swing
/// without one — a controller did not touch down — counts as the worst).
pub fn table_rows(report: &EvalReport) -> Vec<usize> {
    let n = report.swings.len();
    if n <= TABLE_ALL {
        return (0..n).collect();
    }
    let mut rest: Vec<usize> = (TABLE_SHOWN..n).collect();
    let badness = |i: usize| report.swings[i].gap_deg.unwrap_or(f64::INFINITY);
    rest.sort_by(|&a, &b| badness(b).total_cmp(&badness(a)).then(a.cmp(&b)));
    rest.truncate(TABLE_SHOWN);
    rest.sort_unstable();
    (0..TABLE_SHOWN).chain(rest).collect()
}

/// Prints the per-swing table (a row per logged swing, numbered as in eval.mcap and `grp
/// inspect`: test swing i is swing 2i by the target, 2i + 1 by the learned pair; at most
/// 2 × [`TABLE_ALL`] rows, the rest in `json`) and the summary on stdout. Every line fits 80
/// columns.
pub fn print_table(report: &EvalReport, json: &Path) {
    super::outln!(
        "{:>5}  {:<10}  {:>7}  {:>7}  {:>7}  {:<9}  {:>6}  {:>6}",
        "swing",
        "controller",
        "α_tgt°",
        "hip v0",
        "knee v0",
        "outcome",
        "err°",
        "gap°"
    );
    let rows = table_rows(report);
    let mut last = None;
    for &i in &rows {
        if last.is_some_and(|l| i > l + 1) {
            super::outln!("{:>5}", "…");
        }
        last = Some(i);
        let s = &report.swings[i];
        for (k, name, r, gap) in [
            (2 * i, "target", &s.target, String::new()),
            (2 * i + 1, "learned", &s.learned, fmt_opt(s.gap_deg)),
        ] {
            let row = format!(
                "{:>5}  {:<10}  {:>7.2}  {:>7.3}  {:>7.3}  {:<9}  {:>6}  {:>6}",
                k,
                name,
                s.alpha_tgt_deg,
                s.hip_velocity,
                s.knee_velocity,
                r.outcome.to_string(),
                fmt_opt(r.error_deg),
                gap,
            );
            super::outln!("{}", row.trim_end());
        }
    }
    let n = report.swings.len();
    if rows.len() < n {
        let name = json.file_name().unwrap_or(json.as_os_str());
        super::outln!(
            "… {} more of the {n} test swings in {} (the worst are shown)",
            n - rows.len(),
            name.to_string_lossy()
        );
    }
    let line = |name: &str, c: &ControllerSummary| {
        super::outln!(
            "{name:>7}: mean error {}°, max {}°, touchdowns {}/{}, timeouts {}, diverged {}",
            fmt_opt(c.mean_deg),
            fmt_opt(c.max_deg),
            c.touchdowns,
            n,
            c.timeouts,
            c.diverged
        );
    };
    line("target", &report.target);
    line("learned", &report.learned);
    let im = &report.imitation;
    super::outln!(
        "imitation: gap |α_end(learned) − α_end(target)| mean {}°, max {}°\n  \
         over {} swings with both touchdowns; open-loop torque RMSE along\n  \
         the target's swings: hip {} N·m, knee {} N·m",
        fmt_opt(im.mean_gap_deg),
        fmt_opt(im.max_gap_deg),
        im.swings,
        fmt_opt(Some(report.fit.hip_rmse_nm)),
        fmt_opt(Some(report.fit.knee_rmse_nm)),
    );
}

/// The output directory: `--out`, else the directory of `--model` — unless that already holds
/// one of `files` (e.g. the eval.json `grp train` wrote there) and `--force` is not given: then
/// its first free subdirectory `eval-2`, `eval-3`, …, said on stderr. A default never makes a
/// run fail on what an earlier run left, and never replaces it.
fn out_dir(args: &Args, files: &[&str]) -> Result<PathBuf, Failure> {
    let model = match (&args.out, &args.model) {
        (Some(d), _) => return Ok(d.clone()),
        (None, Some(model)) => model,
        (None, None) => return Err(usage("--out DIR is needed with --hip/--knee")),
    };
    let dir = model
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let taken = |d: &Path| files.iter().find(|f| d.join(f).exists()).copied();
    let Some(first) = taken(&dir).filter(|_| !args.force) else {
        return Ok(dir);
    };
    let free = (2..)
        .map(|i| dir.join(format!("eval-{i}")))
        .find(|d| !d.exists())
        .expect("some eval-N is free");
    eprintln!(
        "note: {} already holds {first}: writing into {} instead (--out DIR chooses the \
         directory, --force replaces the files in {})",
        dir.display(),
        free.display(),
        dir.display()
    );
    Ok(free)
}

/// Creates the output directory and installs the Ctrl-C handler; a directory this run creates
/// is removed again if the run fails or is interrupted. Returns whether it was created.
fn create_out_dir(dir: &Path) -> Result<bool, Failure> {
    let created = !dir.exists();
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create {}", dir.display()))
        .code(Code::Output)?;
    if created {
        interrupt::remove_on_exit(dir);
    }
    interrupt::install_immediate();
    Ok(created)
}

/// Runs `grp eval`.
pub fn run(args: Args) -> Result<ExitCode, Failure> {
    if let Some(n) = args.swings.filter(|n| !(1..=MAX_SWINGS).contains(n)) {
        return Err(usage(format!(
            "--swings must be in 1..={MAX_SWINGS}, got {n}"
        )));
    }
    if args.threads == Some(0) {
        return Err(usage("--threads must be at least 1"));
    }
    let models = models::load(
        args.model.as_deref(),
        args.hip.as_deref(),
        args.knee.as_deref(),
        args.config.as_deref(),
    )?
    .ok_or_else(|| usage("give --model FILE, or --hip FILE and --knee FILE"))?;
    let scenario_from = match (&args.model, &args.config) {
        (Some(m), _) => m.display().to_string(),
        (None, Some(c)) => c.display().to_string(),
        (None, None) => "the built-in defaults".to_string(),
    };
    let sc = models
        .scenario
        .validate()
        .with_context(|| format!("invalid scenario in {scenario_from}"))
        .code(Code::BadInput)?;
    let sc = args.disturbance.apply(&sc)?;
    set_threads(args.threads)?;
    if args.suite.is_some() {
        return run_suite(&args, &sc, &models);
    }
    let n = args.swings.unwrap_or(models.scenario.test_swings);
    let seed = args.seed.unwrap_or(models.scenario.test_seed);
    let ics = sample_initial_conditions(&sc, n, seed);
    let names: &[&str] = match LogMode::from(args.log) {
        LogMode::None => &["eval.json"],
        _ => &["eval.json", "eval.mcap"],
    };
    let dir = out_dir(&args, names)?;
    let (json, mcap) = (dir.join("eval.json"), dir.join("eval.mcap"));
    let mut files = vec![
        ("--out", json.as_path(), true),
        ("--out", mcap.as_path(), true),
    ];
    for (flag, path) in [
        ("--model", &args.model),
        ("--hip", &args.hip),
        ("--knee", &args.knee),
        ("--config", &args.config),
    ] {
        if let Some(p) = path {
            files.push((flag, p.as_path(), false));
        }
    }
    distinct_files(&files)?;
    let created = create_out_dir(&dir)?;
    let progress = Progress::new(args.quiet);
    let guard = args.disturbance.guard()?;
    let report = match evaluate_into(
        &dir,
        &sc,
        &models,
        &guard,
        &ics,
        &progress,
        Some(args.force),
        args.log.into(),
    ) {
        Ok(r) => r,
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(&dir);
            }
            return Err(e);
        }
    };
    interrupt::keep(&dir);
    if args.json {
        let summary = serde_json::json!({
            "swings": report.swings.len(),
            "seed": seed,
            "target": report.target,
            "learned": report.learned,
            "imitation": report.imitation,
            "fit": report.fit,
            "model_hash": models.content_hash(),
            "eval_json": json,
            "eval_mcap": mcap,
        });
        super::outln!("{summary}");
        return Ok(ExitCode::SUCCESS);
    }
    print_table(&report, &json);
    match LogMode::from(args.log) {
        LogMode::None => super::outln!("wrote {}", json.display()),
        _ => super::outln!(
            "wrote {} and {} ({})",
            json.display(),
            mcap.display(),
            file_size(&mcap)
        ),
    }
    Ok(ExitCode::SUCCESS)
}

/// `grp eval --suite robustness`.
fn run_suite(args: &Args, sc: &Scenario, models: &ModelPair) -> Result<ExitCode, Failure> {
    use grp_jobs::robustness::{run_suite, standard_grid};
    if let Some(flag) = args.disturbance.first_given() {
        return Err(usage(format!(
            "{flag} cannot be used with --suite robustness, which sets its own disturbances \
             (--disturbance-seed and the guard flags can)"
        )));
    }
    let n = args.swings.unwrap_or(SUITE_SWINGS);
    let seed = args.seed.unwrap_or(models.scenario.test_seed);
    let names = [
        "robustness.json",
        "robustness.md",
        "robustness.svg",
        "robustness.png",
    ];
    let dir = out_dir(args, &names)?;
    let (json, md) = (dir.join("robustness.json"), dir.join("robustness.md"));
    let figs = [dir.join("robustness.svg"), dir.join("robustness.png")];
    for p in [&json, &md].into_iter().chain(&figs) {
        output::check_absent(p, args.force).code(Code::Output)?;
    }
    create_out_dir(&dir)?;
    let guard = args.disturbance.guard()?;
    // The baseline learns from the swings the model learned from: the model's training set.
    let demos =
        grp_jobs::jobs::Demonstrations::generate(sc, &sc.training_set()).code(Code::Failed)?;
    let bc = grp_jobs::baseline::LinearBc::fit(&demos).code(Code::Failed)?;
    let grid = standard_grid(sc.disturbance().seed);
    let ics = sample_initial_conditions(sc, n, seed);
    let progress = Progress::new(args.quiet);
    let bar = progress.bar("conditions", grid.len() as u64);
    let nominal = sc
        .with_disturbance(swingleg_sim::DisturbanceConfig::default())
        .code(Code::BadInput)?;
    let report = run_suite(
        &nominal,
        &models.hip,
        &models.knee,
        &guard,
        &bc,
        &grid,
        &ics,
        seed,
        |i| bar.set_position(i as u64),
    )
    .code(Code::Failed)?;
    bar.finish();
    let text = serde_json::to_string_pretty(&report).expect("serialises") + "\n";
    output::write_file(&json, text.as_bytes(), args.force).code(Code::Output)?;
    let table = report.markdown();
    output::write_file(&md, table.as_bytes(), args.force).code(Code::Output)?;
    report.figure(&dir.join("robustness")).code(Code::Output)?;
    interrupt::keep(&dir);
    super::out!("{table}");
    super::outln!(
        "wrote {}, {} and {}",
        json.display(),
        md.display(),
        figs.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(ExitCode::SUCCESS)
}
