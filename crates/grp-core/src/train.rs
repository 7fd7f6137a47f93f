//! Online training: [`Trainer`] (step by step), [`train`] (whole runs with an observer) and
//! [`fit_report`].

use std::ops::ControlFlow;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::GrpError;
use crate::config::{InputNormalisation, ReferenceRule, ResponsibilityRule, ValidConfig};
use crate::kernel::{Loc, Scratch, Step};
use crate::model::{Grp, check_inputs};
use crate::segment;
use crate::stages::{StageObserver, no_stages};
use crate::unit;

/// One demonstration sequence (e.g. one swing): T samples of n inputs and a target each.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Sequence {
    /// Inputs, row-major, length T·n (sample t is `inputs[t*n..(t+1)*n]`), physical units.
    pub inputs: Vec<f64>,
    /// Targets, length T, physical units (e.g. N·m).
    pub targets: Vec<f64>,
}

impl Sequence {
    /// Number of samples T.
    pub fn len(&self) -> usize {
        self.targets.len()
    }
    /// True when the sequence has no samples.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }
}

/// Metrics of one training episode, computed from the online predictions (each sample's
/// prediction is made just before its update).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeMetrics {
    /// 0-based index of the episode.
    pub episode: usize,
    /// Samples in the episode.
    pub samples: usize,
    /// RMSE of the output `Σ G^k π^k` (predicted responsibilities) vs the target, physical units.
    pub rmse: f64,
    /// RMSE of `Σ G^k r_RP^k` (reference responsibilities) vs the target, physical units.
    pub rmse_reference: f64,
    /// Mean responsibility π^k per layer (as it weights the output).
    pub mean_responsibility: Vec<f64>,
    /// Mean reference responsibility r_RP^k per layer.
    pub mean_reference_responsibility: Vec<f64>,
    /// γ used during this episode (γ is multiplied by β after it).
    pub gamma: f64,
}

/// What one online update saw (before it changed the weights), physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateInfo {
    /// Output `Σ G^k π^k` before the update.
    pub prediction: f64,
    /// `Σ G^k r_RP^k` before the update.
    pub reference_prediction: f64,
}

/// Result of [`train`].
#[derive(Clone, Debug)]
pub struct TrainOutcome {
    /// The trained model.
    pub model: Grp,
    /// Metrics of every episode run.
    pub history: Vec<EpisodeMetrics>,
    /// True when the observer stopped training before `episodes`.
    pub stopped_early: bool,
}

/// The online learner. Owns a normalised copy of the data and every buffer an update needs.
#[derive(Clone, Debug)]
pub struct Trainer {
    model: Grp,
    /// All sequences' inputs, normalised, concatenated.
    pub(crate) data_x: Vec<f64>,
    /// All targets, divided by `target_scale`.
    pub(crate) data_t: Vec<f64>,
    /// Sample offsets of the sequences (len = sequences + 1).
    pub(crate) offsets: Vec<usize>,
    order: Vec<usize>,
    rng: ChaCha8Rng,
    xbuf: Vec<f64>,
    s: Scratch,
    /// The instruction set the update kernel runs with (detected once; every choice gives the
    /// same bits, see [`step`]).
    pub(crate) arch: pulp::Arch,
    sample_in_episode: usize,
    acc_sq: f64,
    acc_ref_sq: f64,
    acc_pi: Vec<f64>,
    acc_rref: Vec<f64>,
    /// Segment label of every sample (`segments` reference; empty otherwise).
    pub(crate) labels: Vec<u8>,
    /// The latched rule's layer in charge in the current sequence.
    latch: usize,
    /// Segmented, merged and calibrated together with other learners ([`crate::SharedTrainer`]),
    /// not on its own.
    pub(crate) shared: bool,
}

/// A trainer's normalised inputs (n per sample), scaled targets and sequence offsets.
pub(crate) type Data<'a> = (&'a [f64], &'a [f64], &'a [usize]);

