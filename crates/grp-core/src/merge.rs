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
//! latched rule never reaches it. Deterministic (the refits are seeded).

use crate::config::{GrpConfig, ReferenceRule, ResponsibilityRule};
use crate::error::GrpError;
use crate::model::Grp;
use crate::train::{Sequence, Trainer};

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
fn table(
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
            *e += (ti - g) * (ti - g);
        }
    }
    Ok(e)
}

/// One generator, started from generator `start`'s weights, refitted on the samples labelled
/// `k` or `k + 1`: its weights (storage layout) and its squared error there.
fn refit(
    model: &Grp,
    (x, t, offsets): (&[f64], &[f64], &[usize]),
    labels: &[u8],
    k: u8,
    start: usize,
    seed: u64,
) -> Result<(Vec<f64>, f64), GrpError> {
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
    let in_pair = |l: u8| l == k || l == k + 1;
    // The pair's samples, sequence by sequence in time order, in physical units.
    let (ts, scale) = (model.target_scale(), model.input_scale());
    let seqs: Vec<Sequence> = offsets
        .windows(2)
        .filter_map(|w| {
            let mut s = Sequence {
                inputs: Vec::new(),
                targets: Vec::new(),
            };
            for idx in (w[0]..w[1]).filter(|&i| in_pair(labels[i])) {
                let row = &x[idx * n..(idx + 1) * n];
                s.inputs.extend(row.iter().zip(scale).map(|(v, s)| v * s));
                s.targets.push(t[idx] * ts);
            }
            (!s.targets.is_empty()).then_some(s)
        })
        .collect();
    let mut tr = Trainer::with_model(sub, &seqs, seed)?;
    for _ in 0..model.config.episodes.min(MAX_REFIT_EPISODES) {
        tr.run_episode()?;
    }
    let sub = tr.into_model();
    let e = table(&sub, (x, t), labels, 1, |l| in_pair(l).then_some(0))?;
    Ok((sub.generator_storage(0).to_vec(), e[0]))
}

/// Merges neighbouring segments while one is cheap enough (see the module doc); `labels` are
/// relabelled in place. Returns how many layers were retired.
pub(crate) fn merge(
    model: &mut Grp,
    data: (&[f64], &[f64], &[usize]),
    labels: &mut [u8],
    tolerance: f64,
    seed: u64,
) -> Result<usize, GrpError> {
    let (x, t, _) = data;
    let m = model.layers();
    if tolerance <= 0.0 {
        return Ok(0);
    }
    // Labels only advance, so the labels no sequence reaches are the last ones: retired at once.
    let reached = labels
        .iter()
        .map(|&l| usize::from(l) + 1)
        .max()
        .unwrap_or(1);
    let mut retired = 0;
    for k in (reached.max(1)..model.live_layers()).rev() {
        model.retire(k);
        retired += 1;
    }
    // refits[k]: the refit of pair (k, k + 1), kept while neither segment changes.
    let mut refits: Vec<Option<(Vec<f64>, f64)>> = vec![None; model.live_layers() - 1];
    loop {
        let e = table(model, (x, t), labels, m, |l| Some(usize::from(l)))?;
        let own = |l: usize| e[l * m + l];
        let total: f64 = (0..m).map(own).sum();
        let mut best: Option<(f64, usize)> = None;
        for (k, slot) in refits.iter_mut().enumerate() {
            if slot.is_none() {
                // Start from the generator that fits both segments better.
                let both = |j: usize| e[k * m + j] + e[(k + 1) * m + j];
                let start = if both(k + 1) < both(k) { k + 1 } else { k };
                *slot = Some(refit(model, data, labels, k as u8, start, seed)?);
            }
            let cost = slot.as_ref().map_or(f64::INFINITY, |r| r.1) - (own(k) + own(k + 1));
            if cost <= tolerance * total && best.is_none_or(|b| cost < b.0) {
                best = Some((cost, k));
            }
        }
        let Some((_, k)) = best else { break };
        let Some((w, _)) = refits[k].take() else {
            break;
        };
        model.merge_into(k, &w);
        for l in labels.iter_mut().filter(|l| usize::from(**l) > k) {
            *l -= 1;
        }
        retired += 1;
        // Pairs k − 1 and k are new; pair k + 1 is gone; the later ones move down by one.
        refits.remove(k);
        let end = (k + 1).min(refits.len());
        refits[k.saturating_sub(1)..end].fill(None);
    }
    Ok(retired)
}

impl Grp {
    /// Layer k + 1 merged into k: generator k becomes `w` (storage layout), the layers after
    /// k + 1 move down by one with their switch detectors, and the last layer is retired.
    fn merge_into(&mut self, k: usize, w: &[f64]) {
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
