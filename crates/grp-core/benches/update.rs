//! Cost of one online update (`Trainer::update`) with n = 8 inputs and m = 1, 3, 5, 7 layers,
//! and of one inference forward pass (`Grp::forward`) for the same sizes.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use grp_core::{Grp, GrpConfig, LayerValues, Sequence, Trainer};

fn samples(n: usize, count: usize) -> Vec<Vec<f64>> {
    (0..count)
        .map(|t| {
            (0..n)
                .map(|i| 0.3 * ((t * 7 + i * 3) % 11) as f64 / 11.0)
                .collect()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let n = 8;
    let xs = samples(n, 64);
    let data = [Sequence {
        inputs: xs.concat(),
        targets: (0..xs.len()).map(|t| t as f64 * 0.5 - 10.0).collect(),
    }];
    let mut g = c.benchmark_group("update");
    for m in [1usize, 3, 5, 7] {
        let cfg = GrpConfig {
            layers: m,
            inputs: n,
            ..GrpConfig::default()
        }
        .validate()
        .unwrap();
        let mut tr = Trainer::new(&cfg, &data, 1).unwrap();
        let mut t = 0usize;
        // The default (segment) recipe: each sample labelled with its equal time bin.
        g.bench_with_input(BenchmarkId::new("trainer_update", m), &m, |b, _| {
            b.iter(|| {
                t = (t + 1) % xs.len();
                let label = t * m / xs.len();
                black_box(
                    tr.update_labelled(black_box(&xs[t]), black_box(3.0), label)
                        .unwrap(),
                )
            })
        });
        let model: Grp = Grp::new(&cfg, 1);
        let mut v = LayerValues::for_model(&model);
        g.bench_with_input(BenchmarkId::new("grp_forward", m), &m, |b, _| {
            b.iter(|| {
                t = (t + 1) % xs.len();
                model.forward(black_box(&xs[t]), &mut v).unwrap();
                black_box(v.total)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
