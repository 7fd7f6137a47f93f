//! `grp`: train, evaluate, simulate and inspect GRP swing-leg controllers.

mod commands;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = commands::Cli::parse();
    match commands::run(cli) {
        Ok(code) => code,
        Err(failure) => {
            // Paths inside a staging directory are named by the output the user gave.
            let msg = grp_jobs::output::in_user_terms(&message(&failure.error));
            eprintln!("error: {msg}");
            failure.code.into()
        }
    }
}

/// The error and its causes on one line, skipping causes whose text the previous message
/// already contains (several error types print their source in their own message).
fn message(err: &anyhow::Error) -> String {
    let mut msg = err.to_string();
    for cause in err.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg
}
