//! [`fit`]: from demonstrations to a [`FitModel`] and its [`FitReport`].

use std::ops::ControlFlow;

use grp_core::modularity::{ari, contingency, nmi};
use grp_core::{EpisodeMetrics, InputMap, InputPart, Sequence, Sign};
use serde::Serialize;

use crate::config::{Center, FitConfig};
use crate::{Demos, FitError, FitModel};

/// Where training stands after an episode, for progress displays.
#[derive(Clone, Copy, Debug)]
pub struct FitProgress<'a> {
    /// Episodes done.
    pub done: usize,
    /// Episodes asked for.
    pub episodes: usize,
    /// Every output's metrics of the episode just run.
    pub metrics: &'a [EpisodeMetrics],
}

/// What [`fit`] gives.
#[derive(Clone, Debug)]
pub struct Fitted {
    /// The model.
    pub model: FitModel,
    /// How it fits the demonstrations (`fit.json`).
    pub report: FitReport,
    /// Whether the observer stopped training before its last episode.
    pub stopped_early: bool,
}

/// How a fitted model reproduces its demonstrations, stepped along each episode's observations
/// from its start as at run time (`fit.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitReport {
    /// Episodes trained.
    pub episodes_trained: usize,
    /// Layers in charge at some point of training.
    pub live_layers: usize,
    /// The models' inputs (parts of the observation columns, and the constant).
    pub inputs: usize,
    /// Per action dimension.
    pub outputs: Vec<OutputFit>,
    /// Per demonstration, in order: the layer in charge at each row.
    pub episodes: Vec<EpisodeLayers>,
    /// The layers in charge against the demonstrations' labels, when every episode has them
    /// (scoring only: labels never reach training).
    pub modularity: Option<Modularity>,
}

/// One action dimension's fit over all rows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutputFit {
    /// The action column.
    pub name: String,
    /// Root-mean-square error of the policy's action, the action's units.
    pub rmse: f64,
    /// The RMSE over the action's standard deviation (0: perfect; 1: no better than its mean).
    pub relative_rmse: f64,
}

/// The layer in charge along one demonstration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeLayers {
    /// Per row.
    pub layers: Vec<usize>,
}

/// Agreement of the layers in charge with labels, over all rows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Modularity {
    /// Normalised mutual information (arithmetic mean).
    pub nmi: f64,
    /// Adjusted Rand index.
    pub ari: f64,
    /// Distinct labels.
    pub labels: usize,
}

