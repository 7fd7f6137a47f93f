//! Learners of the same demonstrations segmented together (the hip's and the knee's).
//!
//! The target controller has one phase for both joints, and a joint's torque does not show every
//! change of it: the knee's torque law barely changes where the stop phase ends, the hip's does.
//! A [`SharedTrainer`] gives its learners one segmentation, decided on all their errors: the
//! learner j's squared errors are weighted by `w_j = E / (J E_j)`, `E_j` its squared error under
//! the current segments (at least 10⁻⁶ of its target's sum of squares) and `E` their sum — the
//! maximum-likelihood segmentation when each learner leaves noise of its own level — so that
//! each learner counts by its share of its own error, whatever its torque's size (one learner:
//! weight 1, its own segmentation). A learner that already fits far better than the others
//! weighs most: a boundary only another learner sees is then found when the segmentation's
//! starting bins come near it (the equal time bins of hard EM). Merging keeps
//! a pair of segments apart when it costs any learner more than `merge_tolerance` of its error,
//! and switch calibration puts each detector where the weighted error is least and gives it to
//! every learner, so they switch together at run time.

use crate::config::{GrpConfig, ReferenceRule, ResponsibilityRule};
use crate::error::GrpError;
use crate::model::Grp;
use crate::segment;
use crate::stages::{StageObserver, no_stages};
use crate::train::Trainer;

/// Trainers run episode by episode (in parallel if the caller likes), segmented together.
#[derive(Clone, Debug)]
pub struct SharedTrainer {
    trainers: Vec<Trainer>,
}

/// The first setting that learners segmented together must share and `a` and `b` do not: its
/// name and the two values, or `None`. The rest they need (the `segments` reference, the same
/// inputs after normalisation) [`SharedTrainer::new`] checks on the trainers.
pub fn shared_setting_mismatch(
    a: &GrpConfig,
    b: &GrpConfig,
) -> Option<(&'static str, String, String)> {
    let show = |v: &dyn std::fmt::Debug| format!("{v:?}");
    [
        ("layers", show(&a.layers), show(&b.layers)),
        ("episodes", show(&a.episodes), show(&b.episodes)),
        (
            "segment_every",
            show(&a.segment_every),
            show(&b.segment_every),
        ),
        (
            "segment_rounds",
            show(&a.segment_rounds),
            show(&b.segment_rounds),
        ),
        (
            "merge_tolerance",
            show(&a.merge_tolerance),
            show(&b.merge_tolerance),
        ),
        (
            "split_tolerance",
            show(&a.split_tolerance),
            show(&b.split_tolerance),
        ),
        (
            "split_refit_episodes",
            show(&a.split_refit_episodes),
            show(&b.split_refit_episodes),
        ),
        (
            "calibrate_switches",
            show(&a.calibrate_switches),
            show(&b.calibrate_switches),
        ),
        (
            "responsibility",
            show(&a.responsibility),
            show(&b.responsibility),
        ),
        ("rp_slope", show(&a.rp_slope), show(&b.rp_slope)),
        (
            "input_normalisation",
            show(&a.input_normalisation),
            show(&b.input_normalisation),
        ),
    ]
    .into_iter()
    .find(|(_, x, y)| x != y)
}

/// The weights of the module doc from each learner's squared error `own[j]` and its (scaled)
/// targets: each learner's error as the noise it leaves (maximum likelihood with a noise level
/// of its own), weight ∝ 1 / E_j, E_j at least a millionth of its target's sum of squares
/// about its mean. One learner: weight 1.
pub(crate) fn error_weights(own: &[f64], targets: &[&[f64]]) -> Vec<f64> {
    let own: Vec<f64> = own
        .iter()
        .zip(targets)
        .map(|(e, t)| e.max(error_floor(t)))
        .collect();
    let total: f64 = own.iter().sum();
    if own.iter().all(|e| *e > 0.0 && e.is_finite()) {
        own.iter().map(|e| total / (own.len() as f64 * e)).collect()
    } else {
        vec![1.0; own.len()]
    }
}

/// The least squared error a learner is taken to have: a millionth of its targets' sum of
/// squares about their mean.
pub(crate) fn error_floor(targets: &[f64]) -> f64 {
    let n = targets.len() as f64;
    let mean = targets.iter().sum::<f64>() / n;
    1e-6 * targets.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>()
}

