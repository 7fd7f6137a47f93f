//! Retiring layers the data does not need (`segments` reference, `merge_tolerance`).
//!
//! Hard EM from equal time bins leaves layers that split one law in two: the segmentation never
//! joins two segments, since each generator was trained on its own. After the last
//! segmentation, every pair of neighbouring segments (k, k + 1) is tried as one: a single
//! generator, started from the better of the two, is refitted on the samples of both for as
//! many episodes as the training has (`episodes`, at most [`MAX_REFIT_EPISODES`]), and the
//! pair's squared error `E_k + E_{k+1}` is compared with the refitted one's `E_{k∪k+1}`. The
//! cheapest merge is made when
//!
//! `E_{k∪k+1} − (E_k + E_{k+1}) ≤ merge_tolerance · E`,
//!
//! `E` the training squared error of all segments (scaled units), and the search starts again,
//! until no merge is that cheap. Merging k + 1 into k moves every later layer down by one; the
//! last layer is retired: generator 0, switch detector 0 with intercept [`RETIRED_BIAS`], so the
//! latched rule never reaches it. Deterministic (the refits are seeded, and run in parallel:
//! the same bits for any thread count).

use crate::config::{GrpConfig, ReferenceRule, ResponsibilityRule};
use crate::error::GrpError;
use crate::model::Grp;
use crate::stages::{Stage, StageObserver, Ticker};
use crate::train::{Data, Sequence, Trainer};
use rayon::prelude::*;

/// The intercept of a retired layer's switch detector: `σ(−1000)` is 0, so the layer is never
/// reached. A layer is retired when its detector's intercept is at or below it and its
/// generator is 0.
pub const RETIRED_BIAS: f64 = -1e3;

/// The most episodes a merge candidate's refit runs (fewer when the training has fewer): a
/// merge search takes seconds, not as long as a training of a million episodes.
pub const MAX_REFIT_EPISODES: usize = 1000;

impl Grp {
    /// Layers the latched rule can reach: those before the first retired one (see
    /// `merge_tolerance` in [`GrpConfig`]); `layers()` when none is retired.
    pub fn live_layers(&self) -> usize {
        (1..self.layers())
            .find(|&k| {
                self.rp_bias[k] <= RETIRED_BIAS
                    && self.generator_storage(k).iter().all(|w| *w == 0.0)
            })
            .unwrap_or(self.layers())
    }
}