/// Validates shapes and finiteness of the data.
pub(crate) fn validate_data(data: &[Sequence], n: usize) -> Result<(), GrpError> {
    if data.is_empty() {
        return Err(GrpError::InvalidData {
            sequence: None,
            reason: "no sequences given".into(),
        });
    }
    for (s, seq) in data.iter().enumerate() {
        let bad = |reason: String| GrpError::InvalidData {
            sequence: Some(s),
            reason,
        };
        if seq.targets.is_empty() {
            return Err(bad("sequence has no samples".into()));
        }
        if seq.inputs.len() != seq.targets.len() * n {
            return Err(bad(format!(
                "inputs has length {}, expected targets.len() × n = {} × {n}",
                seq.inputs.len(),
                seq.targets.len()
            )));
        }
        if let Some(i) = seq.inputs.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "inputs[{i}] (sample {}, input {}) is not finite",
                i / n,
                i % n
            )));
        }
        if let Some(t) = seq.targets.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("targets[{t}] is not finite")));
        }
    }
    Ok(())
}

/// Per-input max |x_i| over the data (1 where it is 0).
pub fn fit_max_abs(data: &[Sequence], n: usize) -> Vec<f64> {
    let mut scale = vec![0.0f64; n];
    for seq in data {
        for row in seq.inputs.chunks_exact(n) {
            for (s, x) in scale.iter_mut().zip(row) {
                *s = s.max(x.abs());
            }
        }
    }
    for s in &mut scale {
        if *s == 0.0 {
            *s = 1.0;
        }
    }
    scale
}

impl Trainer {
    /// A trainer for a fresh model `Grp::new(cfg, seed)`, with the input normalisation fitted to
    /// `data` (if configured). The shuffle order comes from the same seed (stream 0).
    pub fn new(cfg: &ValidConfig, data: &[Sequence], seed: u64) -> Result<Trainer, GrpError> {
        validate_data(data, cfg.inputs)?;
        let mut model = Grp::new(cfg, seed);
        if cfg.input_normalisation == InputNormalisation::MaxAbs {
            model.set_input_scale(&fit_max_abs(data, cfg.inputs))?;
        }
        Self::with_model(model, data, seed)
    }

    /// A trainer that continues from `model` (its weights, normalisation, γ and episode count
    /// are kept as they are; nothing is refitted).
    pub fn with_model(model: Grp, data: &[Sequence], seed: u64) -> Result<Trainer, GrpError> {
        let (m, n) = (model.layers(), model.inputs());
        validate_data(data, n)?;
        let mut offsets = Vec::with_capacity(data.len() + 1);
        offsets.push(0);
        let total: usize = data.iter().map(Sequence::len).sum();
        let mut data_x = Vec::with_capacity(total * n);
        let mut data_t = Vec::with_capacity(total);
        let inv_ts = 1.0 / model.target_scale();
        for seq in data {
            for row in seq.inputs.chunks_exact(n) {
                data_x.extend(row.iter().zip(&model.inv_input_scale).map(|(x, s)| x * s));
            }
            data_t.extend(seq.targets.iter().map(|t| t * inv_ts));
            offsets.push(data_t.len());
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0);
        let nn = n * n;
        let mut s = Scratch {
            gexp: vec![0.0; m * n],
            rexp: vec![0.0; m * n],
            g: vec![0.0; m],
            b: vec![0.0; m],
            sig: vec![0.0; m],
            pi: vec![0.0; m],
            err: vec![0.0; m],
            rref: vec![0.0; m],
            c: vec![0.0; n],
            d: vec![0.0; n],
            next_gen: vec![0.0; m * nn],
            next_rp: vec![0.0; m * nn],
            next_bias: vec![0.0; m],
            rp_step: vec![1.0; m],
            gdiag: vec![0.0; m * n],
            rdiag: vec![0.0; m * n],
            next_gdiag: vec![0.0; m * n],
            next_rdiag: vec![0.0; m * n],
        };
        for k in 0..m {
            let (ws, ds) = (k * nn..(k + 1) * nn, k * n..(k + 1) * n);
            unit::diagonal(&model.gen_w[ws.clone()], &mut s.gdiag[ds.clone()]);
            unit::diagonal(&model.rp_w[ws], &mut s.rdiag[ds]);
        }
        let mut trainer = Trainer {
            data_x,
            data_t,
            order: (0..data.len()).collect(),
            labels: Vec::new(),
            latch: 0,
            shared: false,
            offsets,
            rng,
            xbuf: vec![0.0; n],
            s,
            arch: unit::arch(),
            sample_in_episode: 0,
            acc_sq: 0.0,
            acc_ref_sq: 0.0,
            acc_pi: vec![0.0; m],
            acc_rref: vec![0.0; m],
            model,
        };
        if trainer.model.config.reference == ReferenceRule::Segments {
            if m > usize::from(u8::MAX) + 1 {
                return Err(GrpError::InvalidConfig {
                    field: "layers",
                    value: m.to_string(),
                    reason: "at most 256 layers with reference = \"segments\"".into(),
                });
            }
            // A fresh model starts from equal time bins; a trained one from its own segmentation.
            if trainer.model.episodes_trained == 0 {
                trainer.labels = (0..trainer.offsets.len() - 1)
                    .flat_map(|q| {
                        let len = trainer.offsets[q + 1] - trainer.offsets[q];
                        (0..len).map(move |t| (t * m / len) as u8)
                    })
                    .collect();
            } else {
                trainer.resegment()?;
            }
        }
        Ok(trainer)
    }