impl SharedTrainer {
    /// Trainers of the same demonstrations (the same sequences and, once normalised, the same
    /// inputs) with the `segments` reference and the same layers, segmentation schedule,
    /// episodes, merge tolerance, switch calibration and RP rule. A trained model starts from a
    /// shared segmentation of its generators' errors.
    ///
    /// Errors: [`GrpError::InvalidConfig`] naming the first setting that differs or is not
    /// `segments`; [`GrpError::InvalidData`] if the inputs differ.
    pub fn new(mut trainers: Vec<Trainer>) -> Result<SharedTrainer, GrpError> {
        let Some(first) = trainers.first() else {
            return Err(GrpError::InvalidData {
                sequence: None,
                reason: "no learner to train".into(),
            });
        };
        let c0 = first.model().config.clone();
        for t in &trainers {
            let c = &t.model().config;
            if c.reference != ReferenceRule::Segments {
                return Err(GrpError::InvalidConfig {
                    field: "reference",
                    value: format!("{:?}", c.reference),
                    reason: "learners segmented together need reference = \"segments\"".into(),
                });
            }
            if let Some((field, a, b)) = shared_setting_mismatch(&c0, c) {
                return Err(GrpError::InvalidConfig {
                    field,
                    value: format!("{a} and {b}"),
                    reason: "learners segmented together need the same value".into(),
                });
            }
            if t.model().episodes_trained != first.model().episodes_trained
                || t.offsets != first.offsets
                || t.data_x != first.data_x
            {
                return Err(GrpError::InvalidData {
                    sequence: None,
                    reason: "learners segmented together must read the same demonstrations \
                             with the same inputs and input normalisation, trained as far"
                        .into(),
                });
            }
        }
        for t in &mut trainers {
            t.shared = true;
        }
        let mut shared = SharedTrainer { trainers };
        if shared.trainers[0].model().episodes_trained > 0 {
            shared.resegment()?;
        }
        Ok(shared)
    }

    /// The trainers, to run an episode each ([`Trainer::run_episode`]; it leaves the
    /// segmentation to [`SharedTrainer::after_episode`]).
    pub fn trainers_mut(&mut self) -> &mut [Trainer] {
        &mut self.trainers
    }

    /// The trainers.
    pub fn trainers(&self) -> &[Trainer] {
        &self.trainers
    }

    /// After every trainer ran the same episode: the shared segmentation when one is due, and
    /// merging after the last.
    ///
    /// Errors: [`GrpError::InvalidData`] if the trainers are not at the same episode;
    /// [`GrpError::Overflow`] from a forward pass or refit.
    pub fn after_episode(&mut self) -> Result<(), GrpError> {
        self.after_episode_observed(&no_stages)
    }

    /// [`SharedTrainer::after_episode`] with the merge and the split reported to `stages`.
    pub fn after_episode_observed(&mut self, stages: StageObserver<'_>) -> Result<(), GrpError> {
        let done = self.trainers[0].model().episodes_trained;
        if self
            .trainers
            .iter()
            .any(|t| t.model().episodes_trained != done)
        {
            return Err(GrpError::InvalidData {
                sequence: None,
                reason: "learners segmented together must run the same episodes".into(),
            });
        }
        if let Some(last) = self.trainers[0].segmentation_due() {
            self.resegment()?;
            if last {
                self.merge_layers_with(stages)?;
                self.split_layers_with(stages)?;
            }
        }
        Ok(())
    }

    /// Every trainer's cost table over all samples (live layers) and the weights of the module
    /// doc, from the current labels.
    fn tables(&self, live: usize) -> Result<(Vec<Vec<f64>>, Vec<f64>), GrpError> {
        let samples = self.trainers[0].labels.len();
        let mut tables = Vec::with_capacity(self.trainers.len());
        let mut own = Vec::with_capacity(self.trainers.len());
        for t in &self.trainers {
            let mut cost = Vec::new();
            t.segment_costs(0..samples, live, &mut cost)?;
            let labels = &self.trainers[0].labels;
            own.push(
                labels
                    .iter()
                    .enumerate()
                    .map(|(idx, &l)| cost[idx * live + usize::from(l).min(live - 1)])
                    .sum::<f64>(),
            );
            tables.push(cost);
        }
        let targets: Vec<&[f64]> = self.trainers.iter().map(|t| &t.data_t[..]).collect();
        Ok((tables, error_weights(&own, &targets)))
    }