/// `e[r m + j]`: generator j's squared error summed over the samples whose label `row` maps to
/// row r (`None`: left out), scaled units; `rows` rows.
pub(crate) fn table(
    model: &Grp,
    (x, t): (&[f64], &[f64]),
    labels: &[u8],
    rows: usize,
    row: impl Fn(u8) -> Option<usize>,
) -> Result<Vec<f64>, GrpError> {
    let (m, n) = (model.layers(), model.inputs());
    let (mut g, mut b, mut sig, mut pi) = (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    let mut exps = vec![0.0; 2 * n];
    let mut e = vec![0.0; rows * m];
    for ((xs, &ti), r) in x.chunks_exact(n).zip(t).zip(labels.iter().map(|&l| row(l))) {
        let Some(r) = r else { continue };
        model.forward_scaled(xs, &mut exps, &mut g, &mut b, &mut sig, &mut pi, &mut 0)?;
        for (e, g) in e[r * m..][..m].iter_mut().zip(&g) {
            *e += model.scaled_residual(ti, *g).powi(2);
        }
    }
    Ok(e)
}

/// One generator, started from generator `start`'s weights, refitted on the samples labelled
/// `k` or `k + 1`: its weights (storage layout) and its squared error there.
fn refit(
    model: &Grp,
    data: Data<'_>,
    labels: &[u8],
    k: u8,
    start: usize,
    seed: u64,
) -> Result<Refit, GrpError> {
    let in_pair = |l: u8| l == k || l == k + 1;
    let sub = refit_where(
        model,
        data,
        |i| in_pair(labels[i]),
        start,
        seed,
        model.config.episodes,
    )?;
    let e = table(&sub, (data.0, data.1), labels, 1, |l| {
        in_pair(l).then_some(0)
    })?;
    Ok((sub.generator_storage(0).to_vec(), e[0]))
}

/// A one-layer model whose generator, started from generator `start`'s weights, is refitted on
/// the samples `keep` selects (sequence by sequence, in time order) for `episodes` episodes (at
/// most [`MAX_REFIT_EPISODES`]), seeded by `seed`.
pub(crate) fn refit_where(
    model: &Grp,
    (x, t, offsets): Data<'_>,
    keep: impl Fn(usize) -> bool,
    start: usize,
    seed: u64,
    episodes: usize,
) -> Result<Grp, GrpError> {
    let n = model.inputs();
    let cfg = GrpConfig {
        layers: 1,
        reference: ReferenceRule::PerStep,
        responsibility: ResponsibilityRule::Softmax,
        calibrate_switches: false,
        merge_tolerance: 0.0,
        ..model.config.clone()
    }
    .validate()?;
    let mut sub = Grp::new(&cfg, seed);
    sub.set_input_scale(model.input_scale())?;
    sub.set_generator_weights(0, &model.generator_weights(start))?;
    // The samples, sequence by sequence in time order, in physical units.
    let (ts, scale) = (model.target_scale(), model.input_scale());
    let seqs: Vec<Sequence> = offsets
        .windows(2)
        .filter_map(|w| {
            let mut s = Sequence {
                inputs: Vec::new(),
                targets: Vec::new(),
            };
            for idx in (w[0]..w[1]).filter(|&i| keep(i)) {
                let row = &x[idx * n..(idx + 1) * n];
                s.inputs.extend(row.iter().zip(scale).map(|(v, s)| v * s));
                s.targets.push(t[idx] * ts);
            }
            (!s.targets.is_empty()).then_some(s)
        })
        .collect();
    let mut tr = Trainer::with_model(sub, &seqs, seed)?;
    for _ in 0..episodes.min(MAX_REFIT_EPISODES) {
        tr.run_episode()?;
    }
    Ok(tr.into_model())
}

/// A refitted generator (storage layout) and its squared error on the pair's samples.
type Refit = (Vec<f64>, f64);

/// One learner of a merge: its model, its data and its segment labels (the same labels for
/// every learner merged together).
pub(crate) type Member<'a> = (&'a mut Grp, Data<'a>, &'a mut Vec<u8>);

