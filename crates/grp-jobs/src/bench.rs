//! Speed of the product's kernels on this machine (`grp bench`).
//!
//! Every number is a median over repeated timed runs after a warm-up, so that one interruption
//! by another process moves it little. Each run repeats the kernel enough times to last at least
//! [`Budget::run_s`] (calibrated by doubling, which doubles as the first warm-up), and results
//! pass through [`std::hint::black_box`] so the compiler cannot drop the work.
//!
//! What is measured (all on the default scenario and learner configurations):
//! - `rk4_step_ns`: time per simulation step of [`rollout`] with the [`TargetController`] —
//!   kinematics, features, the phase machine and torque terms, one RK4 step, the divergence and
//!   touchdown checks and the per-step record, i.e. exactly what a demonstration costs per step —
//!   over the 40 default training swings, single-threaded.
//! - `update_ns["m"]`: one [`Trainer::update`] (n = 8 inputs, m = 1, 3, 5, 7 layers) on the
//!   knee's demonstration samples, in turn.
//! - `train_samples_per_s`: one training episode of the hip (m = 1) and of the knee (m = 3)
//!   learner over the 40 default swings, one after the other on one thread; samples per second of
//!   the pair (each sample updates both learners).
//! - `eval_swings_per_s["1" | "N"]`: [`evaluate`] (target and learned controller from each of
//!   the 20 default test swings, with per-step policy records) on a pool of 1 and of N threads.
//! - `multi_train_samples_per_s["1" | "N"]`: four knee (m = 3) learners of different seeds,
//!   one training episode each (a seed sweep), on 1 and on N threads.
//! - `threads`: N.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::Instant;

use grp_core::{Grp, GrpConfig, Sequence, Trainer, ValidConfig};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use swingleg_sim::{InitialCondition, Scenario, Swing, TargetController, rollout};

use crate::config::RunConfig;
use crate::jobs::{Demonstrations, JobError, Joint, evaluate, learner_seed};

/// How long to measure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Minimum duration of one timed run, s.
    pub run_s: f64,
    /// Timed runs per number (the median is reported).
    pub runs: usize,
    /// Untimed runs after calibration.
    pub warmup_runs: usize,
    /// Episodes the models used by the evaluation benchmark are trained for.
    pub eval_train_episodes: usize,
}

impl Budget {
    /// The default: about 20 s in all on 2 cores.
    pub fn standard() -> Self {
        Budget {
            run_s: 0.05,
            runs: 15,
            warmup_runs: 3,
            eval_train_episodes: 20,
        }
    }

    /// A smoke-test budget (well under a second of measuring; numbers are noisy).
    pub fn quick() -> Self {
        Budget {
            run_s: 1e-4,
            runs: 3,
            warmup_runs: 1,
            eval_train_episodes: 1,
        }
    }
}

/// The results of `grp bench`, as printed with `--json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Time per simulation step of a target-controller rollout, ns.
    pub rk4_step_ns: f64,
    /// Time of one online update with n = 8, by layer count m ("1", "3", "5", "7"), ns.
    pub update_ns: BTreeMap<String, f64>,
    /// Samples per second of one training episode of hip (m = 1) + knee (m = 3), one thread.
    pub train_samples_per_s: f64,
    /// Closed-loop evaluation swings per second on "1" thread and on "N" threads.
    pub eval_swings_per_s: BTreeMap<String, f64>,
    /// Samples per second of four knee (m = 3) learners trained side by side, on "1" and "N"
    /// threads.
    pub multi_train_samples_per_s: BTreeMap<String, f64>,
    /// N: the threads used for the "N" numbers.
    pub threads: usize,
}

impl BenchReport {
    /// The report as a human-readable table.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let mut row = |what: String, value: String| {
            out.push_str(&format!("{what:<48} {value:>16}\n"));
        };
        row(
            "RK4 step + target controller (rollout)".into(),
            format!("{:.1} ns", self.rk4_step_ns),
        );
        for (m, ns) in &self.update_ns {
            row(
                format!("online update, n = 8, m = {m}"),
                format!("{ns:.1} ns"),
            );
        }
        row(
            "training episode, hip-1 + knee-3 (1 thread)".into(),
            format!("{:.3} M samples/s", self.train_samples_per_s / 1e6),
        );
        let pair = |map: &BTreeMap<String, f64>| {
            (
                map.get("1").copied().unwrap_or(f64::NAN),
                map.get("N").copied().unwrap_or(f64::NAN),
            )
        };
        let n = self.threads;
        let (e1, en) = pair(&self.eval_swings_per_s);
        row("evaluation, 1 thread".into(), format!("{e1:.1} swings/s"));
        row(
            format!("evaluation, {n} threads (speed-up {:.2}×)", en / e1),
            format!("{en:.1} swings/s"),
        );
        let (t1, tn) = pair(&self.multi_train_samples_per_s);
        row(
            "4 knee-3 learners, 1 thread".into(),
            format!("{:.3} M samples/s", t1 / 1e6),
        );
        row(
            format!("4 knee-3 learners, {n} threads (speed-up {:.2}×)", tn / t1),
            format!("{:.3} M samples/s", tn / 1e6),
        );
        out
    }
}

