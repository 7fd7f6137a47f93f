//! The update kernel of [`crate::Trainer`]: one online gradient step of every generator and
//! RP, compiled per instruction set under [`pulp::Arch::dispatch`], and its error paths.

use crate::GrpError;
use crate::config::ResponsibilityRule;
use crate::model::{Grp, overflow};
use crate::unit::{self, reference_responsibility};

/// Where in training an update happens (for error messages).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Loc {
    pub(crate) episode: usize,
    pub(crate) sample: usize,
    pub(crate) sequence: Option<usize>,
    pub(crate) step: Option<usize>,
}

/// Preallocated per-sample buffers.
#[derive(Clone, Debug)]
pub(crate) struct Scratch {
    pub(crate) gexp: Vec<f64>,
    pub(crate) rexp: Vec<f64>,
    pub(crate) g: Vec<f64>,
    pub(crate) b: Vec<f64>,
    pub(crate) sig: Vec<f64>,
    pub(crate) pi: Vec<f64>,
    pub(crate) err: Vec<f64>,
    pub(crate) rref: Vec<f64>,
    pub(crate) c: Vec<f64>,
    pub(crate) d: Vec<f64>,
    pub(crate) next_gen: Vec<f64>,
    pub(crate) next_rp: Vec<f64>,
    pub(crate) next_bias: Vec<f64>,
    /// Per RP, the factor of its normalised step (latched rule).
    pub(crate) rp_step: Vec<f64>,
    /// The diagonals of the model's matrices (m·n each), kept in step with them so that the
    /// kernel reads them as vectors, and their spare buffers.
    pub(crate) gdiag: Vec<f64>,
    pub(crate) rdiag: Vec<f64>,
    pub(crate) next_gdiag: Vec<f64>,
    pub(crate) next_rdiag: Vec<f64>,
}

pub(crate) fn locate(e: GrpError, loc: Loc) -> GrpError {
    match e {
        GrpError::Overflow {
            layer,
            unit,
            exponent,
            bound,
            hint,
            ..
        } => GrpError::Overflow {
            episode: Some(loc.episode),
            sample: Some(loc.sample),
            sequence: loc.sequence,
            step: loc.step,
            layer,
            unit,
            exponent,
            bound,
            hint,
        },
        other => other,
    }
}

/// One call of [`step`], as an operation for [`pulp::Arch::dispatch`] (a closure would not be
/// inlined into the instruction-set-specific function, and would be compiled for the baseline).
pub(crate) struct Step<'a> {
    pub(crate) model: &'a mut Grp,
    pub(crate) s: &'a mut Scratch,
    pub(crate) x: &'a [f64],
    pub(crate) t: f64,
    /// The sample's segment (reference one-hot on it), or `None` for the per-step reference.
    pub(crate) label: Option<usize>,
    pub(crate) latch: &'a mut usize,
    pub(crate) loc: Loc,
}

impl pulp::WithSimd for Step<'_> {
    type Output = Result<(f64, f64), GrpError>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        // The features' width (8) gets a copy of the kernel with n constant (unrolled loops).
        let x = if self.x.len() == 8 {
            &self.x[..8]
        } else {
            self.x
        };
        step(
            simd,
            self.model,
            self.s,
            (x, self.t, self.label),
            self.latch,
            self.loc,
        )
    }
}

