//! Reproducibility as a contract: batch rollouts give bit-identical records with 1 and 2
//! rayon threads (swings share nothing and are each computed sequentially), and the seeded
//! initial-condition sampler is a pure function of (ranges, n, seed): same seed, same set;
//! the training and test sets differ; a prefix does not depend on n; draws stay in range;
//! and the stream is pinned so a change of generator or draw order cannot go unnoticed.

use swingleg_sim::{Scenario, TargetController, rollout_batch, sample_initial_conditions};

fn batch_in_pool(threads: usize) -> Vec<swingleg_sim::Swing> {
    let sc = Scenario::default();
    let ics = sc.training_set();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        rollout_batch(&sc, &ics, |_| TargetController::new(&sc))
            .into_iter()
            .collect::<Result<Vec<_>, _>>()
            .unwrap()
    })
}

fn bits(swings: &[swingleg_sim::Swing]) -> Vec<u64> {
    let mut out = Vec::new();
    for s in swings {
        for st in s.states.iter().chain(std::iter::once(&s.final_state)) {
            out.extend(
                [
                    st.hip_angle_rad,
                    st.knee_angle_rad,
                    st.hip_velocity_rad_s,
                    st.knee_velocity_rad_s,
                ]
                .map(f64::to_bits),
            );
        }
        for t in &s.torques {
            out.extend([t.hip_nm, t.knee_nm].map(f64::to_bits));
        }
        for f in &s.features {
            out.extend(f.map(f64::to_bits));
        }
        out.push(s.alpha_end_rad.unwrap_or(f64::NAN).to_bits());
    }
    out
}

#[test]
fn batch_with_1_and_2_threads_is_bit_identical() {
    let one = batch_in_pool(1);
    let two = batch_in_pool(2);
    assert_eq!(one.len(), 40);
    assert_eq!(one, two);
    assert_eq!(bits(&one), bits(&two));
}

#[test]
fn sampler_is_seeded_stable_and_in_range() {
    let sc = Scenario::default();
    assert_eq!(sc.training_set(), sc.training_set());
    assert_ne!(sc.training_set()[..20], sc.test_set()[..]);
    let ten = sample_initial_conditions(&sc, 10, 7);
    let forty = sample_initial_conditions(&sc, 40, 7);
    assert_eq!(ten[..], forty[..10]);
    let [alo, ahi] = sc.alpha_tgt_range_rad();
    for ic in sc.training_set().iter().chain(sc.test_set().iter()) {
        assert!((alo..=ahi).contains(&ic.alpha_tgt_rad));
        assert!((-4.0..=0.0).contains(&ic.hip_velocity_rad_s));
        assert!((-7.0..=-1.0).contains(&ic.knee_velocity_rad_s));
    }
}

#[test]
fn sampler_stream_is_pinned() {
    let sc = Scenario::default();
    let first = sc.training_set()[0];
    let got = [
        first.alpha_tgt_rad.to_bits(),
        first.hip_velocity_rad_s.to_bits(),
        first.knee_velocity_rad_s.to_bits(),
    ];
    assert_eq!(got, PINNED_FIRST_TRAINING_IC, "{first:?}");
}

/// Bits of the first default training condition (ChaCha8, seed 20240001): α_tgt =
/// 1.1544018888052459 rad (66.14°), Φ̇_h0 = −0.8309018591141073, Φ̇_k0 = −1.7110480239216361
/// rad/s.
const PINNED_FIRST_TRAINING_IC: [u64; 3] = [
    4607877783088906014,
    13829031355006227716,
    13833756731270369224,
];
