//! How well a model fits data, without learning ([`fit_report`]).

use crate::GrpError;
use crate::config::ReferenceRule;
use crate::model::{Grp, LayerValues};
use crate::segment;
use crate::train::{Sequence, validate_data};
use crate::unit::reference_responsibility;

/// How well a model fits data (no learning).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitReport {
    /// Samples evaluated.
    pub samples: usize,
    /// RMSE of `Σ G^k π^k` (predicted responsibilities) vs target, physical units.
    pub rmse: f64,
    /// RMSE of `Σ G^k r_RP^k` (reference responsibilities with the model's γ), physical units.
    pub rmse_reference: f64,
    /// RMSE of each generator alone vs the target, physical units.
    pub rmse_generator: Vec<f64>,
    /// Mean π^k per layer.
    pub mean_responsibility: Vec<f64>,
    /// Mean r_RP^k per layer.
    pub mean_reference_responsibility: Vec<f64>,
}

/// Evaluates `model` on `data`: RMSE with predicted and with reference responsibilities, per
/// generator, and mean responsibilities. Each sequence is one swing, predicted in time order
/// from its start. The reference responsibilities are the model's own rule: `softmax(−γ|e|)`
/// per step, or, under the `segments` reference, one-hot on the optimal segmentation of the
/// sequence by the model's live generators (as training segments).
pub fn fit_report(model: &Grp, data: &[Sequence]) -> Result<FitReport, GrpError> {
    let (m, n) = (model.layers(), model.inputs());
    validate_data(data, n)?;
    let cfg = &model.config;
    let segments = cfg.reference == ReferenceRule::Segments;
    // As in training, the segmentation reaches only the live layers (retired ones are never
    // in charge).
    let live = model.live_layers();
    let mut v = LayerValues::for_model(model);
    let mut err = vec![0.0; m];
    let mut rref = vec![0.0; m];
    let (mut sq, mut sq_ref) = (0.0, 0.0);
    let mut sq_gen = vec![0.0; m];
    let mut acc_pi = vec![0.0; m];
    let mut acc_rref = vec![0.0; m];
    let mut cnt = 0usize;
    let ts = model.target_scale();
    let (mut gens, mut totals, mut cost, mut labels) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut dp = segment::Scratch::default();
    for seq in data {
        v.reset();
        gens.clear();
        totals.clear();
        for x in seq.inputs.chunks_exact(n) {
            model.forward(x, &mut v)?;
            gens.extend_from_slice(&v.generator);
            for (a, p) in acc_pi.iter_mut().zip(&v.responsibility) {
                *a += p;
            }
            totals.push(v.total);
        }
        if segments {
            cost.clear();
            for (g, &t) in gens.chunks_exact(m).zip(&seq.targets) {
                cost.extend(
                    g[..live]
                        .iter()
                        .map(|g| (cfg.residual(t, *g, 1.0) / ts).powi(2)),
                );
            }
            labels.resize(seq.len(), 0);
            segment::left_to_right(&cost, live, cfg.switch_penalty, &mut dp, &mut labels);
        }
        for (i, (g, &t)) in gens.chunks_exact(m).zip(&seq.targets).enumerate() {
            for k in 0..m {
                let e = cfg.residual(t, g[k], 1.0);
                err[k] = e / ts;
                sq_gen[k] += e * e;
            }
            if segments {
                rref.fill(0.0);
                rref[usize::from(labels[i])] = 1.0;
            } else {
                reference_responsibility(&err, model.gamma(), &mut rref);
            }
            let yr: f64 = g.iter().zip(&rref).map(|(g, r)| g * r).sum();
            for (a, r) in acc_rref.iter_mut().zip(&rref) {
                *a += r;
            }
            sq += cfg.residual(t, totals[i], 1.0).powi(2);
            sq_ref += cfg.residual(t, yr, 1.0).powi(2);
            cnt += 1;
        }
    }
    let inv = 1.0 / cnt as f64;
    Ok(FitReport {
        samples: cnt,
        rmse: (sq * inv).sqrt(),
        rmse_reference: (sq_ref * inv).sqrt(),
        rmse_generator: sq_gen.iter().map(|s| (s * inv).sqrt()).collect(),
        mean_responsibility: acc_pi.iter().map(|a| a * inv).collect(),
        mean_reference_responsibility: acc_rref.iter().map(|a| a * inv).collect(),
    })
}