/// The update kernel in normalised/scaled units. Returns (output, reference output), scaled.
///
/// Always inlined, as is everything it calls, so that under [`pulp::Arch::dispatch`] the whole
/// kernel, with the explicit SIMD operations of `unit`, is compiled for the detected
/// instruction set (AVX2 or AVX-512 on x86-64). Rust never contracts `a * b + c` into an FMA and
/// never reassociates floating-point sums, so every instruction set computes the same
/// operations in the same order: the same bits (tested against `Arch::Scalar`).
#[inline(always)]
fn step<S: pulp::Simd>(
    simd: S,
    model: &mut Grp,
    s: &mut Scratch,
    (x, t, label): (&[f64], f64, Option<usize>),
    latch: &mut usize,
    loc: Loc,
) -> Result<(f64, f64), GrpError> {
    let n = x.len(); // = model.inputs()
    let nn = n * n;
    let cfg = &model.config;
    // Forward pass, keeping exp(s_i) of every unit for the gradients: all exponents (checked
    // in layer order), then all 2·m·n exponentials in two vectorised passes, then the sums.
    let units = (model
        .gen_w
        .chunks_exact(nn)
        .zip(model.rp_w.chunks_exact(nn)))
    .zip(s.gdiag.chunks_exact(n).zip(s.rdiag.chunks_exact(n)))
    .zip(s.gexp.chunks_exact_mut(n).zip(s.rexp.chunks_exact_mut(n)));
    for (k, (((gw, rw), (gd, rd)), (ge, re))) in units.enumerate() {
        unit::exponents(simd, gw, gd, x, ge)
            .map_err(|e| locate(overflow(k, "generator", e), loc))?;
        unit::exponents(simd, rw, rd, x, re).map_err(|e| locate(overflow(k, "rp", e), loc))?;
    }
    unit::exp_in_place(&mut s.gexp);
    unit::exp_in_place(&mut s.rexp);
    for (u, (d, e)) in
        s.g.iter_mut()
            .zip(s.gdiag.chunks_exact(n).zip(s.gexp.chunks_exact(n)))
    {
        *u = unit::combine(d, x, e);
    }
    for (u, (d, e)) in
        s.b.iter_mut()
            .zip(s.rdiag.chunks_exact(n).zip(s.rexp.chunks_exact(n)))
    {
        *u = unit::combine(d, x, e);
    }
    // The latch advances only if the update is committed.
    let mut next_latch = *latch;
    unit::responsibilities(
        cfg.responsibility,
        cfg.rp_slope,
        (&s.b, &model.rp_bias),
        &mut s.sig,
        &mut s.pi,
        &mut next_latch,
    );
    for (e, g) in s.err.iter_mut().zip(&s.g) {
        *e = cfg.residual(t, *g, cfg.target_scale);
    }
    match label {
        Some(l) => {
            s.rref.fill(0.0);
            s.rref[l] = 1.0;
        }
        None => reference_responsibility(&s.err, model.gamma, &mut s.rref),
    }
    let latched = cfg.responsibility == ResponsibilityRule::Latched;
    let label = label.unwrap_or(0);
    // A switch detector k learns only from the segments on either side of its switch, with a
    // normalised step: its rate is divided by the norm of the gradient of its activation,
    // ‖∂(b^k, c^k)/∂(R^k, c^k)‖ when above 1. The unit's gradient grows like exp(s_i), so a
    // misclassified sample where the exponents are already large would otherwise take a step
    // that pushes them past the overflow guard (a logistic classifier on nearly separable
    // data keeps growing its weights). The direction is the exact gradient.
    if latched {
        let x2: f64 = x.iter().map(|v| v * v).sum();
        // Only the detectors on either side of the sample's segment learn from it.
        for k in label.max(1)..(label + 2).min(s.rp_step.len()) {
            let sc = &mut s.rp_step[k];
            let (d, e) = (&s.rdiag[k * n..(k + 1) * n], &s.rexp[k * n..(k + 1) * n]);
            let mut g2 = 1.0; // the intercept's
            for i in 0..n {
                let xe = x[i] * e[i];
                let ti = d[i] * xe;
                g2 += xe * xe + ti * ti * (x2 - x[i] * x[i]);
            }
            *sc = 1.0 / g2.sqrt().max(1.0);
        }
    }
    let rp_rate = |k: usize| {
        if !latched {
            cfg.mu_rp
        } else if k >= 1 && (label == k - 1 || label == k) {
            cfg.mu_rp * s.rp_step[k]
        } else {
            0.0
        }
    };
    let y: f64 = s.g.iter().zip(&s.pi).map(|(g, p)| g * p).sum();
    let yr: f64 = s.g.iter().zip(&s.rref).map(|(g, r)| g * r).sum();
    // Gradient steps into the spare buffers (generators at rate r_RP^k μ, RPs at μ_RP; each
    // reads only the old weights, so the order does not matter); committed only if
    // everything is finite.
    let (rule, lambda) = (cfg.gradient, cfg.lambda);
    let (c, d) = (&mut s.c[..], &mut s.d[..]);
    let sum = descend_bank(
        simd,
        (rule, lambda),
        Bank {
            w: &model.gen_w,
            diag: &s.gdiag,
            exps: &s.gexp,
            u: &s.g,
        },
        x,
        |k| (s.err[k], cfg.mu * s.rref[k]),
        (c, d),
        (&mut s.next_gen, &mut s.next_gdiag),
    ) + descend_bank(
        simd,
        (rule, lambda),
        Bank {
            w: &model.rp_w,
            diag: &s.rdiag,
            exps: &s.rexp,
            u: &s.b,
        },
        x,
        |k| {
            let outer = unit::rp_outer(
                cfg.responsibility,
                cfg.rp_slope,
                s.rref[k],
                s.sig[k],
                s.pi[k],
            );
            (outer, rp_rate(k))
        },
        (c, d),
        (&mut s.next_rp, &mut s.next_rdiag),
    );
    // The detectors' intercepts: −∂J_RP^k/∂c^k = r_RP^k − σ^k (no regularisation).
    let mut bias_ok = true;
    if latched {
        for (k, nb) in s.next_bias.iter_mut().enumerate() {
            *nb = model.rp_bias[k] + rp_rate(k) * (s.rref[k] - s.sig[k]);
            bias_ok &= nb.is_finite();
        }
    }
    // A finite sum of every new weight proves them all finite; otherwise look closer.
    let ok = bias_ok
        && y.is_finite()
        && yr.is_finite()
        && (sum.is_finite() || unit::all_finite(&s.next_gen) && unit::all_finite(&s.next_rp));
    if !ok {
        return Err(non_finite(s, y, yr, nn, loc));
    }
    std::mem::swap(&mut model.gen_w, &mut s.next_gen);
    std::mem::swap(&mut model.rp_w, &mut s.next_rp);
    std::mem::swap(&mut s.gdiag, &mut s.next_gdiag);
    std::mem::swap(&mut s.rdiag, &mut s.next_rdiag);
    if latched {
        std::mem::swap(&mut model.rp_bias, &mut s.next_bias);
    }
    *latch = next_latch;
    Ok((y, yr))
}

