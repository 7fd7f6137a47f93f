//! The multiplicative unit and its gradients (shared by inference, training and the gradient check).
//!
//! Weights are an n×n row-major matrix, `w[i*n + j] = W_ij`. The unit is
//! `U(x) = Σ_i T_i`, `T_i = W_ii x_i exp(s_i)`, `s_i = Σ_{j≠i} W_ij x_j` — one `exp` per row.

use crate::config::{GradientRule, ResponsibilityRule};

/// Largest exponent `s_i` the learner accepts.
///
/// `exp(80) ≈ 5.5·10³⁴`: far beyond any plausible torque model (with normalised inputs and
/// weights of order one, `s_i` is of order n), yet far enough from the `f64` limit (`exp(709)`)
/// that values, errors and gradients computed from it are still finite, so the check catches a
/// diverging run one step before anything becomes `inf`.
pub const MAX_EXPONENT: f64 = 80.0;

/// `exp(x)` for `x ≤ MAX_EXPONENT`, in plain arithmetic so that the loop over a unit's rows
/// vectorises (libm's `exp` is an opaque call, ~10 ns each here, and would dominate an update).
///
/// Cody–Waite reduction `x = k ln2 + r`, |r| ≤ ln2/2, then the Taylor polynomial of degree 13
/// (truncation < 4·10⁻¹⁸ relative) and `2^k` built from the exponent bits; max error a few ulp
/// (tested against `f64::exp`). Below −708 the result is flushed to 0 (libm would return values
/// under 3·10⁻³⁰⁸, down to subnormals). Being plain IEEE arithmetic, it gives the
/// same bits on every platform, unlike libm versions.
#[inline(always)]
pub(crate) fn exp_bounded(x: f64) -> f64 {
    // fdlibm's split of ln 2: the high part has 32 zero low bits, so k·LN2_HI is exact.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5·2⁵²: adding it rounds to an integer
    let x0 = x;
    let x = x.max(-708.0);
    let t = x * std::f64::consts::LOG2_E + MAGIC;
    let k = t - MAGIC;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    const C: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
        1.0 / 40320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let mut p = C[13];
    for c in C[..13].iter().rev() {
        p = p * r + c;
    }
    // t's low mantissa bits hold k (two's complement); k + 1023 ∈ [1, 1139] here.
    let scale = f64::from_bits(t.to_bits().wrapping_add(1023) << 52);
    if x0 < -708.0 { 0.0 } else { p * scale }
}

/// Dot product with four independent accumulators (vectorisable, order fixed for determinism).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    for (l, (x, y)) in ra.iter().zip(rb).enumerate() {
        acc[l] += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Evaluates the unit. Writes `exp(s_i)` into `exps` (length n) and returns `U(x)`, or
/// `Err(s_i)` for the first exponent that is above [`MAX_EXPONENT`] or NaN.
///
/// `s_i` is computed as the full row dot product minus `W_ii x_i` (one vectorised dot per row);
/// the diagonal thereby enters `s_i` only at rounding level (ε |W_ii x_i|).
#[inline]
pub(crate) fn eval(w: &[f64], x: &[f64], exps: &mut [f64]) -> Result<f64, f64> {
    let exps = &mut exps[..x.len()];
    exponents(w, x, exps)?;
    exp_in_place(exps);
    Ok(combine(w, x, exps))
}

/// The first step of [`eval`]: writes the exponents `s_i` into `s` (length n), or returns
/// `Err(s_i)` for the first one that is above [`MAX_EXPONENT`] or NaN.
///
/// The training kernel computes the exponents of all 2m units first, then takes every `exp`
/// in one [`exp_in_place`] pass, then [`combine`]s: the same operations on each value as
/// [`eval`], so the same bits.
#[inline(always)]
pub(crate) fn exponents(w: &[f64], x: &[f64], s: &mut [f64]) -> Result<(), f64> {
    // The SPEC's width gets a fully unrolled kernel; any other width the generic loop.
    if x.len() == 8 {
        exponents_fixed::<8>(w, x, s)
    } else {
        exponents_dyn(w, x, s)
    }
}

