//! The jobs `grp bench` times, under criterion: one training episode of the default hip
//! (m = 1) + knee (m = 3) learners over the 40 default swings (throughput = samples), and one
//! closed-loop evaluation swing pair (target + learned controller, with per-step records) over
//! the 20 default test swings, on rayon's global pool.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use grp_core::{GrpConfig, Sequence, Trainer};
use grp_jobs::config::RunConfig;
use grp_jobs::jobs::{Demonstrations, Joint, evaluate, learner_seed};

fn bench(c: &mut Criterion) {
    let run = RunConfig::default().validate().expect("default run");
    let sc = &run.scenario;
    let demos = Demonstrations::generate(sc, &sc.training_set()).expect("demonstrations");
    let (hip_data, knee_data) = (demos.sequences(Joint::Hip), demos.sequences(Joint::Knee));
    let samples: usize = knee_data.iter().map(Sequence::len).sum();
    let seed = run.config.seed;

    let mut g = c.benchmark_group("train");
    g.throughput(Throughput::Elements(samples as u64));
    g.sample_size(20);
    let mut hip = Trainer::new(&run.hip, &hip_data, learner_seed(seed, Joint::Hip)).unwrap();
    let mut knee = Trainer::new(&run.knee, &knee_data, learner_seed(seed, Joint::Knee)).unwrap();
    g.bench_function("episode hip-1 + knee-3 (40 swings)", |b| {
        b.iter(|| {
            black_box(hip.run_episode().unwrap());
            black_box(knee.run_episode().unwrap())
        })
    });
    g.finish();

    // Models trained for a few episodes, as in `grp bench`.
    let brief = |cfg: &grp_core::ValidConfig, data: &[Sequence], joint| {
        let cfg = GrpConfig {
            episodes: 20,
            ..cfg.config().clone()
        }
        .validate()
        .unwrap();
        let seed = learner_seed(seed, joint);
        grp_core::train(&cfg, data, seed, &mut |_| {
            std::ops::ControlFlow::Continue(())
        })
        .unwrap()
        .model
    };
    let hip_model = brief(&run.hip, &hip_data, Joint::Hip);
    let knee_model = brief(&run.knee, &knee_data, Joint::Knee);
    let ics = sc.test_set();
    let mut g = c.benchmark_group("eval");
    g.throughput(Throughput::Elements(ics.len() as u64));
    g.sample_size(20);
    g.bench_function("20 test swings (all threads)", |b| {
        b.iter(|| evaluate(sc, &hip_model, &knee_model, black_box(&ics)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
