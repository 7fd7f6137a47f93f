use super::*;
use crate::config::{GrpConfig, InputNormalisation};
use crate::merge::RETIRED_BIAS;
use crate::stages::{StageEvent, StageStep, no_stages};

/// Six sequences of two inputs whose target follows `law(x, switched)`, switched from step
/// `at · len` of each sequence on.
fn data(at: f64, law: impl Fn(&[f64; 2], bool) -> f64) -> (Vec<f64>, Vec<f64>, Vec<usize>) {
    let (mut x, mut t, mut offsets) = (Vec::new(), Vec::new(), vec![0]);
    for q in 0..6 {
        let len = 60 + 5 * q;
        for i in 0..len {
            let xi = [
                0.5 + 0.4 * ((i as f64) * 0.37 + q as f64).sin(),
                0.4 + 0.3 * ((i as f64) * 0.23 + 2.0 * q as f64).cos(),
            ];
            x.extend(xi);
            t.push(law(&xi, i as f64 >= at * len as f64));
        }
        offsets.push(t.len());
    }
    (x, t, offsets)
}

/// A fresh `layers`-layer model of two raw inputs, targets unscaled.
fn fresh(layers: usize) -> Grp {
    fresh_with(layers, GrpConfig::default())
}

/// The same from `base`'s other settings.
fn fresh_with(layers: usize, base: GrpConfig) -> Grp {
    let cfg = GrpConfig {
        layers,
        inputs: 2,
        input_normalisation: InputNormalisation::None,
        target_scale: 1.0,
        ..base
    }
    .validate()
    .unwrap();
    Grp::new(&cfg, 7)
}

/// A 3-layer model whose first layer is `G = w x₀` and the other two retired, all samples in
/// segment 0.
fn one_live_layer(w: f64) -> Grp {
    one_live_layer_with(w, GrpConfig::default())
}

/// The same from `base`'s other settings.
fn one_live_layer_with(w: f64, base: GrpConfig) -> Grp {
    let mut model = fresh_with(3, base);
    model.set_generator_weights(0, &[w, 0.0, 0.0, 0.0]).unwrap();
    for k in 1..3 {
        model.set_generator_weights(k, &[0.0; 4]).unwrap();
        model.rp_bias[k] = RETIRED_BIAS;
    }
    assert_eq!(model.live_layers(), 1);
    model
}

/// One segment over two laws no single generator fits (`x₀`, then `−x₀`, the change at 30 %
/// of each sequence, not at the half where the search starts): split in two, the cut moved to
/// the change, the new layer live with layer 0's detector, the third layer still retired.
#[test]
fn a_segment_over_two_laws_is_split_where_the_law_changes() {
    let (x, t, offsets) = data(0.3, |x, s| if s { -x[0] } else { x[0] });
    let mut model = one_live_layer(0.0);
    let mut labels = vec![0u8; t.len()];
    let made = split(
        &mut [(&mut model, (&x, &t, &offsets), &mut labels)],
        0.03,
        &no_stages,
    )
    .unwrap();
    assert_eq!(made, 1);
    assert_eq!(model.live_layers(), 2);
    assert_eq!(model.rp_bias[1], model.rp_bias[0]);
    assert_eq!(model.rp_weights(1), model.rp_weights(0));
    assert_eq!(model.rp_bias[2], RETIRED_BIAS);
    let mut agree = 0;
    for w in offsets.windows(2) {
        let len = w[1] - w[0];
        for (i, &l) in labels[w[0]..w[1]].iter().enumerate() {
            agree += usize::from(l == u8::from(i as f64 >= 0.3 * len as f64));
        }
    }
    assert!(
        agree as f64 >= 0.95 * t.len() as f64,
        "{agree} of {}",
        t.len()
    );
    // The two generators learnt the two laws (G⁰ ≈ x₀, G¹ ≈ −x₀ on the inputs' range).
    let g = |k: usize| model.generator_weights(k)[0];
    assert!(g(0) > 0.5 && g(1) < -0.5, "{} {}", g(0), g(1));
}