    /// Re-decides the shared segments with the current generators: the left-to-right
    /// segmentation of the weighted sum of the trainers' errors, with the weighted sum of their
    /// switch penalties. Returns the samples per label.
    pub fn resegment(&mut self) -> Result<Vec<usize>, GrpError> {
        let live = self.trainers[0].model().live_layers();
        let (tables, weights) = self.tables(live)?;
        let penalty: f64 = self
            .trainers
            .iter()
            .zip(&weights)
            .map(|(t, w)| w * t.model().config.switch_penalty)
            .sum();
        let mut cost = Vec::new();
        let mut dp = segment::Scratch::default();
        let mut labels = std::mem::take(&mut self.trainers[0].labels);
        let offsets = self.trainers[0].offsets.clone();
        for w in offsets.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            cost.clear();
            cost.resize((hi - lo) * live, 0.0);
            for (table, &wj) in tables.iter().zip(&weights) {
                for (c, e) in cost.iter_mut().zip(&table[lo * live..hi * live]) {
                    *c += wj * e;
                }
            }
            segment::left_to_right(&cost, live, penalty, &mut dp, &mut labels[lo..hi]);
        }
        for t in &mut self.trainers {
            t.labels.clone_from(&labels);
        }
        Ok(self.trainers[0].label_counts())
    }

    /// Retires the layers no trainer needs (see the module doc and
    /// [`Trainer::merge_layers`]), in every trainer alike. Returns how many were retired.
    pub fn merge_layers(&mut self) -> Result<usize, GrpError> {
        self.merge_layers_with(&no_stages)
    }

    fn merge_layers_with(&mut self, stages: StageObserver<'_>) -> Result<usize, GrpError> {
        let tolerance = self.trainers[0].model().config.merge_tolerance;
        if tolerance == 0.0 {
            return Ok(0);
        }
        let mut members: Vec<_> = self.trainers.iter_mut().map(Trainer::parts).collect();
        let retired = crate::merge::merge(&mut members, tolerance, stages)?;
        for t in &mut self.trainers {
            t.refresh_diagonals();
        }
        Ok(retired)
    }

    /// Splits the segments that hold two laws for some trainer (see the `split` module doc and
    /// [`Trainer::split_layers`]), in every trainer alike. Returns how many splits were made.
    pub fn split_layers(&mut self) -> Result<usize, GrpError> {
        self.split_layers_with(&no_stages)
    }

    fn split_layers_with(&mut self, stages: StageObserver<'_>) -> Result<usize, GrpError> {
        let tolerance = self.trainers[0].model().config.split_tolerance;
        if tolerance == 0.0 {
            return Ok(0);
        }
        let mut members: Vec<_> = self.trainers.iter_mut().map(Trainer::parts).collect();
        let made = crate::split::split(&mut members, tolerance, stages)?;
        for t in &mut self.trainers {
            t.refresh_diagonals();
        }
        Ok(made)
    }

    /// Calibrates the switch detectors on the weighted error of all trainers and gives every
    /// trainer the same detectors (see [`Trainer::calibrate_switches`]); nothing happens
    /// unless the RP rule is `latched`. Returns how many of the first trainer's detectors
    /// changed.
    pub fn calibrate_switches(&mut self) -> Result<usize, GrpError> {
        self.calibrate_switches_with(&no_stages)
    }

    fn calibrate_switches_with(&mut self, stages: StageObserver<'_>) -> Result<usize, GrpError> {
        if self.trainers[0].model().config.responsibility != ResponsibilityRule::Latched {
            return Ok(0);
        }
        let live = self.trainers[0].model().live_layers();
        let (_, weights) = self.tables(live)?;
        let mut members: Vec<_> = self.trainers.iter_mut().map(Trainer::parts).collect();
        let changed = crate::switches::calibrate(&mut members, &weights, stages)?;
        for t in &mut self.trainers {
            t.refresh_diagonals();
        }
        Ok(changed)
    }

    /// The trained models, in the order given.
    pub fn into_models(self) -> Vec<Grp> {
        self.trainers.into_iter().map(Trainer::into_model).collect()
    }
}

