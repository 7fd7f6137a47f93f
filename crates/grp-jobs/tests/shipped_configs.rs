//! Every run config the repository ships in `configs/` runs `grp train`'s job to completion:
//! both learners for all their episodes, then the closed-loop evaluation on the test swings.
//! A file named `*-diverges.toml` is the exception by name: its header must say that it is
//! expected to fail (it documents a divergence, and reaching it takes hundreds of episodes).

use std::path::{Path, PathBuf};
use std::time::Instant;

use grp_jobs::config::RunConfig;
use grp_jobs::jobs::{Demonstrations, evaluate, train_pair};

fn shipped_configs() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no configs in {}", dir.display());
    files
}

fn expected_to_fail(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.ends_with("-diverges.toml"))
}

fn load(path: &Path) -> RunConfig {
    let text = std::fs::read_to_string(path).unwrap();
    RunConfig::from_toml(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_shipped_config_parses_and_a_diverging_one_says_so() {
    for path in shipped_configs() {
        load(&path).validate().unwrap();
        if expected_to_fail(&path) {
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(
                text.lines()
                    .next()
                    .unwrap_or("")
                    .contains("EXPECTED TO FAIL"),
                "{}: a *-diverges.toml must open with `# EXPECTED TO FAIL`",
                path.display()
            );
        }
    }
}

#[test]
fn every_shipped_config_trains_and_evaluates_to_completion() {
    let mut ran = 0;
    for path in shipped_configs()
        .into_iter()
        .filter(|p| !expected_to_fail(p))
    {
        let started = Instant::now();
        let mut cfg = load(&path);
        if cfg.demonstrations.pushed_copies > 0 {
            // A recipe on the full pipeline with twice the demonstrations: its full-size run is
            // measured in docs/disturbances.md; here it runs to completion at a small size.
            cfg.scenario.train_swings = 6;
            cfg.hip.episodes = 60;
            cfg.knee.episodes = 60;
            cfg.hip.split_refit_episodes = 30;
            cfg.knee.split_refit_episodes = 30;
            cfg.switch_choice.angles = 8;
        }
        let run = cfg.validate().unwrap();
        let demos = Demonstrations::for_run(&run).unwrap();
        if run.config.demonstrations.pushed_copies > 0 {
            assert!(
                demos.swings.len() > run.scenario.training_set().len(),
                "{}: the pushed copies are trained on",
                path.display()
            );
        }
        let trained = train_pair(&run, &demos, &|_, _| std::ops::ControlFlow::Continue(()))
            .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
        assert!(!trained.stopped_early, "{}", path.display());
        assert_eq!(
            trained.hip_history.len(),
            run.hip.episodes,
            "{}",
            path.display()
        );
        assert_eq!(
            trained.knee_history.len(),
            run.knee.episodes,
            "{}",
            path.display()
        );
        let m = &trained.models;
        evaluate(&run.scenario, &m.hip, &m.knee, &run.scenario.test_set())
            .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
        eprintln!(
            "{}: {:.1} s",
            path.display(),
            started.elapsed().as_secs_f64()
        );
        ran += 1;
    }
    assert!(ran > 0, "no config was run");
}