    /// The segment label of every training sample, sequence after sequence (`segments`
    /// reference; empty under `per_step`).
    pub fn labels(&self) -> &[u8] {
        &self.labels
    }

    /// Re-decides the segments of every training sequence with the current generators (see
    /// [`ReferenceRule::Segments`]); returns the number of samples per label.
    pub fn resegment(&mut self) -> Result<Vec<usize>, GrpError> {
        // Retired layers are never given a segment.
        let live = self.model.live_layers();
        self.labels.resize(self.data_t.len(), 0);
        let mut cost = Vec::new();
        let mut dp = segment::Scratch::default();
        for q in 0..self.offsets.len() - 1 {
            let (lo, hi) = (self.offsets[q], self.offsets[q + 1]);
            self.segment_costs(lo..hi, live, &mut cost)?;
            segment::left_to_right(
                &cost,
                live,
                self.model.config.switch_penalty,
                &mut dp,
                &mut self.labels[lo..hi],
            );
        }
        Ok(self.label_counts())
    }

    /// Samples per label.
    pub(crate) fn label_counts(&self) -> Vec<usize> {
        let mut counts = vec![0; self.model.layers()];
        for &l in &self.labels {
            counts[usize::from(l)] += 1;
        }
        counts
    }

    /// `cost[(idx − lo) live + k]`: generator k's squared error on sample idx (scaled units),
    /// for the samples `range` and the first `live` layers (see [`sample_costs`]).
    pub(crate) fn segment_costs(
        &self,
        range: std::ops::Range<usize>,
        live: usize,
        cost: &mut Vec<f64>,
    ) -> Result<(), GrpError> {
        sample_costs(&self.model, (&self.data_x, &self.data_t), range, live, cost)
    }

    /// The normalised data, the sequence offsets and the labels, beside the model.
    pub(crate) fn parts(&mut self) -> (&mut Grp, Data<'_>, &mut Vec<u8>) {
        (
            &mut self.model,
            (&self.data_x, &self.data_t, &self.offsets),
            &mut self.labels,
        )
    }

    /// Calibrates every switch detector on the training sequences: its boundary goes where the
    /// latched controller's torque error over them is least, along the trained direction or,
    /// when that does strictly better, along a single input (exact coordinate descent; the
    /// generators unchanged; see `calibrate_switches` in [`GrpConfig`]). [`train`] calls it
    /// after the last episode when the configuration asks for it. Returns how many detectors
    /// changed; nothing happens under the other rules.
    ///
    /// Errors: [`GrpError::Overflow`] if a forward pass overflows (not for a model that trained).
    ///
    /// [`GrpConfig`]: crate::GrpConfig
    pub fn calibrate_switches(&mut self) -> Result<usize, GrpError> {
        self.calibrate_switches_with(&no_stages)
    }

    pub(crate) fn calibrate_switches_with(
        &mut self,
        stages: StageObserver<'_>,
    ) -> Result<usize, GrpError> {
        if self.model.config.responsibility != ResponsibilityRule::Latched {
            return Ok(0);
        }
        let changed = crate::switches::calibrate(&mut [self.parts()], &[1.0], stages)?;
        self.refresh_diagonals();
        Ok(changed)
    }