/// Merges neighbouring segments while one is cheap enough (see the module doc) for every
/// member, in every member; the labels are relabelled in place. Returns how many layers were
/// retired.
/// Reports the stage to `observer` ([`Stage::Merge`], one unit per refit) when it runs.
pub(crate) fn merge(
    members: &mut [Member<'_>],
    tolerance: f64,
    observer: StageObserver<'_>,
) -> Result<usize, GrpError> {
    if members.is_empty() || tolerance <= 0.0 {
        return Ok(0);
    }
    let ticker = Ticker::start(observer, Stage::Merge, None);
    let retired = merge_rounds(members, tolerance, ticker)?;
    ticker.finish(retired);
    Ok(retired)
}

fn merge_rounds(
    members: &mut [Member<'_>],
    tolerance: f64,
    ticker: Ticker<'_>,
) -> Result<usize, GrpError> {
    let Some(first) = members.first() else {
        return Ok(0);
    };
    let m = first.0.layers();
    // Labels only advance, so the labels no sequence reaches are the last ones: retired at once.
    let reached = first
        .2
        .iter()
        .map(|&l| usize::from(l) + 1)
        .max()
        .unwrap_or(1);
    let mut retired = 0;
    for k in (reached.max(1)..first.0.live_layers()).rev() {
        for (model, _, _) in members.iter_mut() {
            model.retire(k);
        }
        retired += 1;
    }
    // refits[j][k]: member j's refit of pair (k, k + 1), kept while neither segment changes.
    let pairs = members[0].0.live_layers() - 1;
    let mut refits: Vec<Vec<Option<Refit>>> = vec![vec![None; pairs]; members.len()];
    loop {
        // The cheapest pair by the largest share of a member's error it adds.
        let mut best: Option<(f64, usize)> = None;
        let mut ok = vec![true; refits[0].len()];
        let mut worst = vec![f64::NEG_INFINITY; ok.len()];
        let tables = members
            .par_iter()
            .map(|(model, (x, t, _), labels)| {
                table(model, (x, t), labels, m, |l| Some(usize::from(l)))
            })
            .collect::<Result<Vec<_>, _>>()?;
        // The refits not kept from the last round, all in parallel (each seeded on its own).
        let todo: Vec<(usize, usize)> = (refits.iter().enumerate())
            .flat_map(|(j, r)| {
                (0..r.len())
                    .filter(|&k| r[k].is_none())
                    .map(move |k| (j, k))
            })
            .collect();
        let done = todo
            .par_iter()
            .map(|&(j, k)| {
                let ((model, data, labels), e) = (&members[j], &tables[j]);
                // Start from the generator that fits both segments better.
                let both = |g: usize| e[k * m + g] + e[(k + 1) * m + g];
                let start = if both(k + 1) < both(k) { k + 1 } else { k };
                let seed = model.episodes_trained as u64;
                let r = refit(model, *data, labels, k as u8, start, seed);
                ticker.tick(1);
                r
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (&(j, k), r) in todo.iter().zip(done) {
            refits[j][k] = Some(r);
        }
        for (e, refits) in tables.iter().zip(&refits) {
            let own = |l: usize| e[l * m + l];
            let total: f64 = (0..m).map(own).sum();
            for (k, slot) in refits.iter().enumerate() {
                let cost = slot.as_ref().map_or(f64::INFINITY, |r| r.1) - (own(k) + own(k + 1));
                ok[k] &= cost <= tolerance * total;
                worst[k] = worst[k].max(cost / total);
            }
        }
        for k in 0..ok.len() {
            if ok[k] && best.is_none_or(|b| worst[k] < b.0) {
                best = Some((worst[k], k));
            }
        }
        let Some((_, k)) = best else { break };
        for ((model, _, labels), refits) in members.iter_mut().zip(refits.iter_mut()) {
            let Some((w, _)) = refits[k].take() else {
                return Ok(retired);
            };
            model.merge_into(k, &w);
            for l in labels.iter_mut().filter(|l| usize::from(**l) > k) {
                *l -= 1;
            }
            // Pairs k − 1 and k are new; pair k + 1 is gone; the later ones move down by one.
            refits.remove(k);
            let end = (k + 1).min(refits.len());
            refits[k.saturating_sub(1)..end].fill(None);
        }
        retired += 1;
    }
    Ok(retired)
}

impl Grp {
    /// Layer k + 1 merged into k: generator k becomes `w` (storage layout), the layers after
    /// k + 1 move down by one with their switch detectors, and the last layer is retired.
    pub(crate) fn merge_into(&mut self, k: usize, w: &[f64]) {
        let (m, nn) = (self.layers(), self.inputs().pow(2));
        self.gen_w[k * nn..(k + 1) * nn].copy_from_slice(w);
        self.gen_w.copy_within((k + 2) * nn..m * nn, (k + 1) * nn);
        self.rp_w.copy_within((k + 2) * nn..m * nn, (k + 1) * nn);
        self.rp_bias.copy_within(k + 2..m, k + 1);
        self.retire(m - 1);
    }

    /// Layer k is never reached again: generator and switch detector 0, intercept
    /// [`RETIRED_BIAS`].
    fn retire(&mut self, k: usize) {
        let nn = self.inputs().pow(2);
        self.gen_w[k * nn..(k + 1) * nn].fill(0.0);
        self.rp_w[k * nn..(k + 1) * nn].fill(0.0);
        self.rp_bias[k] = RETIRED_BIAS;
    }
}
