//! `grp completions SHELL` and `grp man [SUBCOMMAND]`: generated from the clap definitions, so
//! they list exactly the flags of this build.

use std::process::ExitCode;

use clap::CommandFactory;
use clap_complete::Shell;

use super::{Cli, Code, Failure, WithCode, usage};

/// Options of `grp completions`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Examples (bash, zsh with fpath+=~/.zfunc before compinit, fish):
  mkdir -p ~/.local/share/bash-completion/completions && grp completions bash > ~/.local/share/bash-completion/completions/grp
  mkdir -p ~/.zfunc && grp completions zsh > ~/.zfunc/_grp
  mkdir -p ~/.config/fish/completions && grp completions fish > ~/.config/fish/completions/grp.fish

In PowerShell: grp completions powershell | Out-String | Invoke-Expression")]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Options of `grp man`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  grp man > grp.1 && man ./grp.1\n  grp man train | man -l -")]
pub struct ManArgs {
    /// A subcommand (e.g. `train`): its page (grp-train(1)) instead of grp(1).
    pub subcommand: Option<String>,
}

/// Writes `bytes` to stdout; a closed stdout is not an error of the job (see `outln!`).
fn emit(bytes: &[u8]) {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(bytes);
    let _ = out.flush();
}

/// Runs `grp completions`.
pub fn completions(args: CompletionsArgs) -> Result<ExitCode, Failure> {
    let mut buf = Vec::new();
    clap_complete::generate(args.shell, &mut Cli::command(), "grp", &mut buf);
    emit(&buf);
    Ok(ExitCode::SUCCESS)
}

/// Runs `grp man`.
pub fn man(args: ManArgs) -> Result<ExitCode, Failure> {
    let mut cmd = Cli::command();
    cmd.build();
    let page = match &args.subcommand {
        None => cmd,
        Some(name) => {
            let Some(sub) = cmd.find_subcommand(name) else {
                let names: Vec<&str> = cmd
                    .get_subcommands()
                    .map(clap::Command::get_name)
                    .filter(|n| *n != "help")
                    .collect();
                return Err(usage(format!(
                    "grp man: no subcommand {name:?}; choose one of {}",
                    names.join(", ")
                )));
            };
            // The page's name is grp-<subcommand>, as the generator names the pages it links
            // (one short string leaked by a process that prints one page and exits).
            let title: &'static str = Box::leak(format!("grp-{}", sub.get_name()).into_boxed_str());
            sub.clone().name(title).version(env!("CARGO_PKG_VERSION"))
        }
    };
    let mut buf = Vec::new();
    clap_mangen::Man::new(page)
        .render(&mut buf)
        .code(Code::Output)?;
    emit(&buf);
    Ok(ExitCode::SUCCESS)
}