/// The first exponent that fails the check (slow path of [`exponents`]).
#[cold]
fn first_bad(s: &[f64]) -> f64 {
    s.iter()
        .copied()
        .find(|s| s.is_nan() || *s > MAX_EXPONENT)
        .unwrap_or(f64::NAN)
}

/// [`exponents`] for a compile-time width N (the compiler unrolls and vectorises the dots).
#[inline(always)]
fn exponents_fixed<const N: usize>(w: &[f64], x: &[f64], s: &mut [f64]) -> Result<(), f64> {
    let x: &[f64; N] = x.try_into().unwrap_or_else(|_| unreachable!());
    let s: &mut [f64; N] = (&mut s[..N]).try_into().unwrap_or_else(|_| unreachable!());
    let mut bad = false;
    for (i, si) in s.iter_mut().enumerate() {
        let row: &[f64; N] = w[i * N..(i + 1) * N]
            .try_into()
            .unwrap_or_else(|_| unreachable!());
        let v = dot(row, x) - row[i] * x[i];
        bad |= v.is_nan() | (v > MAX_EXPONENT);
        *si = v;
    }
    if bad { Err(first_bad(s)) } else { Ok(()) }
}

#[inline(always)]
fn exponents_dyn(w: &[f64], x: &[f64], s: &mut [f64]) -> Result<(), f64> {
    let n = x.len();
    debug_assert_eq!(w.len(), n * n);
    let s = &mut s[..n];
    let mut bad = false;
    for (i, (row, si)) in w.chunks_exact(n).zip(s.iter_mut()).enumerate() {
        let v = dot(row, x) - row[i] * x[i];
        bad |= v.is_nan() | (v > MAX_EXPONENT);
        *si = v;
    }
    if bad { Err(first_bad(s)) } else { Ok(()) }
}

/// `v_i ← exp(v_i)` ([`exp_bounded`]) for checked exponents.
///
/// Call it on run-time lengths only: LLVM's loop vectoriser turns that into SIMD code, whereas
/// a loop over a constant 8 elements is fully unrolled first and then left scalar (measured:
/// about twice the instructions).
#[inline(always)]
pub(crate) fn exp_in_place(v: &mut [f64]) {
    for s in v.iter_mut() {
        *s = exp_bounded(*s);
    }
}

/// The last step of [`eval`]: `U = Σ_i W_ii x_i exp(s_i)` from the exponentials.
#[inline(always)]
pub(crate) fn combine(w: &[f64], x: &[f64], exps: &[f64]) -> f64 {
    let n = x.len();
    let mut u = 0.0;
    for (i, (xi, e)) in x.iter().zip(exps).enumerate() {
        u += w[i * n + i] * xi * e;
    }
    u
}

/// Gradient factors of the unit. For both rules the gradient has the form
/// `∂U/∂W_ij = c_i x_j` (j ≠ i) and `∂U/∂W_ii = d_i`:
/// exact `c_i = T_i`, `d_i = x_i exp(s_i)`; paper `c_i = U`, `d_i = U / W_ii`.
#[inline(always)]
pub(crate) fn factors(
    rule: GradientRule,
    w: &[f64],
    x: &[f64],
    exps: &[f64],
    u: f64,
    c: &mut [f64],
    d: &mut [f64],
) {
    let n = x.len();
    match rule {
        GradientRule::Exact => {
            for i in 0..n {
                let di = x[i] * exps[i];
                d[i] = di;
                c[i] = w[i * n + i] * di;
            }
        }
        GradientRule::Paper => {
            for i in 0..n {
                c[i] = u;
                d[i] = u / w[i * n + i];
            }
        }
    }
}

