//! Calibrating the switch detectors (latched rule, `calibrate_switches`).
//!
//! A switch detector `σ(w b^k + c^k)` is trained by gradient on the samples of the segments on
//! either side of its switch, so its decision boundary sits where the cross-entropy puts it, not
//! where the latched controller needs it: when the torque jumps at a switch (the knee's flex →
//! hold change is ~100 N·m), one step early or late costs that jump on that step. Calibration
//! chooses each detector's boundary to minimise what the latched controller itself does wrong
//! on the training sequences,
//!
//! `C = Σ_sequences Σ_t (r_t − G^{l_t}_t)²` (scaled units),
//!
//! `l_t` the layer in charge under the latched rule. For one detector k, the others fixed, a
//! sequence's cost depends on the detector only through the step at which it first fires after
//! the latch reached layer k − 1, and for a direction `z_t` (the detector's value without its
//! intercept) that step is the first *record high* of `z` above the threshold `−c^k`. So `C` is
//! piecewise constant in `c^k` with its breaks at the record highs, and a sweep over them finds
//! its exact minimum; the threshold is put in the middle of the best interval.
//!
//! The directions tried for each detector are the trained one (`w b^k`) and each single input,
//! rising or falling (`±x_i`, a unit whose only weight is the diagonal `R_ii = ±1/w`); the
//! detector keeps the trained weights unless a single input does strictly better. The
//! generators are not touched. Detectors are calibrated in order, twice over (coordinate
//! descent: `C` never increases). Then a layer the latch keeps in charge for at most
//! [`BLIP_STEPS`] steps of every sequence (or never reaches) is retired as a merge retires one
//! (the later layers move down, the generator before it stays) and the calibration starts
//! again. Deterministic.

use crate::error::GrpError;
use crate::merge::Member;
use crate::stages::{Stage, StageObserver, Ticker};
use crate::unit::sigmoid;

/// A layer that calibration leaves in charge for at most this many steps of every sequence is
/// retired: it stands between two others for the step where one law jumps to the next, fitted
/// to that step alone, and doubles what a step too early or too late costs there (its own
/// switch and the next one are both that close to the jump).
const BLIP_STEPS: usize = 2;

/// The narrowest interval between two record highs a threshold is put in (relative to the
/// values, at least 1): far above the rounding of `w b + c`, far below a step's change.
const MIN_GAP: f64 = 1e-9;

/// A detector's direction.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Dir {
    /// The unit as member j trained it.
    Trained(usize),
    /// The single input i with sign s (±1).
    Stump(usize, f64),
}

/// How one detector decides: its direction and the cost-minimising threshold.
struct Choice {
    dir: Dir,
    /// The detector fires when its direction exceeds this (the intercept is `−theta`).
    theta: f64,
    cost: f64,
}

/// Finds the best threshold of one direction `z` (one value per sample) for detector k, and its
/// cost; `seqs` are the sequences that consult the detector, `base` the cost of the others.
fn best_threshold(z: &[f64], seqs: &[Consulted], base: f64) -> Option<(f64, f64)> {
    // (value, sequence, record) of every record high; per sequence the cost of firing at each
    // record high, the last entry the cost of never firing.
    let mut breaks: Vec<(f64, usize, usize)> = Vec::new();
    let mut costs: Vec<Vec<f64>> = Vec::with_capacity(seqs.len());
    for (q, s) in seqs.iter().enumerate() {
        let mut c = Vec::new();
        let mut best = f64::NEG_INFINITY;
        for (i, &v) in z[s.from..s.hi].iter().enumerate() {
            if v > best {
                best = v;
                breaks.push((v, q, c.len()));
                c.push(s.head + s.held[i] + s.tail[i]);
            }
        }
        c.push(s.head + s.held[s.hi - s.from]);
        costs.push(c);
    }
    if breaks.is_empty() {
        return None;
    }
    // Sweep θ upwards: below every break each sequence fires at its first record high; passing
    // a break moves that sequence on to its next one.
    breaks.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut total = base + costs.iter().map(|c| c[0]).sum::<f64>();
    let (mut best_total, mut best_at) = (total, None::<usize>);
    for i in 0..breaks.len() {
        let (_, q, r) = breaks[i];
        total += costs[q][r + 1] - costs[q][r];
        // θ in [breaks[i], breaks[i + 1]): a candidate only where that interval is wide enough
        // for its midpoint to decide the same way in the model's sigmoid, whatever the rounding.
        let v = breaks[i].0;
        let open = breaks
            .get(i + 1)
            .is_none_or(|next| next.0 - v > MIN_GAP * v.abs().max(1.0));
        if open && total < best_total {
            (best_total, best_at) = (total, Some(i));
        }
    }
    let (first, last) = (breaks[0].0, breaks[breaks.len() - 1].0);
    let theta = match best_at {
        None => first - first.abs().max(1.0),
        Some(i) if i + 1 == breaks.len() => last + last.abs().max(1.0),
        Some(i) => 0.5 * (breaks[i].0 + breaks[i + 1].0),
    };
    theta.is_finite().then_some((theta, best_total))
}