    /// Retires the layers the segmentation does not need: neighbouring segments are merged into
    /// one layer while a generator refitted on both adds at most `merge_tolerance` of the
    /// training squared error (see [`GrpConfig`]'s `merge_tolerance`; the later layers move down,
    /// the last is retired). [`Trainer::run_episode`] calls it after the last segmentation.
    /// Returns how many layers were retired; nothing happens under the `per_step` reference or
    /// with `merge_tolerance` 0.
    ///
    /// Errors: [`GrpError::Overflow`] if a refit or forward pass overflows.
    ///
    /// [`GrpConfig`]: crate::GrpConfig
    pub fn merge_layers(&mut self) -> Result<usize, GrpError> {
        self.merge_layers_with(&no_stages)
    }

    fn merge_layers_with(&mut self, stages: StageObserver<'_>) -> Result<usize, GrpError> {
        let tolerance = self.model.config.merge_tolerance;
        if self.labels.is_empty() || tolerance == 0.0 {
            return Ok(0);
        }
        let retired = crate::merge::merge(&mut [self.parts()], tolerance, stages)?;
        self.refresh_diagonals();
        Ok(retired)
    }

    /// Splits the segments that hold two laws, while a retired layer is free: each segment is
    /// tried as two and split when that saves more than `split_tolerance` of the training
    /// squared error (see [`GrpConfig`]'s `split_tolerance` and the `split` module doc; the
    /// later layers move up). [`Trainer::run_episode`] calls it after the merge. Returns how
    /// many splits were made; nothing happens under the `per_step` reference or with
    /// `split_tolerance` 0.
    ///
    /// Errors: [`GrpError::Overflow`] if a refit or forward pass overflows.
    ///
    /// [`GrpConfig`]: crate::GrpConfig
    pub fn split_layers(&mut self) -> Result<usize, GrpError> {
        self.split_layers_with(&no_stages)
    }

    fn split_layers_with(&mut self, stages: StageObserver<'_>) -> Result<usize, GrpError> {
        let tolerance = self.model.config.split_tolerance;
        if self.labels.is_empty() || tolerance == 0.0 {
            return Ok(0);
        }
        let made = crate::split::split(&mut [self.parts()], tolerance, stages)?;
        self.refresh_diagonals();
        Ok(made)
    }

    /// Recomputes the cached diagonals after the weights changed outside an update.
    pub(crate) fn refresh_diagonals(&mut self) {
        let n = self.model.inputs();
        let (m, s) = (&self.model, &mut self.s);
        for (ws, ds) in [(&m.gen_w, &mut s.gdiag), (&m.rp_w, &mut s.rdiag)] {
            for (w, d) in ws.chunks_exact(n * n).zip(ds.chunks_exact_mut(n)) {
                unit::diagonal(w, d);
            }
        }
    }

    /// Starts a new sequence for [`Trainer::update`]: the latched rule's layer in charge goes
    /// back to the first.
    pub fn start_sequence(&mut self) {
        self.latch = 0;
    }

    /// The model as trained so far.
    pub fn model(&self) -> &Grp {
        &self.model
    }
    /// The trained model.
    pub fn into_model(self) -> Grp {
        self.model
    }
    /// Reference responsibilities r_RP of the last update.
    pub fn last_reference_responsibility(&self) -> &[f64] {
        &self.s.rref
    }
    /// Responsibilities π (as weighting the output) of the last update, before it.
    pub fn last_responsibility(&self) -> &[f64] {
        &self.s.pi
    }

    /// One online update on a physical sample (x of length n, target in physical units): the
    /// forward pass, reference responsibilities, then one gradient step of every generator
    /// (rate `r_RP^k μ`) and every RP (rate `μ_RP`). Does not allocate. On error the weights are
    /// unchanged. Counts towards the current episode's metrics (see [`Trainer::finish_episode`]).
    /// Consecutive calls are consecutive steps of one sequence (see [`Trainer::start_sequence`]).
    /// Under the `segments` reference the sample's segment must be given:
    /// [`Trainer::update_labelled`].
    pub fn update(&mut self, x: &[f64], target: f64) -> Result<UpdateInfo, GrpError> {
        if self.model.config.reference == ReferenceRule::Segments {
            return Err(GrpError::InvalidData {
                sequence: None,
                reason: "reference = \"segments\" needs each sample's segment: call \
                         update_labelled, or train on whole sequences (run_episode)"
                    .into(),
            });
        }
        self.update_with(x, target, None)
    }