/// One law throughout, fitted exactly: nothing to save, nothing split, nothing changed.
#[test]
fn a_segment_one_generator_fits_is_left_alone() {
    let (x, t, offsets) = data(0.5, |x, _| 0.8 * x[0]);
    let mut model = one_live_layer(0.8);
    let before = model.clone();
    let mut labels = vec![0u8; t.len()];
    let made = split(
        &mut [(&mut model, (&x, &t, &offsets), &mut labels)],
        0.03,
        &no_stages,
    )
    .unwrap();
    assert_eq!(made, 0);
    assert!(labels.iter().all(|&l| l == 0));
    assert_eq!(model.content_hash(), before.content_hash());
}

/// Without a retired layer there is nothing to split into; with tolerance 0 splitting is off.
#[test]
fn no_free_layer_or_tolerance_zero_means_no_split() {
    let (x, t, offsets) = data(0.3, |x, s| if s { -x[0] } else { x[0] });
    let mut labels = vec![0u8; t.len()];
    let mut model = one_live_layer(0.0);
    assert_eq!(
        split(
            &mut [(&mut model, (&x, &t, &offsets), &mut labels)],
            0.0,
            &no_stages
        )
        .unwrap(),
        0
    );
    let mut full = fresh(1);
    assert_eq!(
        split(
            &mut [(&mut full, (&x, &t, &offsets), &mut labels)],
            0.03,
            &no_stages
        )
        .unwrap(),
        0
    );
    assert!(labels.iter().all(|&l| l == 0));
}

/// The refits are `split_refit_episodes` long: with one episode each, the halves' generators
/// leave layer 0's (G = 0) less than half way towards the two laws (with the default 200 they
/// pass it: the test above).
#[test]
fn the_refits_are_split_refit_episodes_long() {
    let (x, t, offsets) = data(0.3, |x, s| if s { -x[0] } else { x[0] });
    let short = GrpConfig {
        split_refit_episodes: 1,
        ..GrpConfig::default()
    };
    let mut model = one_live_layer_with(0.0, short);
    let mut labels = vec![0u8; t.len()];
    let made = split(
        &mut [(&mut model, (&x, &t, &offsets), &mut labels)],
        0.03,
        &no_stages,
    )
    .unwrap();
    assert_eq!(made, 1);
    let g = |k: usize| model.generator_weights(k)[0];
    assert!(g(0).abs() < 0.5 && g(1).abs() < 0.5, "{} {}", g(0), g(1));
}

/// The split reports its stage: started with its work (every live segment's refits), advanced
/// by exactly that much in all (a dropped candidate counts what it skipped), finished with the
/// splits made; the model is the one split without an observer, bit for bit.
#[test]
fn the_split_reports_its_refits_and_what_it_made() {
    let (x, t, offsets) = data(0.3, |x, s| if s { -x[0] } else { x[0] });
    let events = std::sync::Mutex::new(Vec::new());
    let observe = |e: StageEvent| events.lock().unwrap().push(e);
    let mut model = one_live_layer(0.0);
    let mut labels = vec![0u8; t.len()];
    let made = split(
        &mut [(&mut model, (&x, &t, &offsets), &mut labels)],
        0.03,
        &observe,
    )
    .unwrap();
    let mut plain = one_live_layer(0.0);
    let mut plain_labels = vec![0u8; t.len()];
    split(
        &mut [(&mut plain, (&x, &t, &offsets), &mut plain_labels)],
        0.03,
        &no_stages,
    )
    .unwrap();
    assert_eq!(model.content_hash(), plain.content_hash());
    let events = events.into_inner().unwrap();
    let work = SPLIT_REFITS as u64; // one live segment, one learner
    assert_eq!(
        events.first(),
        Some(&StageEvent {
            stage: Stage::Split,
            step: StageStep::Started { work: Some(work) }
        })
    );
    assert_eq!(
        events.last(),
        Some(&StageEvent {
            stage: Stage::Split,
            step: StageStep::Finished { changed: made }
        })
    );
    let done: u64 = events
        .iter()
        .map(|e| match e.step {
            StageStep::Advanced { by } => by,
            _ => 0,
        })
        .sum();
    assert_eq!(done, work, "{events:?}");
    // Nothing to split: no stage at all.
    let events = std::sync::Mutex::new(Vec::new());
    let observe = |e: StageEvent| events.lock().unwrap().push(e);
    let mut full = fresh(1);
    split(
        &mut [(&mut full, (&x, &t, &offsets), &mut labels)],
        0.03,
        &observe,
    )
    .unwrap();
    assert!(events.into_inner().unwrap().is_empty());
}
