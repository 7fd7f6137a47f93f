//! Splitting segments that hold two laws (`segments` reference, `split_tolerance`).
//!
//! Hard EM from equal time bins can settle with one segment over two laws whose change the
//! bins never came near: each generator fits the samples it was given, so no boundary moves
//! towards the change (the target controller's phases 3 and 4 are such a pair: the extension
//! term starts from zero, so the torque does not jump where it switches on). After the merge,
//! every live segment k is therefore tried as two: in every sequence its run of steps is cut at
//! the half; two generators, started from generator k, are refitted on the two halves
//! (`split_refit_episodes` episodes each); the cut of each run is re-decided between the two
//! by the left-to-right segmentation of their (weighted) errors, and the two are refitted on
//! the new halves ([`SPLIT_ROUNDS`] times). A candidate whose smaller half holds less than
//! [`MIN_SPLIT_SHARE`] of the segment is dropped. Generator k refitted alone on the whole
//! segment, for as many episodes, is the reference: the candidate saves, for learner j,
//!
//! `g_j = (E_k − (E_a + E_b)) / E_j`,
//!
//! `E_j` that learner's training squared error of all segments (scaled units; at least a
//! millionth of its targets' sum of squares about their mean), and is worth making when
//! `max_j g_j > split_tolerance` — the rule by which the merge keeps two segments apart, so
//! the merge would not undo it. The candidates worth making are made largest saving first, as
//! many as there are retired layers: layer k becomes the first half, a new layer k + 1 the
//! second (with a copy of k's switch detector), the later layers move up by one. Halves are not
//! split again. Deterministic (the refits are seeded, and run in parallel: the same bits for any
//! thread count); learners segmented together are split together, on their weighted errors.

use crate::error::GrpError;
use crate::merge::{Member, refit_where, table};
use crate::model::Grp;
use crate::segment;
use crate::shared::{error_floor, error_weights};
use crate::stages::{Stage, StageObserver, Ticker};
use crate::train::sample_costs;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Times the cut of a split candidate is re-decided between its two halves' generators.
pub const SPLIT_ROUNDS: usize = 2;

/// Refits of one split candidate per learner: two halves, refitted once and again after each
/// of the [`SPLIT_ROUNDS`], and the whole segment refitted alone as the reference.
pub const SPLIT_REFITS: usize = 2 * (1 + SPLIT_ROUNDS) + 1;

/// The least share of a segment's samples each half of a split must hold: a half of a few
/// steps at a change of law is a transient, not a law of its own.
pub const MIN_SPLIT_SHARE: f64 = 0.1;

