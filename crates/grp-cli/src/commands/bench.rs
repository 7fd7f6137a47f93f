//! `grp bench`: speed of the kernels on this machine.

use std::process::ExitCode;

use super::{Failure, usage};

/// Options of `grp bench`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `grp bench`.
pub fn run(_args: Args) -> Result<ExitCode, Failure> {
    Err(usage("`grp bench` is not implemented yet"))
}