/// Runs `work(iters)` (which must do `iters` repetitions of one operation) for [`Budget::runs`]
/// timed runs of at least [`Budget::run_s`] each, after calibration and warm-up; returns the
/// median time per operation, s.
pub fn median_per_op(budget: &Budget, mut work: impl FnMut(u64)) -> f64 {
    medians_per_op(budget, 1, |_, iters| work(iters))[0]
}

/// [`median_per_op`] for `count` variants of a workload (`work(variant, iters)`), timed in
/// turn — run r of every variant before run r + 1 of any — so that a slow spell of the
/// machine hits all of them alike and their ratio (a parallel speed-up) stays fair.
pub fn medians_per_op(budget: &Budget, count: usize, mut work: impl FnMut(usize, u64)) -> Vec<f64> {
    let mut time = |v: usize, iters: u64| {
        let t0 = Instant::now();
        work(v, iters);
        t0.elapsed().as_secs_f64()
    };
    let iters: Vec<u64> = (0..count)
        .map(|v| {
            let mut iters = 1u64;
            while time(v, iters) < budget.run_s && iters < 1 << 40 {
                iters *= 2;
            }
            iters
        })
        .collect();
    for _ in 0..budget.warmup_runs {
        for (v, &n) in iters.iter().enumerate() {
            time(v, n);
        }
    }
    let mut per_op = vec![Vec::with_capacity(budget.runs.max(1)); count];
    for _ in 0..budget.runs.max(1) {
        for (v, &n) in iters.iter().enumerate() {
            per_op[v].push(time(v, n) / n as f64);
        }
    }
    per_op
        .into_iter()
        .map(|mut t| {
            t.sort_by(f64::total_cmp);
            t[t.len() / 2]
        })
        .collect()
}

/// `{"1": rate(times[0]), "N": rate(times[1])}`.
fn per_thread_count(times: &[f64], rate: impl Fn(f64) -> f64) -> BTreeMap<String, f64> {
    BTreeMap::from([
        ("1".to_owned(), rate(times[0])),
        ("N".to_owned(), rate(times[1])),
    ])
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
}

/// The learner configuration of the benchmarks: the run's default with `layers` layers.
fn learner(layers: usize) -> ValidConfig {
    GrpConfig {
        layers,
        ..RunConfig::default().knee
    }
    .validate()
    .expect("the default learner configuration is valid")
}

/// Time per step of target-controller rollouts over `ics`, s.
fn rollout_step_s(budget: &Budget, sc: &Scenario, ics: &[InitialCondition]) -> f64 {
    let steps: usize = ics
        .iter()
        .map(|ic| {
            rollout(sc, ic, &mut TargetController::new(sc))
                .map(|s| s.len())
                .unwrap_or(0)
        })
        .sum();
    let per_batch = median_per_op(budget, |iters| {
        for _ in 0..iters {
            for ic in ics {
                let mut ctrl = TargetController::new(sc);
                black_box(rollout(sc, black_box(ic), &mut ctrl).ok());
            }
        }
    });
    per_batch / steps.max(1) as f64
}

/// Time of one online update with m layers, cycling through the samples of `data`, s. Under
/// segment references each sample is labelled with its equal time bin (the first segmentation),
/// through `Trainer::update_labelled`.
fn update_s(budget: &Budget, layers: usize, data: &[Sequence]) -> f64 {
    let cfg = learner(layers);
    let mut tr = Trainer::new(&cfg, data, 1).expect("a trainer");
    let n = cfg.inputs;
    let samples: Vec<(&[f64], f64, usize)> = data
        .iter()
        .flat_map(|s| {
            let len = s.len();
            s.inputs
                .chunks_exact(n)
                .zip(s.targets.iter().copied())
                .enumerate()
                .map(move |(t, (x, y))| (x, y, t * layers / len))
        })
        .collect();
    let labelled = cfg.reference == grp_core::ReferenceRule::Segments;
    let mut i = 0usize;
    median_per_op(budget, |iters| {
        for _ in 0..iters {
            let (x, t, label) = samples[i];
            i = (i + 1) % samples.len();
            let r = if labelled {
                tr.update_labelled(black_box(x), black_box(t), label)
            } else {
                tr.update(black_box(x), black_box(t))
            };
            black_box(r.expect("the benchmark's updates stay finite"));
        }
    })
}

