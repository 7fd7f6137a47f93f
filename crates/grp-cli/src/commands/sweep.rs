//! `grp sweep`: every cell of a grid of config overrides, trained and scored in parallel
//! (`grp_jobs::sweep`), into a staged sweep directory.
//!
//! The directory is assembled in a staging directory beside `--out` and moved into place when
//! the sweep ends — complete, or interrupted with the cells that finished. `results.jsonl` gets
//! a line, synced, as each cell finishes (and is rewritten in cell order at the end), so the
//! staging of a killed sweep holds its finished cells: `--resume` takes it over, and a run
//! without `--resume` refuses to discard it unless `--force`. Otherwise `--resume` starts from a
//! copy of the existing sweep directory (hard links, and a new `results.jsonl`), runs the cells
//! it lacks and swaps the result in, so the old directory stays whole until the new one is.
//! A resume holds the locks of the directory and of its staging: a second one is refused.

use std::collections::BTreeSet;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, anyhow};
use grp_jobs::output::{self, OutputError};
use grp_jobs::sweep::{
    self, BASE_FILE, CELLS_DIR, GRID_FILE, Plan, RESULTS_FILE, Row, SUMMARY_FILE,
};

use super::progress::Progress;
use super::{Code, Failure, RunFlags, WithCode, interrupt, out_default, usage};