/// One sequence as detector k sees it (see [`best_threshold`]).
struct Consulted {
    /// The first step at which the detector is consulted.
    from: usize,
    /// The end of the sequence.
    hi: usize,
    /// The cost of the steps before `from`.
    head: f64,
    /// `held[i]`: the cost of layer k − 1 over `from..from + i`.
    held: Vec<f64>,
    /// `tail[i]`: the cost from step `from + i` on when the detector fires there.
    tail: Vec<f64>,
}

/// Calibrates the switch detectors of the members on their normalised inputs (n per sample,
/// the same for every member) and scaled targets (see the module doc). With several members —
/// learners of the same demonstrations segmented together — the cost is the sum of their
/// squared errors weighted by `weights`, the directions tried include every member's trained
/// one, and every member gets the chosen detectors, so they all switch together. Returns how
/// many of the first member's detectors changed. A model of one layer has nothing to calibrate.
///
/// Reports the stage to `observer` ([`Stage::Calibration`], one unit per detector calibrated
/// in a pass) when there are detectors to calibrate.
pub(crate) fn calibrate(
    members: &mut [Member<'_>],
    weights: &[f64],
    observer: StageObserver<'_>,
) -> Result<usize, GrpError> {
    if members.first().is_none_or(|(g, _, _)| g.live_layers() < 2) {
        return Ok(0);
    }
    let ticker = Ticker::start(observer, Stage::Calibration, None);
    let changed = calibrate_passes(members, weights, ticker)?;
    ticker.finish(changed);
    Ok(changed)
}

fn calibrate_passes(
    members: &mut [Member<'_>],
    weights: &[f64],
    ticker: Ticker<'_>,
) -> Result<usize, GrpError> {
    let Some((model, (x, _, offsets), _)) = members.first() else {
        return Ok(0);
    };
    let (m, n) = (model.layers(), model.inputs());
    // Retired layers (after the live ones) are never reached and keep their detectors.
    let live = model.live_layers();
    if live < 2 {
        return Ok(0);
    }
    let (x, offsets) = (*x, *offsets);
    let slope = model.config.rp_slope;
    let samples = offsets[offsets.len() - 1];
    // trained[j][k][idx]: member j's detector k's trained direction w b^k; e[idx m + k]: the
    // weighted squared error of the members' generators k (scaled units).
    let mut trained = vec![vec![vec![0.0; samples]; m]; members.len()];
    let mut e = vec![0.0; samples * m];
    let (mut g, mut b, mut sig, mut pi) = (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    let mut exps = vec![0.0; 2 * n];
    for ((model, (_, t, _), _), (trained, &w)) in
        members.iter().zip(trained.iter_mut().zip(weights))
    {
        for (idx, (xs, &ti)) in x.chunks_exact(n).zip(*t).enumerate() {
            model.forward_scaled(xs, &mut exps, &mut g, &mut b, &mut sig, &mut pi, &mut 0)?;
            for k in 0..m {
                trained[k][idx] = slope * b[k];
                let r = model.scaled_residual(ti, g[k]);
                e[idx * m + k] += w * (r * r);
            }
        }
    }
    // z[k][idx]: detector k's current direction (the first member's, until one is chosen).
    let mut z = trained[0].clone();
    let mut bias = model.rp_bias.clone();
    let mut choice: Vec<Option<Choice>> = (0..m).map(|_| None).collect();
    // Exactly the latched rule's test (`unit::responsibilities`).
    let fires = |z: &[Vec<f64>], bias: &[f64], l: usize, idx: usize| {
        l + 1 < live && sigmoid(z[l + 1][idx] + bias[l + 1]) > 0.5
    };
    let mut column = vec![0.0; samples];
    for _pass in 0..2 {
        for k in 1..live {
            let mut seqs = Vec::new();
            let mut base = 0.0; // sequences whose latch never reaches layer k − 1
            for w in offsets.windows(2) {
                let (lo, hi) = (w[0], w[1]);
                // The latch from layer 0 until it holds k − 1 (from the start for k = 1);
                // detector k is consulted from the next step on.
                let (mut l, mut head, mut at) = (0, 0.0, (k == 1).then_some(lo));
                if k > 1 {
                    for idx in lo..hi {
                        if fires(&z, &bias, l, idx) {
                            l += 1;
                        }
                        head += e[idx * m + l];
                        if l == k - 1 {
                            at = Some(idx + 1);
                            break;
                        }
                    }
                }
                let Some(from) = at else {
                    base += head;
                    continue;
                };
                // Cost from step t on with layer j in charge at t (already switched), for the
                // layers after k − 1, backwards: f[j][t − from].
                let len = hi - from;
                let mut f = vec![vec![0.0; len + 1]; m];
                for j in (k..live).rev() {
                    let mut after = 0.0; // cost from t + 1 on, layer j in charge before it
                    for i in (0..len).rev() {
                        let idx = from + i;
                        f[j][i] = e[idx * m + j] + after;
                        after = if fires(&z, &bias, j, idx) {
                            f[j + 1][i]
                        } else {
                            f[j][i]
                        };
                    }
                }
                let mut held = Vec::with_capacity(len + 1);
                let mut acc = 0.0;
                for idx in from..hi {
                    held.push(acc);
                    acc += e[idx * m + k - 1];
                }
                held.push(acc);
                seqs.push(Consulted {
                    from,
                    hi,
                    head,
                    held,
                    tail: std::mem::take(&mut f[k]),
                });
            }
            let tried = (0..members.len())
                .map(Dir::Trained)
                .chain((0..n).flat_map(|i| [Dir::Stump(i, 1.0), Dir::Stump(i, -1.0)]));
            let mut best: Option<Choice> = None;
            for dir in tried {
                let values: &[f64] = match dir {
                    Dir::Trained(j) => &trained[j][k],
                    Dir::Stump(i, s) => {
                        for (c, xs) in column.iter_mut().zip(x.chunks_exact(n)) {
                            *c = s * xs[i];
                        }
                        &column
                    }
                };
                let Some((theta, cost)) = best_threshold(values, &seqs, base) else {
                    continue;
                };
                if best.as_ref().is_none_or(|b| cost < b.cost) {
                    best = Some(Choice { dir, theta, cost });
                }
            }
            let Some(c) = best else {
                ticker.tick(1);
                continue;
            };
            match c.dir {
                Dir::Trained(j) => z[k].copy_from_slice(&trained[j][k]),
                Dir::Stump(i, s) => {
                    // What the model computes for a unit whose only weight is R_ii = s / w.
                    let r = s / slope;
                    for (v, xs) in z[k].iter_mut().zip(x.chunks_exact(n)) {
                        *v = slope * (r * xs[i]);
                    }
                }
            }
            bias[k] = -c.theta;
            choice[k] = Some(c);
            ticker.tick(1);
        }
    }
    // Every member gets the chosen detectors (a detector without a choice: the first
    // member's, which the latch above followed).
    let nn = n * n;
    let sources: Vec<Vec<f64>> = members.iter().map(|(g, _, _)| g.rp_w.clone()).collect();
    let first_bias = members[0].0.rp_bias.clone();
    let mut changed = 0;
    for k in 1..live {
        let dir = choice[k].as_ref().map_or(Dir::Trained(0), |c| c.dir);
        if dir != Dir::Trained(0) || bias[k].to_bits() != first_bias[k].to_bits() {
            changed += 1;
        }
        for (model, _, _) in members.iter_mut() {
            let r = &mut model.rp_w[k * nn..(k + 1) * nn];
            match dir {
                Dir::Trained(j) => r.copy_from_slice(&sources[j][k * nn..(k + 1) * nn]),
                Dir::Stump(i, s) => {
                    r.fill(0.0);
                    r[i * n + i] = s / slope;
                }
            }
            model.rp_bias[k] = bias[k];
        }
    }
    // A layer the calibrated latch keeps in charge for at most BLIP_STEPS steps of every
    // sequence is no module: retire it (the later layers move down) and calibrate again.
    let mut most = vec![0usize; live];
    for w in offsets.windows(2) {
        let (mut l, mut run) = (0, vec![0usize; live]);
        for idx in w[0]..w[1] {
            if fires(&z, &bias, l, idx) {
                l += 1;
            }
            run[l] += 1;
        }
        for (m, r) in most.iter_mut().zip(run) {
            *m = (*m).max(r);
        }
    }
    if let Some(k) = (1..live).find(|&k| most[k] <= BLIP_STEPS) {
        for (model, _, labels) in members.iter_mut() {
            let w = model.generator_storage(k - 1).to_vec();
            model.merge_into(k - 1, &w);
            for l in labels.iter_mut().filter(|l| usize::from(**l) >= k) {
                *l -= 1;
            }
        }
        return Ok(changed + calibrate_passes(members, weights, ticker)?);
    }
    Ok(changed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{GrpConfig, InputNormalisation, ResponsibilityRule};
    use crate::model::{Grp, LayerValues};
    use crate::stages::no_stages;

    /// Two generators `G⁰ = x₀`, `G¹ = −x₀` and sequences that switch from the first to the
    /// second law when the ramp `x₁` passes 0.5 (each sequence at its own speed), while the
    /// trained detector looks only at `x₀`: calibration finds the single input that decides
    /// and a threshold between the last sample before and the first after every switch, so the
    /// latched model reproduces the targets exactly.
    #[test]
    fn a_useless_detector_becomes_the_input_that_decides() {
        let mut model = three_layers();
        model
            .set_generator_weights(0, &[1.0, 0.0, 0.0, 0.0])
            .unwrap();
        model
            .set_generator_weights(1, &[-1.0, 0.0, 0.0, 0.0])
            .unwrap();
        model
            .set_generator_weights(2, &[5.0, 0.0, 0.0, 0.0])
            .unwrap();
        model.set_rp_weights(1, &[1.0, 0.0, 0.0, 0.0]).unwrap(); // reads x₀ only
        model.set_rp_weights(2, &[0.0, 0.0, 0.0, 0.0]).unwrap(); // never fires at c = 0
        model.rp_bias = vec![0.0, 0.3, -1.0];
        let (x, t, offsets) = ramp_switches();
        let before = latched_sq_error(&model, &x, &t, &offsets);
        assert!(before > 1.0, "{before}");
        assert!(calibrate_one(&mut model, &x, &t, &offsets) >= 1);
        assert_eq!(latched_sq_error(&model, &x, &t, &offsets), 0.0);
        let r = model.rp_weights(1);
        assert_eq!(r.iter().filter(|w| **w != 0.0).count(), 1, "{r:?}");
        assert!(r[3] > 0.0, "the diagonal weight of x₁, rising: {r:?}");
        // The last layer would only make things worse: it is never reached, and retired.
        assert_eq!(model.live_layers(), 2);
        // A second calibration finds nothing to improve.
        let again = model.clone();
        calibrate_one(&mut model, &x, &t, &offsets);
        assert_eq!(latched_sq_error(&model, &x, &t, &offsets), 0.0);
        assert_eq!(model.rp_weights(1), again.rp_weights(1));
    }

    /// Layers 1 and 2 fit the same law, so calibration is indifferent to when layer 2 takes
    /// over from layer 1 and puts its switch one step after layer 1's: a layer in charge for
    /// one step of every sequence, which is retired (layer 2 moves down to 1, generator 0
    /// stays); the recalibrated pair of laws still fits exactly.
    #[test]
    fn a_layer_in_charge_for_one_step_is_retired() {
        let mut model = three_layers();
        for (k, w) in [(0, 1.0), (1, -1.0), (2, -1.0)] {
            model.set_generator_weights(k, &[w, 0.0, 0.0, 0.0]).unwrap();
        }
        let (x, t, offsets) = ramp_switches();
        let mut labels = Vec::new();
        for w in offsets.windows(2) {
            let len = w[1] - w[0];
            labels.extend((0..len).map(|i| (3 * i / len) as u8));
        }
        let mut m = model.clone();
        calibrate(
            &mut [(&mut m, (&x, &t, &offsets), &mut labels)],
            &[1.0],
            &no_stages,
        )
        .unwrap();
        assert_eq!(m.live_layers(), 2);
        assert_eq!(m.generator_weights(0), model.generator_weights(0));
        assert_eq!(m.generator_weights(1), model.generator_weights(2));
        assert_eq!(latched_sq_error(&m, &x, &t, &offsets), 0.0);
        // The labels follow: none is left on the retired layer.
        assert_eq!(labels.iter().copied().max(), Some(1));
    }

    /// A latched model of 3 layers on 2 raw inputs.
    fn three_layers() -> Grp {
        let cfg = GrpConfig {
            layers: 3,
            inputs: 2,
            responsibility: ResponsibilityRule::Latched,
            input_normalisation: InputNormalisation::None,
            target_scale: 1.0,
            ..GrpConfig::default()
        };
        Grp::new(&cfg.validate().unwrap(), 1)
    }

    /// Five sequences that switch from `x₀` to `−x₀` when the ramp `x₁` passes 0.5.
    fn ramp_switches() -> (Vec<f64>, Vec<f64>, Vec<usize>) {
        let (mut x, mut t, mut offsets) = (Vec::new(), Vec::new(), vec![0]);
        for q in 0..5 {
            let steps = 40 + 7 * q;
            for i in 0..steps {
                let x0 = 0.5 + 0.4 * ((i as f64) * 0.3 + q as f64).sin();
                let x1 = i as f64 / steps as f64;
                x.extend([x0, x1]);
                t.push(if x1 > 0.5 { -x0 } else { x0 });
            }
            offsets.push(t.len());
        }
        (x, t, offsets)
    }

    fn calibrate_one(model: &mut Grp, x: &[f64], t: &[f64], offsets: &[usize]) -> usize {
        calibrate(
            &mut [(model, (x, t, offsets), &mut Vec::new())],
            &[1.0],
            &no_stages,
        )
        .unwrap()
    }

    fn latched_sq_error(model: &Grp, x: &[f64], t: &[f64], offsets: &[usize]) -> f64 {
        let mut v = LayerValues::for_model(model);
        let mut sq = 0.0;
        for w in offsets.windows(2) {
            v.reset();
            for idx in w[0]..w[1] {
                model.forward(&x[idx * 2..idx * 2 + 2], &mut v).unwrap();
                sq += (v.total - t[idx]).powi(2);
            }
        }
        sq
    }
}
