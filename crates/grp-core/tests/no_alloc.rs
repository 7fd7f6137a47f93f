//! The per-sample path does not allocate: `Trainer::update`, `Grp::forward` into a reused
//! `LayerValues`, and a whole episode allocates the same few buffers (its metrics) whatever
//! its length. `allocation_counter` counts this thread's allocations.

use allocation_counter::measure;
use grp_core::{GrpConfig, LayerValues, Sequence, Trainer};

fn data(swings: usize, len: usize) -> Vec<Sequence> {
    (0..swings)
        .map(|s| Sequence {
            inputs: (0..len * 8)
                .map(|i| ((i * 7 + s) % 13) as f64 / 13.0 - 0.4)
                .collect(),
            targets: (0..len).map(|t| 30.0 * (t as f64 * 0.1).sin()).collect(),
        })
        .collect()
}

#[test]
fn the_per_sample_path_does_not_allocate() {
    let cfg = GrpConfig {
        layers: 7,
        ..GrpConfig::per_step()
    }
    .validate()
    .expect("valid");
    let short = data(3, 20);
    let mut trainer = Trainer::new(&cfg, &short, 5).expect("trainer");
    let x: Vec<f64> = (0..8).map(|i| 0.1 * i as f64 - 0.3).collect();
    trainer.update(&x, 1.0).expect("warm-up update");
    let n = measure(|| {
        for i in 0..1000 {
            trainer.update(&x, (i % 10) as f64).expect("update");
        }
    })
    .count_total;
    assert_eq!(n, 0, "1000 updates allocated {n} times");

    let model = trainer.model().clone();
    let mut values = LayerValues::for_model(&model);
    model.forward(&x, &mut values).expect("warm-up forward");
    let n = measure(|| {
        for _ in 0..1000 {
            model.forward(&x, &mut values).expect("forward");
        }
    })
    .count_total;
    assert_eq!(n, 0, "1000 forward passes allocated {n} times");

    // An episode allocates its metrics, not per sample: ten times the samples, same count.
    let long = data(3, 200);
    let mut a = Trainer::new(&cfg, &short, 5).expect("trainer");
    let mut b = Trainer::new(&cfg, &long, 5).expect("trainer");
    let na = measure(|| {
        a.run_episode().expect("episode");
    })
    .count_total;
    let nb = measure(|| {
        b.run_episode().expect("episode");
    })
    .count_total;
    assert_eq!(na, nb, "60 samples: {na} allocations, 600 samples: {nb}");
    assert!(na <= 8, "an episode allocated {na} times");
}