/// Learner j's seed from the master seed (SplitMix64 of `seed + j`): distinct, reproducible
/// streams for the outputs.
pub fn learner_seed(seed: u64, j: usize) -> u64 {
    let mut z = seed.wrapping_add((j as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The sides `(−limit, +limit)` at which the targets of `seqs` saturate: those that at least
/// 1 % of the rows, and two rows, sit at exactly (see [`FitConfig::saturation`]).
pub fn saturation_bounds(seqs: &[Sequence], limit: f64) -> (Option<f64>, Option<f64>) {
    let rows: usize = seqs.iter().map(Sequence::len).sum();
    let at = |b: f64| {
        let k = seqs
            .iter()
            .flat_map(|s| &s.targets)
            .filter(|&&t| t == b)
            .count();
        (limit > 0.0 && k >= 2 && k * 100 >= rows).then_some(b)
    };
    (at(-limit), at(limit))
}

/// The input map of `demos` under `cfg`: each column's positive part where some row lies above
/// its centre, its negative part where some row lies below, then the constant.
pub fn input_map(demos: &Demos, cfg: &FitConfig) -> InputMap {
    let n = demos.observation_dim();
    let mut parts = Vec::new();
    for c in 0..n {
        let column = || {
            demos
                .episodes()
                .iter()
                .flat_map(move |e| e.observations.iter().skip(c).step_by(n).copied())
        };
        let center = match cfg.center {
            Center::Zero => 0.0,
            Center::Mean => {
                let (s, k) = column().fold((0.0, 0usize), |(s, k), v| (s + v, k + 1));
                s / k as f64
            }
        };
        for (sign, any) in [
            (Sign::Positive, column().any(|v| v > center)),
            (Sign::Negative, column().any(|v| v < center)),
        ] {
            if any {
                parts.push(InputPart {
                    column: c,
                    sign,
                    center,
                });
            }
        }
    }
    InputMap {
        columns: n,
        parts,
        constant: cfg.constant_input,
    }
}

/// Fits one GRP model per action dimension to `demos`, all segmented together (one
/// segmentation of the episodes, decided on every output's error; merging, splitting and the
/// switch calibration shared), on the inputs of [`input_map`], each output scaled by its
/// largest magnitude. `seed` decides everything: the same seed, the same model, whatever the
/// thread count. After each episode `observer` sees the progress and may stop training (the
/// model so far is then returned, `stopped_early` set).
pub fn fit(
    demos: &Demos,
    cfg: &FitConfig,
    seed: u64,
    observer: &mut dyn FnMut(&FitProgress<'_>) -> ControlFlow<()>,
) -> Result<Fitted, FitError> {
    cfg.validate().map_err(FitError::Config)?;
    let map = input_map(demos, cfg);
    if map.inputs() == 0 {
        return Err(FitError::Config(
            "every observation column is 0 on every row and there is no constant input: \
             nothing to learn from; give observations that vary or set constant_input = true"
                .into(),
        ));
    }
    let j = demos.action_dim();
    let mut x = Vec::new();
    let inputs: Vec<Vec<f64>> = demos
        .episodes()
        .iter()
        .map(|e| {
            let mut all = Vec::with_capacity(e.observations.len() / map.columns * map.inputs());
            for row in e.observations.chunks_exact(map.columns) {
                map.apply(row, &mut x);
                all.extend_from_slice(&x);
            }
            all
        })
        .collect();
    let action = |e: &crate::Episode, k: usize| -> Vec<f64> {
        e.actions.iter().skip(k).step_by(j).copied().collect()
    };
    let data: Vec<Vec<Sequence>> = (0..j)
        .map(|k| {
            demos
                .episodes()
                .iter()
                .zip(&inputs)
                .map(|(e, x)| Sequence {
                    inputs: x.clone(),
                    targets: action(e, k),
                })
                .collect()
        })
        .collect();
    let limits: Vec<f64> = data
        .iter()
        .map(|seqs| {
            seqs.iter()
                .flat_map(|s| &s.targets)
                .fold(0.0f64, |m, t| m.max(t.abs()))
        })
        .collect();
    let configs = limits
        .iter()
        .zip(&data)
        .map(|(&l, seqs)| {
            let bounds = if cfg.saturation {
                saturation_bounds(seqs, l)
            } else {
                (None, None)
            };
            cfg.learner(map.inputs(), if l > 0.0 { l } else { 1.0 }, bounds)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| FitError::Config(e.to_string()))?;
    let config_refs: Vec<_> = configs.iter().collect();
    let seeds: Vec<u64> = (0..j).map(|k| learner_seed(seed, k)).collect();
    let episodes = cfg.episodes;
    let mut done = 0;
    let outcomes = grp_core::train_shared(&config_refs, &data, &seeds, &mut |metrics| {
        done += 1;
        observer(&FitProgress {
            done,
            episodes,
            metrics,
        })
    })
    .map_err(|e| FitError::Learn {
        output: e.learner.map(|k| demos.action_names()[k].clone()),
        source: e.source,
    })?;
    let stopped_early = outcomes.iter().any(|o| o.stopped_early);
    let model = FitModel {
        observation_names: demos.observation_names().to_vec(),
        action_names: demos.action_names().to_vec(),
        input_map: map,
        input_margin: cfg.input_margin,
        action_limits: limits
            .iter()
            .map(|&l| if l > 0.0 { l } else { f64::INFINITY })
            .collect(),
        outputs: outcomes.into_iter().map(|o| o.model).collect(),
    };
    model.check().map_err(FitError::Model)?;
    let report = report(&model, demos)?;
    Ok(Fitted {
        model,
        report,
        stopped_early,
    })
}

/// Steps `model`'s policy along every demonstration (open loop, from each episode's start) and
/// scores it: see [`FitReport`].
pub fn report(model: &FitModel, demos: &Demos) -> Result<FitReport, FitError> {
    let j = demos.action_dim();
    let mut policy = model.policy()?;
    let (mut sq, mut sum, mut sum2, mut rows) = (vec![0.0; j], vec![0.0; j], vec![0.0; j], 0usize);
    let mut episodes = Vec::with_capacity(demos.episodes().len());
    for (e, ep) in demos.episodes().iter().enumerate() {
        policy.reset();
        let mut layers = Vec::with_capacity(demos.rows(e));
        for (row, (obs, act)) in ep
            .observations
            .chunks_exact(demos.observation_dim())
            .zip(ep.actions.chunks_exact(j))
            .enumerate()
        {
            let a = policy.step(obs).map_err(|s| FitError::Learn {
                output: s.output.map(|k| demos.action_names()[k].clone()),
                source: Box::new(grp_core::GrpError::InvalidData {
                    sequence: Some(e),
                    reason: format!("row {row}: {}", s.source),
                }),
            })?;
            for k in 0..j {
                sq[k] += (a[k] - act[k]).powi(2);
                sum[k] += act[k];
                sum2[k] += act[k] * act[k];
            }
            layers.push(policy.layer());
        }
        rows += layers.len();
        episodes.push(EpisodeLayers { layers });
    }
    let r = rows as f64;
    let outputs = (0..j)
        .map(|k| {
            let rmse = (sq[k] / r).sqrt();
            let var = (sum2[k] / r - (sum[k] / r).powi(2)).max(0.0);
            OutputFit {
                name: demos.action_names()[k].clone(),
                rmse,
                relative_rmse: if var > 0.0 { rmse / var.sqrt() } else { 0.0 },
            }
        })
        .collect();
    let modularity = demos
        .labelled()
        .then(|| modularity(&episodes, demos, model.outputs[0].layers()))
        .transpose()?;
    Ok(FitReport {
        episodes_trained: model.outputs[0].episodes_trained(),
        live_layers: model.live_layers(),
        inputs: model.input_map.inputs(),
        outputs,
        episodes,
        modularity,
    })
}

fn modularity(
    episodes: &[EpisodeLayers],
    demos: &Demos,
    layers: usize,
) -> Result<Modularity, FitError> {
    let mut names: Vec<i64> = demos
        .episodes()
        .iter()
        .flat_map(|e| e.labels.iter().flatten().copied())
        .collect();
    names.sort_unstable();
    names.dedup();
    let labels: Vec<usize> = demos
        .episodes()
        .iter()
        .flat_map(|e| e.labels.iter().flatten())
        .map(|l| names.binary_search(l).unwrap_or(0))
        .collect();
    let ours: Vec<usize> = episodes
        .iter()
        .flat_map(|e| e.layers.iter().copied())
        .collect();
    let table = contingency(&ours, &labels, layers, names.len())
        .map_err(|e| FitError::Model(e.to_string()))?;
    Ok(Modularity {
        nmi: nmi(&table),
        ari: ari(&table),
        labels: names.len(),
    })
}