/// Time of one training episode of each trainer in turn, s.
fn episode_s(budget: &Budget, trainers: &mut [Trainer]) -> f64 {
    median_per_op(budget, |iters| {
        for _ in 0..iters {
            for tr in trainers.iter_mut() {
                black_box(tr.run_episode().ok());
            }
        }
    })
}

/// Runs every benchmark of `grp bench` with `threads` threads for the parallel numbers.
pub fn run(budget: &Budget, threads: usize) -> Result<BenchReport, JobError> {
    let run = RunConfig::default()
        .validate()
        .expect("the default run configuration is valid");
    let sc = &run.scenario;
    let train_ics = sc.training_set();
    let demos = pool(1).install(|| Demonstrations::generate(sc, &train_ics))?;
    let hip_data = demos.sequences(Joint::Hip);
    let knee_data = demos.sequences(Joint::Knee);
    let samples: usize = knee_data.iter().map(Sequence::len).sum();

    let rk4_step_ns = 1e9 * rollout_step_s(budget, sc, &train_ics);

    let mut update_ns = BTreeMap::new();
    for m in [1usize, 3, 5, 7] {
        update_ns.insert(m.to_string(), 1e9 * update_s(budget, m, &knee_data));
    }

    let seed = run.config.seed;
    let learn = |e| JobError::Learn {
        joint: "bench",
        source: Box::new(e),
    };
    let mut pair = [
        Trainer::new(&run.hip, &hip_data, learner_seed(seed, Joint::Hip)).map_err(learn)?,
        Trainer::new(&run.knee, &knee_data, learner_seed(seed, Joint::Knee)).map_err(learn)?,
    ];
    let train_samples_per_s = samples as f64 / episode_s(budget, &mut pair);

    // Multi-configuration training: four equal learners (a seed sweep), one episode each.
    let knee3 = learner(3);
    let mut sweep = (0..4u64)
        .map(|s| Trainer::new(&knee3, &knee_data, s).map_err(learn))
        .collect::<Result<Vec<_>, _>>()?;
    let pools = [pool(1), pool(threads)];
    let per_round = medians_per_op(budget, 2, |v, iters| {
        pools[v].install(|| {
            for _ in 0..iters {
                sweep.par_iter_mut().for_each(|tr| {
                    black_box(tr.run_episode().ok());
                });
            }
        })
    });
    let multi_train_samples_per_s = per_thread_count(&per_round, |t| (4 * samples) as f64 / t);

    // Closed-loop evaluation with briefly trained models.
    let eval_cfg = |c: &ValidConfig| {
        GrpConfig {
            episodes: budget.eval_train_episodes,
            ..c.config().clone()
        }
        .validate()
        .map_err(learn)
    };
    let hip = train_model(
        &eval_cfg(&run.hip)?,
        &hip_data,
        learner_seed(seed, Joint::Hip),
    )?;
    let knee = train_model(
        &eval_cfg(&run.knee)?,
        &knee_data,
        learner_seed(seed, Joint::Knee),
    )?;
    let test_ics = sc.test_set();
    let per_set = medians_per_op(budget, 2, |v, iters| {
        pools[v].install(|| {
            for _ in 0..iters {
                black_box(evaluate(sc, &hip, &knee, black_box(&test_ics)).ok());
            }
        })
    });
    let eval_swings_per_s = per_thread_count(&per_set, |t| test_ics.len() as f64 / t);

    Ok(BenchReport {
        rk4_step_ns,
        update_ns,
        train_samples_per_s,
        eval_swings_per_s,
        multi_train_samples_per_s,
        threads,
    })
}

fn train_model(cfg: &ValidConfig, data: &[Sequence], seed: u64) -> Result<Grp, JobError> {
    grp_core::train(
        cfg,
        data,
        seed,
        &mut |_| std::ops::ControlFlow::Continue(()),
    )
    .map(|o| o.model)
    .map_err(|e| JobError::Learn {
        joint: "bench",
        source: Box::new(e),
    })
}

