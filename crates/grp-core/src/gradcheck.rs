//! Gradient check: analytic gradients of the losses against central finite differences.
//!
//! Everything here works in the learner's own space: inputs divided by the model's input scales,
//! the target divided by `target_scale` (physical `x` and `target` are converted first). The
//! losses are those the trainer descends:
//! `J_G^k = ½((r − G^k)² + λ Σ (W^k)²)` for the generators (layer k's weights enter only
//! `J_G^k`; with saturation bounds, `r − G^k` is [`crate::GrpConfig::residual`]), and for
//! the RPs the loss of the model's [`crate::ResponsibilityRule`] (sum of the
//! per-layer squared losses, or the softmax cross-entropy), with the reference responsibilities
//! `r_RP` held fixed — they are targets, computed from the generators, not from `R`.
//!
//! The numerical derivative is the fourth-order central difference
//! `(8 (J(w+h) − J(w−h)) − (J(w+2h) − J(w−2h))) / 12h` (h ≈ 1e-3 is a good choice).

use crate::GrpError;
use crate::config::{GradientRule, ResponsibilityRule};
use crate::model::{Grp, check_inputs};
use crate::unit::{self, reference_responsibility};

/// Gradients of the losses, layer-major: `generator[k*n*n + i*n + j] = ∂J_G^k/∂W^k_ij`,
/// `rp[k*n*n + i*n + j] = ∂J_RP/∂R^k_ij`.
#[derive(Clone, Debug, PartialEq)]
pub struct Gradients {
    /// ∂J_G^k / ∂W^k, all layers.
    pub generator: Vec<f64>,
    /// ∂J_RP / ∂R^k, all layers.
    pub rp: Vec<f64>,
}

/// Result of [`check`].
#[derive(Clone, Debug, PartialEq)]
pub struct GradCheckReport {
    /// Largest relative error over all generator weights of all layers.
    pub generator_max_rel_error: f64,
    /// Largest relative error over all RP weights of all layers.
    pub rp_max_rel_error: f64,
    /// The larger of the two.
    pub max_rel_error: f64,
    /// Largest absolute error over all weights.
    pub max_abs_error: f64,
    /// Number of weights compared.
    pub checked: usize,
    /// Why the check could not run (then the errors are +∞), e.g. a shape mismatch.
    pub error: Option<String>,
    /// Analytic gradients (with the rule checked).
    pub analytic: Gradients,
    /// Numerical gradients.
    pub numeric: Gradients,
}

/// Losses at the model's weights for one sample, scaled space: `(J_G^k per layer, J_RP)`.
pub fn losses(model: &Grp, x: &[f64], target: f64) -> Result<(Vec<f64>, f64), GrpError> {
    let e = Eval::new(model, x, target)?;
    e.losses(model)
}

struct Eval {
    xn: Vec<f64>,
    t: f64,
    rref: Vec<f64>,
}

impl Eval {
    fn new(model: &Grp, x: &[f64], target: f64) -> Result<Eval, GrpError> {
        check_inputs(x, model.inputs())?;
        let xn: Vec<f64> = x
            .iter()
            .zip(model.input_scale())
            .map(|(x, s)| x / s)
            .collect();
        let t = target / model.target_scale();
        let (g, ..) = Self::forward(model, &xn)?;
        let err: Vec<f64> = g.iter().map(|g| model.scaled_residual(t, *g)).collect();
        let mut rref = vec![0.0; model.layers()];
        reference_responsibility(&err, model.gamma(), &mut rref);
        Ok(Eval { xn, t, rref })
    }

