//! `grp bench`: speed of the kernels on this machine (see [`grp_jobs::bench`]).

use std::path::PathBuf;
use std::process::ExitCode;

use grp_jobs::bench::{self, Budget};

use super::{Code, Failure, WithCode, usage};

/// Options of `grp bench`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  grp bench\n  grp bench --json --threads 2 > bench.json")]
pub struct Args {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Threads for the parallel numbers (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Tiny budget for smoke tests: the numbers are noisy.
    #[arg(long, hide = true)]
    pub quick: bool,
    /// Write inputs and Rust results for benches/numpy_ref.py to FILE.json, then exit.
    #[arg(long, hide = true, value_name = "FILE.json")]
    pub dump_reference: Option<PathBuf>,
}

/// Runs `grp bench`.
pub fn run(args: Args) -> Result<ExitCode, Failure> {
    if let Some(path) = &args.dump_reference {
        let dump = bench::reference_dump().code(Code::Failed)?;
        // Replaced on each run (a scratch file of benches/numpy_ref.py), but never half-written.
        grp_jobs::output::write_atomic(path, dump.to_string().as_bytes()).code(Code::Output)?;
        return Ok(ExitCode::SUCCESS);
    }
    let threads = match args.threads {
        Some(0) => return Err(usage("--threads must be at least 1")),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let budget = if args.quick {
        Budget::quick()
    } else {
        Budget::standard()
    };
    if !args.json {
        eprintln!("measuring (about 20 s; other load on the machine inflates the numbers)...");
    }
    let report = bench::run(&budget, threads).code(Code::Failed)?;
    if args.json {
        let text = serde_json::to_string(&report).code(Code::Failed)?;
        println!("{text}");
    } else {
        print!("{}", report.table());
    }
    Ok(ExitCode::SUCCESS)
}