/// Options of `grp sweep`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  grp sweep --set knee.mu=1e-4,3e-4 --set seed=1,2,3 --out runs/sweep-mu\n  \
     printf 'seed = [1, 2]\\n[knee]\\nmu = [3e-3, 1e-2]\\n' > grid.toml\n  \
     grp sweep --grid grid.toml --config runs/default/config.toml --episodes 200 --out runs/sweep-grid\n  \
     grp sweep --set knee.mu=1e-4,3e-4 --set seed=1,2,3 --out runs/sweep-mu --resume",
    mut_arg("config", |a| a.help(
        "The base run configuration the overrides are laid over (default: the built-in one)"
    )),
    mut_arg("out", |a| out_default("grp-sweep")(a)
        .help("Output directory (must not exist, unless --force or --resume)")),
    mut_arg("seed", |a| a.help(format!(
        "Master seed of the base configuration (a swept `seed` replaces it) [default: the \
         config's; {} without --config]",
        grp_jobs::config::DEFAULT_SEED
    ))),
    mut_arg("threads", |a| a.help(
        "Cells run at once, one per thread (default: all cores). Results do not depend on it"
    )),
    mut_arg("episodes", |a| a.help(
        "Training episodes of both learners in every cell (before the grid's overrides)"
    ))
)]
pub struct Args {
    /// A swept key of config.toml and its values, e.g. `knee.mu=1e-4,3e-4` or `seed=1,2,3`
    /// (repeatable; `hip.mu+knee.mu=…` sets both keys to each value). Values are TOML
    /// (`1e-4`, `3`, `true`) or bare words (`softmax`). The sweep is the Cartesian product.
    #[arg(long = "set", value_name = "KEY=V1,V2,…")]
    pub set: Vec<String>,
    /// A TOML table of lists (`seed = [1, 2]`, `[knee]` `mu = [1e-4, 3e-4]`), swept with the
    /// --set keys.
    #[arg(long, value_name = "FILE.toml")]
    pub grid: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunFlags,
    /// Continue the sweep in DIR, or the one a killed run left beside it (same grid, base and
    /// --episodes): finished cells are kept and skipped.
    #[arg(long)]
    pub resume: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

fn bad_input(msg: impl std::fmt::Display) -> Failure {
    Failure {
        code: Code::BadInput,
        error: anyhow!("{msg}"),
    }
}

/// The plan of the command line: base, --episodes, --grid and --set, validated (exit 3).
fn resolve(args: &Args) -> Result<Plan, Failure> {
    let base = args.run.resolve()?;
    if args.run.config.is_some() {
        base.validate()
            .with_context(|| {
                format!(
                    "invalid config {} (or --seed, --episodes)",
                    args.run
                        .config
                        .as_deref()
                        .unwrap_or(Path::new(""))
                        .display()
                )
            })
            .code(Code::BadInput)?;
    }
    let mut axes = Vec::new();
    if let Some(path) = &args.grid {
        let text = fs::read_to_string(path)
            .with_context(|| format!("cannot read grid {}", path.display()))
            .code(Code::BadInput)?;
        axes.extend(
            sweep::parse_grid_toml(&text, &format!("grid {}", path.display()))
                .code(Code::BadInput)?,
        );
    }
    for s in &args.set {
        axes.push(sweep::parse_set(s).map_err(|e| usage(e.to_string()))?);
    }
    if axes.is_empty() {
        return Err(usage(
            "nothing to sweep: give at least one --set KEY=V1,V2,… or a --grid FILE.toml",
        ));
    }
    let plan = sweep::plan(&base, axes)
        .context("invalid sweep (nothing was run)")
        .code(Code::BadInput)?;
    for note in &plan.notes {
        eprintln!("note: {note}");
    }
    Ok(plan)
}

/// Hard-links (or copies) the tree `from` into the new directory `to`, all but `skip` (the
/// results file, which the resume writes anew: appending to a hard link would write into the
/// old directory). Every other file of the copy is only ever replaced by a rename, never
/// written in place, so the old directory keeps its contents.
fn link_tree(from: &Path, to: &Path, skip: Option<&str>) -> std::io::Result<()> {
    for e in fs::read_dir(from)? {
        let e = e?;
        if skip.is_some_and(|n| e.file_name() == n) {
            continue;
        }
        let (src, dst) = (e.path(), to.join(e.file_name()));
        let t = e.file_type()?;
        if t.is_dir() {
            fs::create_dir(&dst)?;
            link_tree(&src, &dst, None)?;
        } else if t.is_file() && fs::hard_link(&src, &dst).is_err() {
            fs::copy(&src, &dst)?;
        }
    }
    Ok(())
}

/// How many result lines a sweep directory (or a killed sweep's staging) holds, for messages.
fn count_rows(dir: &Path) -> usize {
    fs::read_to_string(dir.join(RESULTS_FILE))
        .map(|t| t.lines().filter(|l| !l.trim().is_empty()).count())
        .unwrap_or(0)
}

/// Whether the cell directory holds what its row says: `config.toml`, and when the row has a
/// model hash, a `model.json` that loads and has that hash.
fn cell_is_whole(cell_dir: &Path, row: &Row) -> bool {
    if !cell_dir.join("config.toml").is_file() {
        return false;
    }
    let Some(hash) = &row.model_hash else {
        return true;
    };
    grp_jobs::input::read_text(&cell_dir.join("model.json"), grp_jobs::input::Kind::Model)
        .ok()
        .and_then(|text| grp_jobs::model_file::ModelPair::from_json(&text).ok())
        .is_some_and(|m| &m.content_hash() == hash)
}

/// The finished rows of the sweep directory to resume (`--resume`), after checking that it
/// holds the same sweep. Only rows whose cell directory exists are kept.
fn previous_rows(dir: &Path, plan: &Plan) -> Result<Vec<(String, Row)>, Failure> {
    let grid_path = dir.join(GRID_FILE);
    let (Ok(grid), Ok(base)) = (
        fs::read_to_string(&grid_path),
        fs::read_to_string(dir.join(BASE_FILE)),
    ) else {
        return Err(usage(format!(
            "--resume: {} is not a sweep directory (no {GRID_FILE} and {BASE_FILE}); resume the \
             directory of an interrupted `grp sweep`, or drop --resume",
            dir.display()
        )));
    };
    let mismatch = |what: &str| {
        usage(format!(
            "--resume: {} holds a sweep with another {what}; give the --set, --grid, --config, \
             --seed and --episodes it was started with (its {GRID_FILE} and {BASE_FILE}), or \
             another --out",
            dir.display()
        ))
    };
    let same_grid = sweep::parse_grid_toml(&grid, GRID_FILE)
        .ok()
        .and_then(|axes| sweep::plan(&plan.base, axes).ok())
        .is_some_and(|p| p.axes == plan.axes);
    if !same_grid {
        return Err(mismatch("grid"));
    }
    if grp_jobs::config::RunConfig::from_toml(&base).ok().as_ref() != Some(&plan.base) {
        return Err(mismatch("base configuration"));
    }
    let results = dir.join(RESULTS_FILE);
    let text = match fs::read_to_string(&results) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => {
            return Err(bad_input(format!("cannot read {}: {e}", results.display())));
        }
    };
    // A last line without its newline is a write cut short (a full disk, a killed run): its
    // cell runs again.
    let complete = match text.rfind('\n') {
        Some(i) if i + 1 < text.len() => &text[..=i],
        None if !text.is_empty() => "",
        _ => &text,
    };
    let rows = sweep::read_results(complete, &results.display().to_string()).map_err(bad_input)?;
    let ids: BTreeSet<&str> = plan.cells.iter().map(|c| c.id.as_str()).collect();
    let mut seen = BTreeSet::new();
    Ok(rows
        .into_iter()
        .filter(|(_, r)| {
            ids.contains(r.cell.as_str())
                && cell_is_whole(&dir.join(CELLS_DIR).join(&r.cell), r)
                && seen.insert(r.cell.clone())
        })
        .collect())
}