    #[allow(clippy::type_complexity)]
    fn forward(
        model: &Grp,
        xn: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>), GrpError> {
        let m = model.layers();
        let (mut g, mut b, mut sig, mut pi) =
            (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let mut exps = vec![0.0; 2 * model.inputs()];
        model.forward_scaled(xn, &mut exps, &mut g, &mut b, &mut sig, &mut pi, &mut 0)?;
        Ok((g, b, sig, pi))
    }

    fn losses(&self, model: &Grp) -> Result<(Vec<f64>, f64), GrpError> {
        let (m, nn) = (model.layers(), model.inputs() * model.inputs());
        let lam = model.config().lambda;
        let (g, _, sig, pi) = Self::forward(model, &self.xn)?;
        let sq = |v: &[f64]| v.iter().map(|w| w * w).sum::<f64>();
        let e = |k: usize| model.scaled_residual(self.t, g[k]);
        let jg = (0..m)
            .map(|k| 0.5 * (e(k).powi(2) + lam * sq(model.generator_storage(k))))
            .collect();
        let reg: f64 = 0.5 * lam * sq(&model.rp_w[..m * nn]); // any layout: a sum of squares
        let jrp = match model.config().responsibility {
            ResponsibilityRule::Sigmoid | ResponsibilityRule::NormalisedSigmoid => {
                0.5 * (0..m).map(|k| (self.rref[k] - sig[k]).powi(2)).sum::<f64>() + reg
            }
            ResponsibilityRule::Softmax => {
                -(0..m).map(|k| self.rref[k] * pi[k].ln()).sum::<f64>() + reg
            }
            // Each switch detector's cross-entropy, with the reference responsibilities as its
            // targets (in training they are 0 or 1, and only two layers learn from a sample).
            ResponsibilityRule::Latched => {
                -(0..m)
                    .map(|k| {
                        let r = self.rref[k];
                        r * sig[k].ln() + (1.0 - r) * (1.0 - sig[k]).ln()
                    })
                    .sum::<f64>()
                    + reg
            }
        };
        Ok((jg, jrp))
    }
}

/// Analytic gradients of the losses with gradient `rule` (the trainer's formulas, shared code).
pub fn analytic_gradients(
    model: &Grp,
    x: &[f64],
    target: f64,
    rule: GradientRule,
) -> Result<Gradients, GrpError> {
    let ev = Eval::new(model, x, target)?;
    let (m, n) = (model.layers(), model.inputs());
    let nn = n * n;
    let cfg = model.config();
    let (g, b, sig, pi) = Eval::forward(model, &ev.xn)?;
    let mut scratch = vec![0.0; 2 * n];
    let simd = pulp::Scalar::new(); // portable code: the gradient check need not be fast
    let (mut c, mut d) = (vec![0.0; n], vec![0.0; n]);
    let mut out = Gradients {
        generator: vec![0.0; m * nn],
        rp: vec![0.0; m * nn],
    };
    for k in 0..m {
        let w = model.generator_storage(k);
        unit::eval(simd, w, &ev.xn, &mut scratch).map_err(|_| overflow_err())?;
        let (exps, diag) = scratch.split_at(n);
        unit::factors(simd, rule, diag, &ev.xn, exps, g[k], &mut c, &mut d);
        let dst = &mut out.generator[k * nn..(k + 1) * nn];
        unit::unit_gradient(&ev.xn, &c, &d, dst);
        let e = model.scaled_residual(ev.t, g[k]);
        for (o, wij) in dst.iter_mut().zip(model.generator_weights(k)) {
            *o = -e * *o + cfg.lambda * wij;
        }
        let r = model.rp_storage(k);
        unit::eval(simd, r, &ev.xn, &mut scratch).map_err(|_| overflow_err())?;
        let (exps, diag) = scratch.split_at(n);
        unit::factors(simd, rule, diag, &ev.xn, exps, b[k], &mut c, &mut d);
        let dst = &mut out.rp[k * nn..(k + 1) * nn];
        unit::unit_gradient(&ev.xn, &c, &d, dst);
        let delta = unit::rp_outer(cfg.responsibility, cfg.rp_slope, ev.rref[k], sig[k], pi[k]);
        for (o, rij) in dst.iter_mut().zip(model.rp_weights(k)) {
            *o = -delta * *o + cfg.lambda * rij;
        }
    }
    Ok(out)
}

fn overflow_err() -> GrpError {
    GrpError::ModelFile {
        reason: "unreachable: forward pass succeeded before".into(),
    }
}

/// Numerical gradients (fourth-order central differences with step `h`), plus the largest |J|
/// seen per loss (generator, rp) for the noise floor.
fn numeric_gradients(model: &Grp, ev: &Eval, h: f64) -> Result<(Gradients, f64, f64), GrpError> {
    let (m, n) = (model.layers(), model.inputs());
    let nn = n * n;
    let mut p = model.clone();
    let mut out = Gradients {
        generator: vec![0.0; m * nn],
        rp: vec![0.0; m * nn],
    };
    let (mut jg_max, mut jr_max) = (0.0f64, 0.0f64);
    for rp in [false, true] {
        for idx in 0..m * nn {
            // idx indexes the row-major output; `at` the column-major storage.
            let (k, ij) = (idx / nn, idx % nn);
            let at_idx = k * nn + (ij % n) * n + ij / n;
            let at = |p: &mut Grp, dw: f64| -> Result<f64, GrpError> {
                let w = if rp { &mut p.rp_w } else { &mut p.gen_w };
                let w0 = w[at_idx];
                w[at_idx] = w0 + dw;
                let r = ev.losses(p);
                let w = if rp { &mut p.rp_w } else { &mut p.gen_w };
                w[at_idx] = w0;
                let (jg, jr) = r?;
                Ok(if rp { jr } else { jg[k] })
            };
            let (f1, fm1, f2, fm2) = (
                at(&mut p, h)?,
                at(&mut p, -h)?,
                at(&mut p, 2.0 * h)?,
                at(&mut p, -2.0 * h)?,
            );
            let jmax = f1.abs().max(fm1.abs()).max(f2.abs()).max(fm2.abs());
            let v = (8.0 * (f1 - fm1) - (f2 - fm2)) / (12.0 * h);
            if rp {
                out.rp[idx] = v;
                jr_max = jr_max.max(jmax);
            } else {
                out.generator[idx] = v;
                jg_max = jg_max.max(jmax);
            }
        }
    }
    Ok((out, jg_max, jr_max))
}

/// Compares analytic (with `rule`) and numerical gradients of `J_G` and `J_RP` with respect to
/// every weight of every layer, for one physical sample `(x, target)`.
///
/// Relative error per weight: `|a − n| / max(|a|, |n|, floor)`, where the floor
/// `1e7 ε |J|_max / h` sits well above the finite differences' round-off (≈ 1.5 ε |J| / h), so
/// gradients indistinguishable from round-off are compared absolutely rather than relatively.
/// Never fails: if the check cannot run, `error` says why and the errors are +∞
/// (use [`try_check`] for a `Result`).
pub fn check(model: &Grp, x: &[f64], target: f64, rule: GradientRule, h: f64) -> GradCheckReport {
    try_check(model, x, target, rule, h).unwrap_or_else(|e| GradCheckReport {
        generator_max_rel_error: f64::INFINITY,
        rp_max_rel_error: f64::INFINITY,
        max_rel_error: f64::INFINITY,
        max_abs_error: f64::INFINITY,
        checked: 0,
        error: Some(e.to_string()),
        analytic: Gradients {
            generator: vec![],
            rp: vec![],
        },
        numeric: Gradients {
            generator: vec![],
            rp: vec![],
        },
    })
}

/// [`check`], returning errors (bad shapes, non-finite inputs, overflow, bad `h`) as `Err`.
pub fn try_check(
    model: &Grp,
    x: &[f64],
    target: f64,
    rule: GradientRule,
    h: f64,
) -> Result<GradCheckReport, GrpError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(GrpError::InvalidData {
            sequence: None,
            reason: format!("step h = {h} must be finite and > 0"),
        });
    }
    let ev = Eval::new(model, x, target)?;
    let analytic = analytic_gradients(model, x, target, rule)?;
    let (numeric, jg, jr) = numeric_gradients(model, &ev, h)?;
    let worst = |a: &[f64], nv: &[f64], j: f64| -> (f64, f64) {
        let floor = 1e7 * f64::EPSILON * j / h;
        a.iter()
            .zip(nv)
            .fold((0.0f64, 0.0f64), |(rel, abs), (a, n)| {
                let d = (a - n).abs();
                let den = a.abs().max(n.abs()).max(floor);
                let r = if d == 0.0 {
                    0.0
                } else if d.is_nan() {
                    f64::INFINITY
                } else {
                    d / den
                };
                (rel.max(r), abs.max(d))
            })
    };
    let (gr, ga) = worst(&analytic.generator, &numeric.generator, jg);
    let (rr, ra) = worst(&analytic.rp, &numeric.rp, jr);
    Ok(GradCheckReport {
        generator_max_rel_error: gr,
        rp_max_rel_error: rr,
        max_rel_error: gr.max(rr),
        max_abs_error: ga.max(ra),
        checked: analytic.generator.len() + analytic.rp.len(),
        error: None,
        analytic,
        numeric,
    })
}