/// A failed learner of [`train_shared`]: which one (`None`: the shared stages).
#[derive(Debug, thiserror::Error)]
#[error("{}{source}", .learner.map(|j| format!("learner {j}: ")).unwrap_or_default())]
pub struct LearnerError {
    /// The learner (its index in the order given), `None` for the shared segmentation, merge,
    /// split or calibration.
    pub learner: Option<usize>,
    /// The learner's error.
    pub source: Box<GrpError>,
}

/// Trains J fresh learners of the same demonstrations segmented together: learner j is
/// `Grp::new(configs[j], seeds[j])` on `data[j]` (the same sequences and inputs, its own
/// targets). Each episode runs on every learner in parallel, then the shared segmentation,
/// merging and splitting follow ([`SharedTrainer::after_episode`]); the switches are calibrated
/// together at the end when configured. After each episode `observer` receives every learner's
/// metrics and may stop training. Bit-identical for any thread count. Outcomes in the order
/// given.
pub fn train_shared(
    configs: &[&crate::ValidConfig],
    data: &[Vec<crate::Sequence>],
    seeds: &[u64],
    observer: &mut dyn FnMut(&[crate::EpisodeMetrics]) -> std::ops::ControlFlow<()>,
) -> Result<Vec<crate::TrainOutcome>, LearnerError> {
    train_shared_observed(configs, data, seeds, observer, &no_stages)
}

/// [`train_shared`] with the merge, the split and the calibration reported to `stages` (the
/// same models, bit for bit).
pub fn train_shared_observed(
    configs: &[&crate::ValidConfig],
    data: &[Vec<crate::Sequence>],
    seeds: &[u64],
    observer: &mut dyn FnMut(&[crate::EpisodeMetrics]) -> std::ops::ControlFlow<()>,
    stages: StageObserver<'_>,
) -> Result<Vec<crate::TrainOutcome>, LearnerError> {
    use rayon::prelude::*;
    let shared_err = |source| LearnerError {
        learner: None,
        source: Box::new(source),
    };
    if data.len() != configs.len() || seeds.len() != configs.len() {
        return Err(shared_err(GrpError::InvalidData {
            sequence: None,
            reason: format!(
                "{} config(s), {} data set(s) and {} seed(s): give one of each per learner",
                configs.len(),
                data.len(),
                seeds.len()
            ),
        }));
    }
    let mut trainers = Vec::with_capacity(configs.len());
    for (j, ((cfg, d), &seed)) in configs.iter().zip(data).zip(seeds).enumerate() {
        trainers.push(Trainer::new(cfg, d, seed).map_err(|source| LearnerError {
            learner: Some(j),
            source: Box::new(source),
        })?);
    }
    let mut shared = SharedTrainer::new(trainers).map_err(shared_err)?;
    let episodes = configs[0].config().episodes;
    let mut histories = vec![Vec::with_capacity(episodes); configs.len()];
    let mut stopped_early = false;
    for _ in 0..episodes {
        let metrics = shared
            .trainers_mut()
            .par_iter_mut()
            .map(Trainer::run_episode)
            .collect::<Vec<_>>()
            .into_iter()
            .enumerate()
            .map(|(j, m)| {
                m.map_err(|source| LearnerError {
                    learner: Some(j),
                    source: Box::new(source),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        shared.after_episode_observed(stages).map_err(shared_err)?;
        let flow = observer(&metrics);
        for (h, m) in histories.iter_mut().zip(metrics) {
            h.push(m);
        }
        if flow.is_break() {
            stopped_early = histories[0].len() < episodes;
            break;
        }
    }
    if configs[0].config().calibrate_switches {
        shared.calibrate_switches_with(stages).map_err(shared_err)?;
    }
    Ok(shared
        .into_models()
        .into_iter()
        .zip(histories)
        .map(|(model, history)| crate::TrainOutcome {
            model,
            history,
            stopped_early,
        })
        .collect())
}
