//! The run flags `grp train`, `grp reproduce` and `grp sweep` share (`--config --out --force
//! --seed --threads --episodes`), flattened into each command's `Args`, and the one place a
//! run's configuration is resolved: built-in defaults ← the `--config` TOML ← the flags.
//!
//! Each command sets the default of `--out` (its own directory name) and may reword a flag's
//! help for what it means there, with `mut_arg` on its `Args`; the spelling, value names and
//! checks are the same everywhere.

use std::path::{Path, PathBuf};

use anyhow::Context;
use grp_jobs::config::RunConfig;

use super::{Code, Failure, WithCode, usage};

/// The flags of a run (see the module docs).
#[derive(Debug, clap::Args)]
pub struct RunFlags {
    /// A TOML run configuration (as written to DIR/config.toml by a previous run); built-in
    /// defaults when absent. The flags override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Output directory (must not exist, unless --force).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace an existing output directory.
    #[arg(long)]
    pub force: bool,
    #[arg(long, help = seed_help())]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    #[arg(long, value_name = "N", help = episodes_help("both learners"))]
    pub episodes: Option<usize>,
}

impl RunFlags {
    /// Refuses `--threads 0` and `--episodes 0` (exit 2), before anything is read.
    pub fn check(&self) -> Result<(), Failure> {
        for (flag, v) in [("--threads", self.threads), ("--episodes", self.episodes)] {
            if v == Some(0) {
                return Err(usage(format!("{flag} must be at least 1")));
            }
        }
        Ok(())
    }

    /// The run configuration: [`run_config`] of `--config`, `--seed` and `--episodes`.
    pub fn resolve(&self) -> Result<RunConfig, Failure> {
        run_config(self.config.as_deref(), self.seed, self.episodes)
    }
}

/// For `mut_arg("out", out_default(DIR))`: the command's default output directory.
pub fn out_default(dir: &'static str) -> impl FnOnce(clap::Arg) -> clap::Arg {
    move |a| a.required(false).default_value(dir)
}

/// Help of `--seed` of the training commands, with the built-in default.
pub fn seed_help() -> String {
    format!(
        "Master seed of the learners (initial weights, episode order) [default: the config's; \
         {} without --config]",
        grp_jobs::config::DEFAULT_SEED
    )
}

/// Help of `--episodes` of the training commands, with the built-in default.
pub fn episodes_help(whose: &str) -> String {
    format!(
        "Training episodes of {whose} [default: the config's; {} without --config]",
        RunConfig::default().hip.episodes
    )
}

/// The run configuration of `--config FILE` (built-in defaults without it), with the flags
/// every training command shares laid over it: `--seed` and `--episodes` (both learners).
/// An unreadable or invalid file is exit 3.
pub fn run_config(
    path: Option<&Path>,
    seed: Option<u64>,
    episodes: Option<usize>,
) -> Result<RunConfig, Failure> {
    let mut cfg = match path {
        None => RunConfig::default(),
        Some(path) => {
            let text = grp_jobs::input::read_text(path, grp_jobs::input::Kind::Config)
                .code(Code::BadInput)?;
            RunConfig::from_toml(&text)
                .with_context(|| format!("invalid config {}", path.display()))
                .code(Code::BadInput)?
        }
    };
    if let Some(s) = seed {
        cfg.seed = s;
    }
    if let Some(n) = episodes {
        cfg.hip.episodes = n;
        cfg.knee.episodes = n;
    }
    Ok(cfg)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use clap::Parser;

    use super::super::{Cli, Command};
    use super::RunFlags;

    fn flags(args: &[&str]) -> RunFlags {
        let cli = Cli::try_parse_from(std::iter::once("grp").chain(args.iter().copied()))
            .unwrap_or_else(|e| panic!("{args:?}: {e}"));
        match cli.command {
            Command::Train(a) => a.run,
            Command::Reproduce(a) => a.run,
            Command::Sweep(a) => a.run,
            other => panic!("not a run command: {other:?}"),
        }
    }

    #[test]
    fn each_command_has_its_own_out_default_and_the_same_flags() {
        for (cmd, dir) in [
            ("train", "grp-out"),
            ("reproduce", "grp-reproduce"),
            ("sweep", "grp-sweep"),
        ] {
            let extra: &[&str] = if cmd == "sweep" {
                &["--set", "seed=1,2"]
            } else {
                &[]
            };
            let f = flags(&[&[cmd], extra].concat());
            assert_eq!(f.out, Path::new(dir), "{cmd}");
            assert!(!f.force && f.config.is_none() && f.seed.is_none(), "{cmd}");
            let f = flags(
                &[
                    &[cmd, "--out", "o", "--force", "--seed", "9"][..],
                    &["--threads", "2", "--episodes", "3", "--config", "c.toml"],
                    extra,
                ]
                .concat(),
            );
            assert_eq!(
                (f.out.as_path(), f.force, f.seed, f.threads, f.episodes),
                (Path::new("o"), true, Some(9), Some(2), Some(3)),
                "{cmd}"
            );
            assert_eq!(f.config.as_deref(), Some(Path::new("c.toml")), "{cmd}");
        }
    }

    #[test]
    fn flags_override_the_defaults_and_zero_counts_are_refused() {
        let cfg = flags(&["train", "--seed", "7", "--episodes", "4"])
            .resolve()
            .unwrap();
        assert_eq!((cfg.seed, cfg.hip.episodes, cfg.knee.episodes), (7, 4, 4));
        let cfg = flags(&["train"]).resolve().unwrap();
        assert_eq!(cfg, grp_jobs::config::RunConfig::default());
        for flag in ["--threads", "--episodes"] {
            let err = flags(&["reproduce", flag, "0"]).check().unwrap_err();
            assert_eq!(err.code, super::Code::Usage);
            assert_eq!(err.error.to_string(), format!("{flag} must be at least 1"));
        }
    }
}