/// Runs `grp sweep`.
pub fn run(args: Args) -> Result<ExitCode, Failure> {
    args.run.check()?;
    if args.run.force && args.resume {
        return Err(usage(
            "--force replaces DIR and --resume continues it; give one of them",
        ));
    }
    let plan = resolve(&args)?;
    let threads = args
        .run
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));

    let target = args.run.out.as_path();
    // Checked before this process takes any staging's lock (it would see its own).
    if args.resume
        && let Some(live) = output::live_staging(target)
            .into_iter()
            .find(|p| p.is_dir())
    {
        return Err(Failure {
            code: Code::Output,
            error: anyhow!(
                "--resume: another grp sweep is writing {} (its staging {} is locked by a \
                 running process); wait for it to end, or choose another --out",
                target.display(),
                live.display()
            ),
        });
    }
    // What a killed sweep into --out left (its staging, which no live run holds): kept for
    // --resume, never removed unasked.
    let mut abandoned: Vec<(PathBuf, fs::File)> = output::abandoned_staging(target)
        .into_iter()
        .filter(|(p, _)| p.is_dir() && p.join(GRID_FILE).is_file())
        .collect();
    // The directory this run starts from, with its finished rows: a killed sweep's staging,
    // taken over, or the existing sweep directory, copied.
    let mut adopted: Option<(PathBuf, fs::File)> = None;
    let mut _dir_lock = None;
    let previous = if args.resume {
        if target.is_dir() {
            // Two resumes of one directory exclude each other by its lock.
            _dir_lock = match output::try_hold(target) {
                Ok(lock) => Some(lock),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    return Err(Failure {
                        code: Code::Output,
                        error: anyhow!(
                            "--resume: another grp sweep is resuming {} (it holds its lock); \
                             wait for it to end",
                            target.display()
                        ),
                    });
                }
                // A file system without flock: the staging's own lock still tells a live run.
                Err(_) => None,
            };
        }
        // A killed sweep's staging holds at least what it started from: the one of this
        // sweep with the most finished cells is continued.
        let mut best: Option<(usize, Vec<(String, Row)>)> = None;
        let mut first_err = None;
        let mut same = Vec::new();
        for (i, (p, _)) in abandoned.iter().enumerate() {
            match previous_rows(p, &plan) {
                Ok(rows) => {
                    same.push(i);
                    if best.as_ref().is_none_or(|(_, b)| rows.len() > b.len()) {
                        best = Some((i, rows));
                    }
                }
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        match best {
            Some((i, rows)) => {
                // The other killed stagings of this sweep are removed below: a cell only they
                // had is run again (a cell is a pure function of its configuration).
                let mut rest = Vec::new();
                for (j, entry) in std::mem::take(&mut abandoned).into_iter().enumerate() {
                    if j == i {
                        adopted = Some(entry);
                    } else if !same.contains(&j) {
                        rest.push(entry);
                    }
                }
                abandoned = rest;
                rows
            }
            None if target.is_dir() => previous_rows(target, &plan)?,
            None => {
                return Err(first_err.unwrap_or_else(|| {
                    usage(format!(
                        "--resume: {} does not exist (and no killed sweep left its staging \
                         beside it); drop --resume to start the sweep",
                        target.display()
                    ))
                }));
            }
        }
    } else {
        Vec::new()
    };
    // Finished cells a killed sweep left are only discarded with --force.
    if let Some((p, _)) = abandoned.iter().find(|(p, _)| count_rows(p) > 0)
        && !args.run.force
    {
        return Err(Failure {
            code: Code::Output,
            error: anyhow!(
                "a killed grp sweep into {} left {} finished cell(s) in {}; continue it with \
                 the command it was started with and --resume, or pass --force to discard them",
                target.display(),
                count_rows(p),
                p.display()
            ),
        });
    }
    // The others are removed (by the staging below, or here when one is taken over).
    drop(abandoned);
    let replace = args.run.force || (args.resume && target.is_dir());
    let from_dir = args.resume && adopted.is_none();
    let out = match adopted {
        Some((p, lock)) => {
            let out = output::StagingDir::adopt(&p, lock, target, replace).code(Code::Output)?;
            output::clean_stale(target);
            out
        }
        None => {
            let out = output::StagingDir::new(target, replace).code(Code::Output)?;
            // A new sweep's staging goes on a second Ctrl-C; a taken-over one holds the
            // killed run's cells and stays for the next --resume.
            interrupt::remove_on_exit(out.dir());
            out
        }
    };
    interrupt::install_with(
        "\ninterrupt: no new cell starts; stopping after the running cells, which are kept \
         (press Ctrl-C again, or send another SIGTERM, to quit now)",
    );
    let staged = |e: std::io::Error| OutputError::Io {
        path: out.dir().to_path_buf(),
        source: e,
    };
    if from_dir {
        link_tree(target, out.dir(), Some(RESULTS_FILE))
            .map_err(staged)
            .code(Code::Output)?;
    }
    if args.resume {
        // What a finished cell has not: its directory without a line (a cell that was being
        // written when the process was killed) is run again.
        let keep: BTreeSet<&str> = previous.iter().map(|(_, r)| r.cell.as_str()).collect();
        if let Ok(entries) = fs::read_dir(out.path(CELLS_DIR)) {
            for e in entries.flatten() {
                if !keep.contains(e.file_name().to_string_lossy().as_ref()) {
                    let _ = fs::remove_dir_all(e.path());
                }
            }
        }
    }
    output::write_atomic(&out.path(BASE_FILE), plan.base.to_toml().as_bytes())
        .code(Code::Output)?;
    output::write_atomic(
        &out.path(GRID_FILE),
        sweep::grid_toml(&plan.axes).as_bytes(),
    )
    .code(Code::Output)?;
    let cells_dir = out.path(CELLS_DIR);
    fs::create_dir_all(&cells_dir)
        .map_err(staged)
        .code(Code::Output)?;
    // The finished rows, as a new file (never truncating the one they were read from), then
    // one line appended and synced as each cell finishes: a killed run loses no finished cell.
    let results_path = out.path(RESULTS_FILE);
    let kept: String = previous.iter().map(|(l, _)| format!("{l}\n")).collect();
    output::write_atomic(&results_path, kept.as_bytes()).code(Code::Output)?;
    let results = fs::OpenOptions::new()
        .append(true)
        .open(&results_path)
        .map_err(staged)
        .code(Code::Output)?;
    let results = Mutex::new(results);

    let done_ids: BTreeSet<&str> = previous.iter().map(|(_, r)| r.cell.as_str()).collect();
    let todo: Vec<usize> = plan
        .cells
        .iter()
        .filter(|c| !done_ids.contains(c.id.as_str()))
        .map(|c| c.index)
        .collect();
    if !previous.is_empty() {
        eprintln!(
            "resuming {}: {} of {} cells already finished, {} to run",
            args.run.out.display(),
            previous.len(),
            plan.cells.len(),
            todo.len()
        );
    }
    let started = Instant::now();
    let progress = Progress::new(args.quiet);
    let bar = progress.slow_bar("cells", todo.len() as u64);
    let (running, failed, finished) = (
        AtomicUsize::new(0),
        AtomicUsize::new(0),
        AtomicUsize::new(0),
    );
    let message = || {
        let failed = failed.load(Ordering::SeqCst);
        let failed = if failed > 0 {
            format!(", {failed} failed")
        } else {
            String::new()
        };
        format!("done, {} running{failed}", running.load(Ordering::SeqCst))
    };
    bar.set_message(message());
    let new_rows: Mutex<Vec<(String, Row)>> = Mutex::new(Vec::new());
    let write_error: Mutex<Option<OutputError>> = Mutex::new(None);
    let stop = || interrupt::requested() || write_error.lock().map_or(true, |e| e.is_some());
    let on_start = |_: &sweep::Cell| {
        running.fetch_add(1, Ordering::SeqCst);
        bar.set_message(message());
    };
    let on_done = |cell: &sweep::Cell, result: sweep::CellResult| {
        let line = result.row.to_line();
        let written = sweep::write_cell(&cells_dir, cell, &result).and_then(|()| {
            let mut f = results.lock().map_err(|_| OutputError::Io {
                path: results_path.clone(),
                source: std::io::Error::other("a writer panicked"),
            })?;
            // One write of the whole line: a kill leaves it whole or without its newline (a
            // cut line, which --resume runs again), never two halves.
            f.write_all(format!("{line}\n").as_bytes())
                .and_then(|()| f.sync_data())
                .map_err(|source| OutputError::Io {
                    path: results_path.clone(),
                    source,
                })
        });
        match written {
            Ok(()) => {
                if result.row.error.is_some() {
                    failed.fetch_add(1, Ordering::SeqCst);
                }
                if let Ok(mut v) = new_rows.lock() {
                    v.push((line, result.row));
                }
            }
            Err(e) => {
                if let Ok(mut w) = write_error.lock() {
                    w.get_or_insert(e);
                }
            }
        }
        running.fetch_sub(1, Ordering::SeqCst);
        finished.fetch_add(1, Ordering::SeqCst);
        bar.set_position(finished.load(Ordering::SeqCst) as u64);
        bar.set_message(message());
    };
    sweep::run_cells(&plan, &todo, threads, &stop, &on_start, &on_done).code(Code::Usage)?;
    bar.finish();
    if let Some(e) = write_error.into_inner().ok().flatten() {
        return Err(Failure {
            code: Code::Output,
            error: anyhow::Error::new(e).context(format!(
                "cannot write the sweep; nothing was written to {}",
                args.run.out.display()
            )),
        });
    }
    drop(results);
    let interrupted = interrupt::requested();

    // Every row, in cell order; results.jsonl rewritten in that order.
    let mut all = previous;
    all.extend(new_rows.into_inner().unwrap_or_default());
    let order: std::collections::BTreeMap<&str, usize> = plan
        .cells
        .iter()
        .map(|c| (c.id.as_str(), c.index))
        .collect();
    all.sort_by_key(|(_, r)| order.get(r.cell.as_str()).copied().unwrap_or(usize::MAX));
    let text: String = all.iter().map(|(l, _)| format!("{l}\n")).collect();
    output::write_atomic(&results_path, text.as_bytes()).code(Code::Output)?;
    let rows: Vec<Row> = all.into_iter().map(|(_, r)| r).collect();
    let figures = sweep::figures(&plan, &rows, out.dir()).code(Code::Output)?;
    let names: Vec<String> = figures
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    output::write_atomic(
        &out.path(SUMMARY_FILE),
        sweep::summary_md(&plan, &rows, &names, interrupted).as_bytes(),
    )
    .code(Code::Output)?;

    let staging = out.dir().to_path_buf();
    let dir = out.commit().code(Code::Output)?;
    interrupt::keep(&staging);
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    super::outln!(
        "swept {} of {} cells ({} failed) in {:.1} s with {} thread(s)",
        rows.len(),
        plan.cells.len(),
        failed,
        started.elapsed().as_secs_f64(),
        threads.min(todo.len().max(1))
    );
    if let Some(best) = sweep::rank(&rows).first().filter(|r| r.error.is_none()) {
        let v = best.validation.as_ref();
        super::outln!(
            "best on the validation swings: {} ({}): mean error {}°, {} touchdowns; config {}",
            best.cell,
            best.overrides
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", "),
            v.and_then(|s| s.mean_deg)
                .map_or_else(|| "–".into(), |m| format!("{m:.2}")),
            v.map_or(0, |s| s.touchdowns),
            dir.join(CELLS_DIR)
                .join(&best.cell)
                .join("config.toml")
                .display()
        );
    }
    super::outln!("wrote {}", dir.display());
    if interrupted {
        eprintln!(
            "interrupted: kept the {} finished cells of {} in {}; continue with the same \
             command and --resume",
            rows.len(),
            plan.cells.len(),
            dir.display()
        );
        return Ok(Code::Interrupted.into());
    }
    Ok(ExitCode::SUCCESS)
}
