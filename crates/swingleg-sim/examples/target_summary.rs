//! Runs the target controller on the default training and test sets and prints one line:
//! `train: <summary> | test: <summary>`.

use swingleg_sim::{Scenario, Summary, Swing, TargetController, rollout_batch};

fn run(sc: &Scenario, ics: &[swingleg_sim::InitialCondition]) -> Summary {
    let swings: Vec<Swing> = rollout_batch(sc, ics, |_| TargetController::new(sc))
        .into_iter()
        .collect::<Result<_, _>>()
        .expect("target controller swings");
    Summary::of(&swings)
}

fn main() {
    let sc = Scenario::default();
    let train = run(&sc, &sc.training_set());
    let test = run(&sc, &sc.test_set());
    println!("train: {train} | test: {test}");
}