/// Splits segments that save enough (see the module doc), the largest saving first, as many as
/// there are retired layers, in every member alike; the labels are relabelled in place. Returns
/// how many splits were made.
/// Reports the stage to `observer` ([`Stage::Split`], [`SPLIT_REFITS`] units per live segment
/// and member: a candidate dropped early counts the refits it skipped as done) when it runs.
pub(crate) fn split(
    members: &mut [Member<'_>],
    tolerance: f64,
    observer: StageObserver<'_>,
) -> Result<usize, GrpError> {
    let Some(first) = members.first() else {
        return Ok(0);
    };
    let (live, m) = (first.0.live_layers(), first.0.layers());
    if tolerance <= 0.0 || live == m {
        return Ok(0);
    }
    let per_candidate = (SPLIT_REFITS * members.len()) as u64;
    let ticker = Ticker::start(observer, Stage::Split, Some(live as u64 * per_candidate));
    let errors = Errors::of(members)?;
    // Every segment's candidate in parallel (each refit seeded on its own: the same bits for
    // any thread count).
    let mut found: Vec<Candidate> = (0..live)
        .into_par_iter()
        .map(|k| {
            let spent = AtomicU64::new(0);
            let tick = |by: u64| {
                spent.fetch_add(by, Ordering::Relaxed);
                ticker.tick(by);
            };
            let c = candidate(members, &errors, k, tolerance, &tick)?;
            ticker.tick(per_candidate.saturating_sub(spent.into_inner()));
            Ok(c)
        })
        .collect::<Result<Vec<_>, GrpError>>()?
        .into_iter()
        .flatten()
        .collect();
    found.sort_by(|a, b| b.gain.total_cmp(&a.gain));
    found.truncate(m - live);
    // From the last segment to the first, so that each candidate's segment keeps its index.
    found.sort_by_key(|c| std::cmp::Reverse(c.k));
    for c in &found {
        for ((model, _, labels), [a, b]) in members.iter_mut().zip(&c.generators) {
            model.split_at(c.k, a, b);
            for (l, s) in labels.iter_mut().zip(&c.side) {
                if usize::from(*l) > c.k || *s == 1 {
                    *l += 1;
                }
            }
        }
    }
    ticker.finish(found.len());
    Ok(found.len())
}

/// A split worth making: segment `k`, the largest share of a member's error it saves, which
/// half each sample falls in (`side`: 0 or 1 in segment k, 2 elsewhere) and each member's two
/// generators (storage layout).
struct Candidate {
    k: usize,
    gain: f64,
    side: Vec<u8>,
    generators: Vec<[Vec<f64>; 2]>,
}

/// What every candidate is measured against, from the segmentation before any split: each
/// member's training squared error (at least its floor), the weights of the shared
/// segmentation and their weighted switch penalty.
struct Errors {
    totals: Vec<f64>,
    weights: Vec<f64>,
    penalty: f64,
}

impl Errors {
    fn of(members: &[Member<'_>]) -> Result<Errors, GrpError> {
        let m = members[0].0.layers();
        let mut totals = Vec::with_capacity(members.len());
        for (model, (x, t, _), labels) in members {
            let e = table(model, (x, t), labels, m, |l| Some(usize::from(l)))?;
            let total = (0..m).map(|l| e[l * m + l]).sum::<f64>();
            totals.push(total.max(error_floor(t)));
        }
        let targets: Vec<&[f64]> = members.iter().map(|(_, (_, t, _), _)| *t).collect();
        let weights = error_weights(&totals, &targets);
        let penalty = members
            .iter()
            .zip(&weights)
            .map(|((model, _, _), w)| w * model.config.switch_penalty)
            .sum();
        Ok(Errors {
            totals,
            weights,
            penalty,
        })
    }
}

/// Segment k tried as two: the split, if it is worth making.
fn candidate(
    members: &[Member<'_>],
    errors: &Errors,
    k: usize,
    tolerance: f64,
    tick: &(dyn Fn(u64) + Sync),
) -> Result<Option<Candidate>, GrpError> {
    let offsets = members[0].1.2;
    let Errors {
        totals,
        weights,
        penalty,
    } = errors;
    let labels = &members[0].2;
    // The run of label k in every sequence (labels only advance: one run per sequence).
    let runs: Vec<(usize, usize)> = offsets
        .windows(2)
        .filter_map(|w| {
            let lo = (w[0]..w[1]).find(|&i| usize::from(labels[i]) == k)?;
            let hi = (lo..w[1])
                .find(|&i| usize::from(labels[i]) != k)
                .unwrap_or(w[1]);
            Some((lo, hi))
        })
        .collect();
    if runs.iter().all(|(lo, hi)| hi - lo < 2) {
        return Ok(None);
    }
    // side[i]: 0 or 1 for the samples of segment k (first or second half), 2 elsewhere.
    let mut side = vec![2u8; labels.len()];
    for &(lo, hi) in &runs {
        for (t, s) in side[lo..hi].iter_mut().enumerate() {
            *s = u8::from(2 * t >= hi - lo);
        }
    }
    let config = &members[0].0.config;
    let episodes = config.episodes.min(config.split_refit_episodes);
    let refit_halves = |side: &[u8]| -> Result<Vec<[Grp; 2]>, GrpError> {
        members
            .par_iter()
            .map(|(model, data, _)| {
                let seed = model.episodes_trained as u64;
                let half = |h: u8| {
                    let r = refit_where(model, *data, |i| side[i] == h, k, seed, episodes);
                    tick(1);
                    r
                };
                let (a, b) = rayon::join(|| half(0), || half(1));
                Ok([a?, b?])
            })
            .collect()
    };
    let mut halves = refit_halves(&side)?;
    let (mut cost, mut e) = (Vec::new(), Vec::new());
    let mut dp = segment::Scratch::default();
    for _ in 0..SPLIT_ROUNDS {
        for &(lo, hi) in &runs {
            cost.clear();
            cost.resize(2 * (hi - lo), 0.0);
            for (((_, (x, t, _), _), pair), w) in members.iter().zip(&halves).zip(weights) {
                for (h, sub) in pair.iter().enumerate() {
                    sample_costs(sub, (x, t), lo..hi, 1, &mut e)?;
                    for (c, e) in cost[h..].iter_mut().step_by(2).zip(&e) {
                        *c += w * e;
                    }
                }
            }
            segment::left_to_right(&cost, 2, *penalty, &mut dp, &mut side[lo..hi]);
        }
        // Either half a sliver (at most one generator serves the segment): nothing to split.
        let second = side.iter().filter(|&&s| s == 1).count();
        let all = side.iter().filter(|&&s| s < 2).count();
        if (second.min(all - second) as f64) < MIN_SPLIT_SHARE * all as f64 {
            return Ok(None);
        }
        halves = refit_halves(&side)?;
    }
    // The reference: generator k refitted alone on the whole segment, as long.
    let gains = (members.par_iter().zip(&halves).zip(totals))
        .map(|(((model, data, labels), pair), total)| {
            let seed = model.episodes_trained as u64;
            let one = refit_where(model, *data, |i| side[i] < 2, k, seed, episodes)?;
            tick(1);
            let (x, t, _) = *data;
            let e_one = table(&one, (x, t), labels, 1, |l| {
                (usize::from(l) == k).then_some(0)
            })?[0];
            let (mut e_two, mut e) = (0.0, Vec::new());
            for &(lo, hi) in &runs {
                for (h, sub) in pair.iter().enumerate() {
                    sample_costs(sub, (x, t), lo..hi, 1, &mut e)?;
                    e_two += (e.iter().zip(&side[lo..hi]))
                        .filter(|(_, s)| usize::from(**s) == h)
                        .map(|(e, _)| e)
                        .sum::<f64>();
                }
            }
            Ok((e_one - e_two) / total)
        })
        .collect::<Result<Vec<f64>, GrpError>>()?;
    let gain = gains.into_iter().fold(f64::NEG_INFINITY, f64::max);
    Ok((gain > tolerance).then(|| Candidate {
        k,
        gain,
        side,
        generators: halves
            .iter()
            .map(|[a, b]| [a, b].map(|g| g.generator_storage(0).to_vec()))
            .collect(),
    }))
}

impl Grp {
    /// Layer k split in two: generator k becomes `a`, a new layer k + 1 gets generator `b` and
    /// a copy of k's switch detector, the later live layers move up by one (the first retired
    /// layer is taken; there must be one).
    fn split_at(&mut self, k: usize, a: &[f64], b: &[f64]) {
        let (live, nn) = (self.live_layers(), self.inputs().pow(2));
        debug_assert!(live < self.layers() && k < live);
        self.gen_w
            .copy_within((k + 1) * nn..live * nn, (k + 2) * nn);
        self.rp_w.copy_within(k * nn..live * nn, (k + 1) * nn);
        self.rp_bias.copy_within(k..live, k + 1);
        self.gen_w[k * nn..(k + 1) * nn].copy_from_slice(a);
        self.gen_w[(k + 1) * nn..(k + 2) * nn].copy_from_slice(b);
    }
}

#[cfg(test)]
mod tests;
