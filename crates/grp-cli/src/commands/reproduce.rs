//! `grp reproduce`: every experiment of the paper, a report and figures.

use std::process::ExitCode;

use super::{Failure, usage};

/// Options of `grp reproduce`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `grp reproduce`.
pub fn run(_args: Args) -> Result<ExitCode, Failure> {
    Err(usage("`grp reproduce` is not implemented yet"))
}