    /// [`Trainer::update`] with the sample's segment label given (0-based layer, < m): the
    /// reference responsibilities are one-hot on it, whatever the reference rule.
    pub fn update_labelled(
        &mut self,
        x: &[f64],
        target: f64,
        label: usize,
    ) -> Result<UpdateInfo, GrpError> {
        if label >= self.model.layers() {
            return Err(GrpError::InvalidData {
                sequence: None,
                reason: format!(
                    "segment label {label} is not a layer of this {}-layer model",
                    self.model.layers()
                ),
            });
        }
        self.update_with(x, target, Some(label))
    }

    fn update_with(
        &mut self,
        x: &[f64],
        target: f64,
        label: Option<usize>,
    ) -> Result<UpdateInfo, GrpError> {
        let n = self.model.inputs();
        check_inputs(x, n)?;
        if !target.is_finite() {
            return Err(GrpError::InvalidData {
                sequence: None,
                reason: format!("target {target} is not finite"),
            });
        }
        for ((b, &xi), &inv) in self.xbuf.iter_mut().zip(x).zip(&self.model.inv_input_scale) {
            *b = xi * inv;
        }
        let loc = Loc {
            episode: self.model.episodes_trained,
            sample: self.sample_in_episode,
            ..Loc::default()
        };
        let t = target / self.model.target_scale();
        let info = self.arch.dispatch(Step {
            model: &mut self.model,
            s: &mut self.s,
            x: &self.xbuf,
            t,
            label,
            latch: &mut self.latch,
            loc,
        })?;
        self.account(t, info);
        Ok(self.physical(info))
    }

    fn physical(&self, (y, yr): (f64, f64)) -> UpdateInfo {
        let ts = self.model.target_scale();
        UpdateInfo {
            prediction: y * ts,
            reference_prediction: yr * ts,
        }
    }

    fn account(&mut self, t: f64, (y, yr): (f64, f64)) {
        self.sample_in_episode += 1;
        self.acc_sq += self.model.scaled_residual(t, y).powi(2);
        self.acc_ref_sq += self.model.scaled_residual(t, yr).powi(2);
        for (a, p) in self.acc_pi.iter_mut().zip(&self.s.pi) {
            *a += p;
        }
        for (a, r) in self.acc_rref.iter_mut().zip(&self.s.rref) {
            *a += r;
        }
    }

    fn reset_episode(&mut self) {
        self.sample_in_episode = 0;
        self.acc_sq = 0.0;
        self.acc_ref_sq = 0.0;
        self.acc_pi.fill(0.0);
        self.acc_rref.fill(0.0);
    }

    /// Closes the current episode: returns its metrics (over the updates since the last
    /// episode ended), multiplies γ by β (capped by `gamma_max`) and counts the episode.
    pub fn finish_episode(&mut self) -> Result<EpisodeMetrics, GrpError> {
        let cnt = self.sample_in_episode;
        let inv = if cnt > 0 { 1.0 / cnt as f64 } else { 0.0 };
        let ts = self.model.target_scale();
        let metrics = EpisodeMetrics {
            episode: self.model.episodes_trained,
            samples: cnt,
            rmse: (self.acc_sq * inv).sqrt() * ts,
            rmse_reference: (self.acc_ref_sq * inv).sqrt() * ts,
            mean_responsibility: self.acc_pi.iter().map(|a| a * inv).collect(),
            mean_reference_responsibility: self.acc_rref.iter().map(|a| a * inv).collect(),
            gamma: self.model.gamma,
        };
        let c = &self.model.config;
        let mut g = self.model.gamma * c.beta;
        if let Some(cap) = c.gamma_max {
            g = g.min(cap);
        }
        if !g.is_finite() {
            return Err(GrpError::NonFinite {
                what: format!("gamma after episode {} (β γ overflowed)", metrics.episode),
                episode: Some(metrics.episode),
                sample: None,
                layer: None,
                hint: "lower beta or set gamma_max",
            });
        }
        self.model.gamma = g;
        self.model.episodes_trained += 1;
        self.reset_episode();
        Ok(metrics)
    }

