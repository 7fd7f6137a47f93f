//! `grp inspect`: what an MCAP log holds, and whether it is intact.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use grp_cli::mcaplog;

use super::{Code, Failure, WithCode};

/// Options of `grp inspect`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Example:\n  grp inspect runs/default/train.mcap")]
pub struct Args {
    /// The MCAP file.
    pub file: PathBuf,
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
    crate::out!("{report}");
    Ok(ExitCode::SUCCESS)
}
