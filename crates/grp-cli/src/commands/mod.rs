//! One module per subcommand, each with an `Args` struct and a `run` function.

pub mod bench;
pub mod disturbance;
pub mod eval;
pub mod fit;
pub mod inspect;
pub mod interrupt;
pub mod models;
mod progress;
pub mod reproduce;
mod run_flags;
pub mod shell;
pub mod simulate;
pub mod sweep;
pub mod train;
mod train_progress;

use std::path::Path;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
pub use run_flags::{RunFlags, episodes_help, out_default, run_config};

/// `println!` that never panics: results go to stdout, but a closed stdout (`grp … | head`)
/// must not abort a job whose real output is its files, so write errors are ignored.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// `print!` that never panics (see [`outln!`]).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut lock = std::io::stdout().lock();
        let _ = write!(lock, $($arg)*);
        let _ = lock.flush();
    }};
}

/// `eprintln!` that never panics (see [`outln!`]).
macro_rules! eoutln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

pub(crate) use {eoutln, out, outln};

/// Exit codes (also documented in the README and in `grp --help`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Code {
    /// 1: the job itself failed (a learner diverged, a simulation failed).
    Failed = 1,
    /// 2: bad command-line usage or flag values (also clap's own code).
    Usage = 2,
    /// 3: an input file is invalid (config, model, MCAP).
    BadInput = 3,
    /// 4: an output could not be written or already exists.
    Output = 4,
    /// 130: interrupted by Ctrl-C (or SIGTERM / SIGHUP); what was kept is reported.
    Interrupted = 130,
}

impl From<Code> for ExitCode {
    fn from(c: Code) -> ExitCode {
        ExitCode::from(c as u8)
    }
}

/// An error with the exit code it maps to.
#[derive(Debug)]
pub struct Failure {
    /// The exit code.
    pub code: Code,
    /// What went wrong, with context.
    pub error: anyhow::Error,
}

/// Attaches an exit code to any error.
pub trait WithCode<T> {
    /// Maps the error to a [`Failure`] with `code`.
    fn code(self, code: Code) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> WithCode<T> for Result<T, E> {
    fn code(self, code: Code) -> Result<T, Failure> {
        self.map_err(|e| Failure {
            code,
            error: e.into(),
        })
    }
}

/// A usage error with a message.
pub fn usage(msg: impl std::fmt::Display) -> Failure {
    Failure {
        code: Code::Usage,
        error: anyhow::anyhow!("{msg}"),
    }
}

const AFTER_HELP: &str = "\
Exit codes:
  0    success
  1    the job failed (a learner diverged, a simulation failed)
  2    bad usage or flag values
  3    an input file is invalid (config, model, MCAP)
  4    an output exists (use --force) or could not be written
  130  interrupted (Ctrl-C, SIGTERM, SIGHUP); what was kept is reported

Examples:
  grp train --out runs/default
  grp eval --model runs/default/model.json --json --quiet
  grp simulate --alpha-tgt-deg 70 --hip-velocity-rad-s -2 --knee-velocity-rad-s -4 --out target.mcap
  grp inspect runs/default/train.mcap
  grp reproduce --out runs/reproduce
  grp sweep --set knee.mu=3e-3,1e-2 --set seed=1,2,3 --out runs/sweep
  grp fit --demos demos.csv --obs x --act a --episode run --out runs/fit
  grp man train | man -l -";

/// Train, evaluate, simulate and inspect GRP swing-leg controllers.
#[derive(Debug, Parser)]
#[command(name = "grp", version, about, after_help = AFTER_HELP)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Train a hip and a knee GRP model on the target controller's swings, then evaluate them.
    Train(train::Args),
    /// Evaluate a trained model in closed loop against the target controller.
    Eval(eval::Args),
    /// Simulate one swing with the target controller or a trained model.
    Simulate(simulate::Args),
    /// Summarise and check an MCAP log written by grp.
    Inspect(inspect::Args),
    /// Fit a GRP model to anyone's demonstrations (CSV, Parquet, NPZ or MCAP).
    Fit(fit::Args),
    /// Run every experiment of the paper and write a report with figures.
    Reproduce(reproduce::Args),
    /// Train and score every cell of a grid of config overrides, in parallel.
    Sweep(sweep::Args),
    /// Measure the speed of the kernels on this machine.
    Bench(bench::Args),
    /// Print a shell completion script (bash, zsh, fish, powershell or elvish).
    Completions(shell::CompletionsArgs),
    /// Print the manual page (roff) of grp or of one subcommand.
    Man(shell::ManArgs),
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<ExitCode, Failure> {
    let result = match cli.command {
        Command::Train(a) => train::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Reproduce(a) => reproduce::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Completions(a) => shell::completions(a),
        Command::Man(a) => shell::man(a),
    };
    // A signal handler that is removing the staging files (and then exits with 130) may have
    // made the job fail; its exit, not that error, is the outcome.
    interrupt::wait_if_exiting();
    result
}

/// Refuses two outputs that are the same file, and an input that is also an output (it would
/// be overwritten by the result): `paths` are `(flag, path, is_output)`. Exit 2.
pub fn distinct_files(paths: &[(&str, &Path, bool)]) -> Result<(), Failure> {
    for (i, (fa, a, out_a)) in paths.iter().enumerate() {
        for (fb, b, out_b) in &paths[i + 1..] {
            if !(*out_a || *out_b) || !grp_jobs::output::same_file(a, b) {
                continue;
            }
            let (what, fix) = if *out_a && *out_b {
                ("two outputs", "give each output its own file")
            } else {
                (
                    "an input and an output: the input would be overwritten",
                    "write the output elsewhere",
                )
            };
            return Err(usage(format!(
                "{fa} {} and {fb} {} are the same file ({what}); {fix}",
                a.display(),
                b.display()
            )));
        }
    }
    Ok(())
}

/// Configures rayon's global pool (`--threads`; 0 or absent = all cores).
pub fn set_threads(threads: Option<usize>) -> Result<(), Failure> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .code(Code::Usage)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exit codes of [`Code`] (and 0), read back from `grp --help` and from the README's
    /// table: the three places that state them say the same.
    #[test]
    fn the_exit_codes_are_the_same_in_the_enum_the_help_and_the_readme() {
        let variants = [
            Code::Failed,
            Code::Usage,
            Code::BadInput,
            Code::Output,
            Code::Interrupted,
        ];
        // A new variant makes this match non-exhaustive: add it to `variants` too.
        for c in variants {
            match c {
                Code::Failed | Code::Usage | Code::BadInput | Code::Output | Code::Interrupted => {}
            }
        }
        let mut want: Vec<u8> = variants.iter().map(|c| *c as u8).collect();
        want.insert(0, 0);
        let help: Vec<u8> = AFTER_HELP
            .lines()
            .skip_while(|l| *l != "Exit codes:")
            .skip(1)
            .take_while(|l| !l.trim().is_empty())
            .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(help, want, "grp --help");
        let readme = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"),
        )
        .unwrap();
        let table: Vec<u8> = readme
            .lines()
            .skip_while(|l| !l.starts_with("## Exit codes of `grp`"))
            .skip(1)
            .take_while(|l| !l.starts_with("## "))
            .filter_map(|l| l.strip_prefix("| ")?.split(' ').next()?.parse().ok())
            .collect();
        assert_eq!(table, want, "README.md");
    }
}