    /// One episode: every sequence once, in a seeded shuffled order (or data order if
    /// `shuffle = false`), its samples in time order, one update per sample; then
    /// [`Trainer::finish_episode`]; then, under the `segments` reference, a new segmentation
    /// when the episode count is a multiple of `segment_every` (the first `segment_rounds`
    /// times).
    pub fn run_episode(&mut self) -> Result<EpisodeMetrics, GrpError> {
        self.run_episode_observed(&no_stages)
    }

    /// [`Trainer::run_episode`], the merge and the split after it reported to `stages`.
    pub fn run_episode_observed(
        &mut self,
        stages: StageObserver<'_>,
    ) -> Result<EpisodeMetrics, GrpError> {
        self.reset_episode();
        if self.model.config.shuffle {
            self.order.shuffle(&mut self.rng);
        }
        let n = self.model.inputs();
        let segments = !self.labels.is_empty();
        for oi in 0..self.order.len() {
            let seq = self.order[oi];
            self.latch = 0;
            for idx in self.offsets[seq]..self.offsets[seq + 1] {
                let loc = Loc {
                    episode: self.model.episodes_trained,
                    sample: self.sample_in_episode,
                    sequence: Some(seq),
                    step: Some(idx - self.offsets[seq]),
                };
                let t = self.data_t[idx];
                let x = &self.data_x[idx * n..(idx + 1) * n];
                let info = self.arch.dispatch(Step {
                    model: &mut self.model,
                    s: &mut self.s,
                    x,
                    t,
                    label: segments.then(|| usize::from(self.labels[idx])),
                    latch: &mut self.latch,
                    loc,
                })?;
                self.account(t, info);
            }
        }
        let metrics = self.finish_episode()?;
        if let Some(last) = self.segmentation_due().filter(|_| !self.shared) {
            self.resegment()?;
            if last {
                self.merge_layers_with(stages)?;
                self.split_layers_with(stages)?;
            }
        }
        Ok(metrics)
    }

    /// Whether a segmentation follows the episode just finished (`segments` reference: the
    /// episode count a multiple of `segment_every`, the first `segment_rounds` times), and if
    /// so whether it is the last one (the last round, or the last one the episodes reach).
    pub(crate) fn segmentation_due(&self) -> Option<bool> {
        let c = &self.model.config;
        let done = self.model.episodes_trained;
        (!self.labels.is_empty()
            && done.is_multiple_of(c.segment_every)
            && done / c.segment_every <= c.segment_rounds)
            .then(|| {
                done / c.segment_every == c.segment_rounds || done + c.segment_every > c.episodes
            })
    }
}

/// Trains a fresh model for `cfg.episodes` episodes. After each episode `observer` receives its
/// metrics and may stop training (`ControlFlow::Break(())`). Deterministic for a seed.
pub fn train(
    cfg: &ValidConfig,
    data: &[Sequence],
    seed: u64,
    observer: &mut dyn FnMut(&EpisodeMetrics) -> ControlFlow<()>,
) -> Result<TrainOutcome, GrpError> {
    crate::stages::train_observed(cfg, data, seed, observer, &no_stages)
}

/// `cost[(idx − lo) live + k]`: `model`'s generator k's squared error on sample idx of the
/// normalised inputs `x` and scaled targets `t` (scaled units), for the samples `range` and
/// the first `live` layers.
pub(crate) fn sample_costs(
    model: &Grp,
    (x, t): (&[f64], &[f64]),
    range: std::ops::Range<usize>,
    live: usize,
    cost: &mut Vec<f64>,
) -> Result<(), GrpError> {
    let (m, n) = (model.layers(), model.inputs());
    let (mut g, mut b, mut sig, mut pi) = (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    let mut exps = vec![0.0; 2 * n];
    cost.clear();
    for idx in range {
        let xs = &x[idx * n..(idx + 1) * n];
        model.forward_scaled(xs, &mut exps, &mut g, &mut b, &mut sig, &mut pi, &mut 0)?;
        let ti = t[idx];
        cost.extend(
            g[..live]
                .iter()
                .map(|g| model.scaled_residual(ti, *g).powi(2)),
        );
    }
    Ok(())
}