/// One gradient step: `out = w + rate (g ∂U/∂W − λ w)`, with `∂U/∂W` given by [`factors`].
/// `g` is the outer factor of the loss (the error, `−∂J/∂U`).
#[inline(always)]
#[allow(clippy::too_many_arguments)] // a hot kernel: explicit slices, no struct packing
pub(crate) fn descend(
    w: &[f64],
    x: &[f64],
    c: &[f64],
    d: &[f64],
    g: f64,
    rate: f64,
    lambda: f64,
    out: &mut [f64],
) {
    if x.len() == 8 {
        return descend_fixed::<8>(w, x, c, d, g, rate, lambda, out);
    }
    let n = x.len();
    let decay = 1.0 - rate * lambda;
    let rg = rate * g;
    for (i, (orow, wrow)) in out.chunks_exact_mut(n).zip(w.chunks_exact(n)).enumerate() {
        let f = rg * c[i];
        for ((o, &wij), &xj) in orow.iter_mut().zip(wrow).zip(x) {
            *o = decay * wij + f * xj;
        }
        orow[i] = decay * wrow[i] + rg * d[i];
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn descend_fixed<const N: usize>(
    w: &[f64],
    x: &[f64],
    c: &[f64],
    d: &[f64],
    g: f64,
    rate: f64,
    lambda: f64,
    out: &mut [f64],
) {
    let x: &[f64; N] = x.try_into().unwrap_or_else(|_| unreachable!());
    let decay = 1.0 - rate * lambda;
    let rg = rate * g;
    for i in 0..N {
        let wrow: &[f64; N] = w[i * N..(i + 1) * N]
            .try_into()
            .unwrap_or_else(|_| unreachable!());
        let orow: &mut [f64; N] = (&mut out[i * N..(i + 1) * N])
            .try_into()
            .unwrap_or_else(|_| unreachable!());
        let f = rg * c[i];
        for j in 0..N {
            orow[j] = decay * wrow[j] + f * x[j];
        }
        orow[i] = decay * wrow[i] + rg * d[i];
    }
}

/// The full gradient `∂U/∂W` (n×n) from the factors.
pub(crate) fn unit_gradient(x: &[f64], c: &[f64], d: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (i, orow) in out.chunks_exact_mut(n).enumerate() {
        for (o, &xj) in orow.iter_mut().zip(x) {
            *o = c[i] * xj;
        }
        orow[i] = d[i];
    }
}

/// True when every value is finite (vectorisable: `v · 0` is 0 for finite v, NaN otherwise).
#[inline(always)]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 8];
    let mut chunks = v.chunks_exact(8);
    for ch in &mut chunks {
        for (a, &x) in acc.iter_mut().zip(ch) {
            *a += x * 0.0;
        }
    }
    for (a, &x) in acc.iter_mut().zip(chunks.remainder()) {
        *a += x * 0.0;
    }
    acc.iter().sum::<f64>() == 0.0
}

/// Numerically stable logistic function.
#[inline(always)]
pub(crate) fn sigmoid(z: f64) -> f64 {
    // Arguments of exp are ≤ 0 here, inside exp_bounded's domain.
    if z >= 0.0 {
        1.0 / (1.0 + exp_bounded(-z))
    } else {
        let e = exp_bounded(z);
        e / (1.0 + e)
    }
}

/// `ln σ(z)`, stable for any z.
#[inline]
fn ln_sigmoid(z: f64) -> f64 {
    if z >= 0.0 {
        -(-z).exp().ln_1p()
    } else {
        z - z.exp().ln_1p()
    }
}

/// In-place numerically stable softmax of `v`.
#[inline(always)]
pub(crate) fn softmax_in_place(v: &mut [f64]) {
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut sum = 0.0;
    for a in v.iter_mut() {
        *a = exp_bounded(*a - max); // argument ≤ 0
        sum += *a;
    }
    let inv = 1.0 / sum;
    for a in v.iter_mut() {
        *a *= inv;
    }
}

/// From RP activations `b` compute the sigmoids `sig = σ(w b)` (the quantity trained under the
/// sigmoid rules) and the responsibilities `pi` that weight the generators in the output.
#[inline(always)]
pub(crate) fn responsibilities(
    rule: ResponsibilityRule,
    slope: f64,
    b: &[f64],
    sig: &mut [f64],
    pi: &mut [f64],
) {
    for (s, &bk) in sig.iter_mut().zip(b) {
        *s = sigmoid(slope * bk);
    }
    match rule {
        ResponsibilityRule::Sigmoid => pi.copy_from_slice(sig),
        ResponsibilityRule::NormalisedSigmoid => {
            for (p, &bk) in pi.iter_mut().zip(b) {
                *p = ln_sigmoid(slope * bk);
            }
            softmax_in_place(pi);
        }
        ResponsibilityRule::Softmax => {
            for (p, &bk) in pi.iter_mut().zip(b) {
                *p = slope * bk;
            }
            softmax_in_place(pi);
        }
    }
}

/// The outer factor `−∂J_RP/∂b^k` of the RP loss of each rule (see [`ResponsibilityRule`]).
#[inline(always)]
pub(crate) fn rp_outer(rule: ResponsibilityRule, slope: f64, r_ref: f64, sig: f64, pi: f64) -> f64 {
    match rule {
        ResponsibilityRule::Sigmoid | ResponsibilityRule::NormalisedSigmoid => {
            (r_ref - sig) * slope * sig * (1.0 - sig)
        }
        ResponsibilityRule::Softmax => slope * (r_ref - pi),
    }
}

/// Reference responsibilities `out_k = softmax_k(−γ |e_k|)`, computed stably (shifted by the
/// smallest error, so the best layer gets `exp(0) = 1` before normalisation). With one layer the
/// result is exactly 1. `errors_abs` may hold signed errors: their absolute value is used.
#[inline(always)]
pub fn reference_responsibility(errors_abs: &[f64], gamma: f64, out: &mut [f64]) {
    let n = errors_abs.len().min(out.len());
    let min = errors_abs[..n]
        .iter()
        .map(|e| e.abs())
        .fold(f64::INFINITY, f64::min);
    let mut sum = 0.0;
    for (o, e) in out[..n].iter_mut().zip(&errors_abs[..n]) {
        *o = exp_bounded(-gamma * (e.abs() - min)); // argument ≤ 0; exactly 1 at the best layer
        sum += *o;
    }
    let inv = 1.0 / sum;
    for o in &mut out[..n] {
        *o *= inv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descend_is_w_plus_rate_times_gradient() {
        let n = 3;
        let w: Vec<f64> = (0..9).map(|k| 0.1 * k as f64 - 0.3).collect();
        let x = [0.5, 1.5, 0.25];
        let mut e = [0.0; 3];
        let u = eval(&w, &x, &mut e).unwrap();
        let (mut c, mut d) = ([0.0; 3], [0.0; 3]);
        factors(GradientRule::Exact, &w, &x, &e, u, &mut c, &mut d);
        let mut g = vec![0.0; n * n];
        unit_gradient(&x, &c, &d, &mut g);
        let mut out = vec![0.0; n * n];
        descend(&w, &x, &c, &d, 0.7, 1e-2, 1e-3, &mut out);
        for k in 0..n * n {
            let want = w[k] + 1e-2 * (0.7 * g[k] - 1e-3 * w[k]);
            assert!((out[k] - want).abs() <= 1e-15, "{k}");
        }
    }

    #[test]
    fn exp_bounded_matches_libm() {
        let mut worst = 0.0f64;
        let mut x = -708.0;
        while x <= MAX_EXPONENT {
            let (a, b) = (exp_bounded(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
            x += 0.0137;
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            1.0,
            -1.0,
            MAX_EXPONENT,
            0.5 * std::f64::consts::LN_2,
        ] {
            let (a, b) = (exp_bounded(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst relative error {worst:e}");
        assert_eq!(exp_bounded(0.0), 1.0);
        assert_eq!(exp_bounded(-1e6), 0.0);
        assert_eq!(exp_bounded(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn all_finite_detects_nan_and_inf() {
        let mut v = vec![1.0; 19];
        assert!(all_finite(&v));
        v[18] = f64::NAN;
        assert!(!all_finite(&v));
        v[18] = 0.0;
        v[3] = f64::NEG_INFINITY;
        assert!(!all_finite(&v));
    }

    #[test]
    fn normalised_sigmoid_survives_underflow() {
        let b = [-1e4, -2e4];
        let (mut s, mut p) = ([0.0; 2], [0.0; 2]);
        responsibilities(
            ResponsibilityRule::NormalisedSigmoid,
            1.0,
            &b,
            &mut s,
            &mut p,
        );
        assert!(p.iter().all(|v| v.is_finite()));
        assert!((p[0] + p[1] - 1.0).abs() < 1e-12);
    }
}