/// Inputs and Rust results for `benches/numpy_ref.py` to check its implementation against.
///
/// - `plant`, `gains`, `dt_s`: the default scenario's parameters;
/// - `swing`: training swing 0 with the target controller (initial condition, per-step states,
///   torques and phases, and the final state);
/// - `update`: an m = 7, n = 8 model (weights, config), one physical sample and target, and the
///   weights after one [`Trainer::update`];
/// - `episode`: the knee learner (m = 3) without shuffling, its initial weights, the 40
///   training sequences (with hip and knee targets), and the weights after one episode; and a
///   fresh hip learner (m = 1) for timing a hip + knee episode.
pub fn reference_dump() -> Result<serde_json::Value, JobError> {
    let run = RunConfig::default()
        .validate()
        .expect("the default run configuration is valid");
    let sc = &run.scenario;
    let ics = sc.training_set();
    let demos = Demonstrations::generate(sc, &ics)?;
    let swing: &Swing = &demos.swings[0];
    let knee_data = demos.sequences(Joint::Knee);
    let hip_data = demos.sequences(Joint::Hip);
    let learn = |e| JobError::Learn {
        joint: "reference",
        source: Box::new(e),
    };
    let weights = |g: &Grp| {
        let gen_w: Vec<Vec<f64>> = (0..g.layers())
            .map(|k| g.generator_weights(k).to_vec())
            .collect();
        let rp_w: Vec<Vec<f64>> = (0..g.layers()).map(|k| g.rp_weights(k).to_vec()).collect();
        serde_json::json!({
            "generator": gen_w,
            "rp": rp_w,
            "gamma": g.gamma(),
            "input_scale": g.input_scale(),
        })
    };

    // One update, m = 7, on a mid-swing sample of the knee.
    // The per-step recipe: the one the NumPy reference implements.
    let cfg7 = GrpConfig {
        layers: 7,
        ..GrpConfig::per_step()
    }
    .validate()
    .map_err(learn)?;
    let mut tr = Trainer::new(&cfg7, &knee_data, 7).map_err(learn)?;
    let before = weights(tr.model());
    let t = swing.len() / 2;
    let x = knee_data[0].inputs[t * 8..(t + 1) * 8].to_vec();
    let target = knee_data[0].targets[t];
    let info = tr.update(&x, target).map_err(learn)?;
    let after = weights(tr.model());

    // One episode of the knee learner, in data order.
    let cfg_ep = GrpConfig {
        shuffle: false,
        layers: run.knee.layers,
        mu: run.knee.mu,
        mu_rp: run.knee.mu_rp,
        ..GrpConfig::per_step()
    }
    .validate()
    .map_err(learn)?;
    let mut ep = Trainer::new(&cfg_ep, &knee_data, 3).map_err(learn)?;
    let ep_before = weights(ep.model());
    let metrics = ep.run_episode().map_err(learn)?;
    let ep_after = weights(ep.model());
    let hip = Trainer::new(&run.hip, &hip_data, 1).map_err(learn)?;

    Ok(serde_json::json!({
        "plant": sc.plant(),
        "gains": sc.gains(),
        "dt_s": sc.dt_s(),
        "full_length_m": sc.full_length_m(),
        "touchdown_length_m": sc.touchdown_length_m(),
        "swing": {
            "initial": swing.initial,
            "states": swing.states,
            "torques": swing.torques,
            "phases": swing.phases,
            "features": swing.features,
            "final_state": swing.final_state,
        },
        "update": {
            "config": cfg7.config(),
            "before": before,
            "x": x,
            "target": target,
            "prediction": info.prediction,
            "after": after,
        },
        "episode": {
            "config": cfg_ep.config(),
            "before": ep_before,
            "inputs": knee_data.iter().map(|s| &s.inputs).collect::<Vec<_>>(),
            "targets_knee": knee_data.iter().map(|s| &s.targets).collect::<Vec<_>>(),
            "targets_hip": hip_data.iter().map(|s| &s.targets).collect::<Vec<_>>(),
            "hip_config": run.hip.config(),
            "hip_before": weights(hip.model()),
            "rmse": metrics.rmse,
            "after": ep_after,
        },
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The timed runs of the variants alternate (so that both see the same machine), each with
    /// its own calibrated repetition count.
    #[test]
    fn medians_per_op_times_the_variants_in_turn() {
        let budget = Budget {
            run_s: 1e-4,
            runs: 5,
            warmup_runs: 1,
            eval_train_episodes: 1,
        };
        let mut calls = Vec::new();
        let medians = medians_per_op(&budget, 2, |v, iters| {
            calls.push((v, iters));
            // Variant 1 is three times the work of variant 0.
            let spin = iters * if v == 0 { 200 } else { 600 };
            black_box((0..spin).fold(0u64, |a, i| a.wrapping_add(black_box(i))));
        });
        assert_eq!(medians.len(), 2);
        assert!(medians.iter().all(|t| t.is_finite() && *t > 0.0));
        let timed = &calls[calls.len() - 2 * (budget.runs + budget.warmup_runs)..];
        for (i, &(v, _)) in timed.iter().enumerate() {
            assert_eq!(v, i % 2, "{calls:?}");
        }
        assert!(timed.iter().filter(|c| c.0 == 0).all(|c| c.1 == timed[0].1));
    }
}