/// The m units of one kind (generators or RPs) as the update kernel reads them: weights
/// (m·n², column-major per unit), diagonals and exponentials (m·n), unit outputs (m).
struct Bank<'a> {
    w: &'a [f64],
    diag: &'a [f64],
    exps: &'a [f64],
    u: &'a [f64],
}

/// The gradient step of every unit of `bank` into `next` (weights, diagonals); `outer_rate(k)`
/// gives unit k's outer loss factor and rate. Returns the sum of the new weights (see
/// [`unit::descend`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn descend_bank<S: pulp::Simd>(
    simd: S,
    (rule, lambda): (crate::config::GradientRule, f64),
    bank: Bank<'_>,
    x: &[f64],
    outer_rate: impl Fn(usize) -> (f64, f64),
    (c, d): (&mut [f64], &mut [f64]),
    (next, next_diag): (&mut [f64], &mut [f64]),
) -> f64 {
    let n = x.len();
    let units = (bank.w.chunks_exact(n * n).zip(next.chunks_exact_mut(n * n)))
        .zip(bank.diag.chunks_exact(n).zip(next_diag.chunks_exact_mut(n)))
        .zip(bank.exps.chunks_exact(n).zip(bank.u));
    let mut sum = 0.0;
    for (k, (((w, out), (diag, out_diag)), (exps, &u))) in units.enumerate() {
        unit::factors(simd, rule, diag, x, exps, u, c, d);
        let (outer, rate) = outer_rate(k);
        let (c, d) = (&mut *c, &mut *d);
        sum += unit::descend(
            simd,
            w,
            diag,
            x,
            (c, d),
            (outer, rate, lambda),
            out,
            out_diag,
        );
    }
    sum
}

/// Builds the error for a non-finite update (slow path: finds the culprit).
fn non_finite(s: &Scratch, y: f64, yr: f64, nn: usize, loc: Loc) -> GrpError {
    let bad_layer = |v: &[f64]| v.iter().position(|w| !w.is_finite()).map(|i| i / nn);
    let (what, layer) = if let Some(k) = bad_layer(&s.next_gen) {
        ("generator weight after the update".to_owned(), Some(k))
    } else if let Some(k) = bad_layer(&s.next_rp) {
        ("rp weight after the update".to_owned(), Some(k))
    } else {
        (
            format!("output (prediction {y}, reference prediction {yr})"),
            None,
        )
    };
    GrpError::NonFinite {
        what: format!("{what} (sequence {:?}, step {:?})", loc.sequence, loc.step),
        episode: Some(loc.episode),
        sample: Some(loc.sample),
        layer,
        hint: "lower mu / mu_rp, use input_normalisation = \"maxabs\"; with gradient = \"paper\", \
               a diagonal weight at 0 makes G / W_ii infinite",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::GrpConfig;
    use crate::train::{Sequence, Trainer};

    /// Training with the portable code and with the detected instruction set gives the same
    /// bits (weights and every prediction), for the features' n = 8 and for a width with a tail.
    #[test]
    fn every_instruction_set_trains_the_same_bits() {
        for n in [8usize, 5] {
            let data: Vec<Sequence> = (0..3)
                .map(|s| Sequence {
                    inputs: (0..40 * n)
                        .map(|i| ((i * 13 + s * 7) % 17) as f64 / 17.0 - 0.4)
                        .collect(),
                    targets: (0..40)
                        .map(|t| 30.0 * ((t + s) as f64 * 0.3).sin())
                        .collect(),
                })
                .collect();
            for base in [GrpConfig::default(), GrpConfig::per_step()] {
                let cfg = GrpConfig {
                    layers: 3,
                    inputs: n,
                    segment_every: 2,
                    ..base
                }
                .validate()
                .unwrap();
                let run = |arch: pulp::Arch| {
                    let mut tr = Trainer::new(&cfg, &data, 5).unwrap();
                    tr.arch = arch;
                    let rmse: Vec<u64> = (0..4)
                        .map(|_| tr.run_episode().unwrap().rmse.to_bits())
                        .collect();
                    let labels = tr.labels().to_vec();
                    let m = tr.into_model();
                    let w: Vec<u64> = (m.gen_w.iter().chain(&m.rp_w).chain(&m.rp_bias))
                        .map(|w| w.to_bits())
                        .collect();
                    (rmse, w, labels)
                };
                let r = cfg.reference;
                assert_eq!(run(pulp::Arch::Scalar), run(unit::arch()), "n = {n}, {r:?}");
            }
        }
    }
}
