//! `grp inspect`: what an MCAP log holds, and whether it is intact.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use grp_jobs::mcaplog::{self, InspectReport};
use serde_json::{Value, json};

use super::{Code, Failure, WithCode};

/// Options of `grp inspect`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  grp inspect runs/default/train.mcap\n  grp inspect --quiet runs/default/eval.mcap && echo intact"
)]
pub struct Args {
    /// The MCAP file.
    pub file: PathBuf,
    /// Only check the file: print nothing, exit 0 when it is intact and 3 when it is not.
    #[arg(long, short, conflicts_with = "json")]
    pub quiet: bool,
    /// Print the summary as one JSON object on stdout (with the full controller hashes; keys
    /// in the README, "Output for scripts").
    #[arg(long)]
    pub json: bool,
}

/// The report as JSON (see the README's "Output for scripts").
pub fn to_json(r: &InspectReport) -> Value {
    let topics: Vec<Value> = r
        .topics
        .iter()
        .map(|t| {
            json!({
                "topic": t.topic,
                "schema": t.schema_name,
                "messages": t.message_count,
                "first_log_time_ns": t.first_log_time_ns,
                "last_log_time_ns": t.last_log_time_ns,
            })
        })
        .collect();
    let metadata: Vec<Value> = r
        .metadata
        .iter()
        .map(|(name, entries)| json!({ "name": name, "entries": entries }))
        .collect();
    json!({
        "file": r.path,
        "file_size": r.file_size,
        "profile": r.profile,
        "library": r.library,
        "chunks": r.chunk_count,
        "messages": r.message_count,
        "time_range_ns": r.time_range_ns.map(|(a, b)| [a, b]),
        "topics": topics,
        "metadata": metadata,
        "swings": r.swings,
    })
}

/// Runs `grp inspect`.
pub fn run(args: Args) -> Result<ExitCode, Failure> {
    let report = match mcaplog::inspect(&args.file) {
        Ok(r) => r,
        // A file that cannot be read (missing, a directory, no permission) says so itself.
        Err(e @ (mcaplog::LogError::Io { .. } | mcaplog::LogError::Input(_))) => {
            return Err(e).code(Code::BadInput);
        }
        Err(e) => {
            return Err(e)
                .with_context(|| format!("{} is damaged or not a grp log", args.file.display()))
                .code(Code::BadInput);
        }
    };
    if args.json {
        super::outln!("{}", to_json(&report));
    } else if !args.quiet {
        super::out!("{report}");
    }
    Ok(ExitCode::SUCCESS)
}
