//! The multiplicative unit and its gradients (shared by inference, training and the gradient check).
//!
//! The unit is `U(x) = Σ_i T_i`, `T_i = W_ii x_i exp(s_i)`, `s_i = Σ_{j≠i} W_ij x_j` — one
//! `exp` per row. Weights are stored **column-major** (`wt[j*n + i] = W_ij`, column j of W
//! contiguous): every step of the kernel is then lane-wise over the rows i — the exponents are
//! sums of columns scaled by `x_j`, the gradient step updates a column with `x_j` times a
//! per-row factor — so it is written with plain lane-wise SIMD operations (pulp's portable
//! [`Simd`] API), without horizontal sums or shuffles. Callers run the kernels under
//! [`arch`]'s dispatch, so they are compiled for the CPU's widest instruction set; every one
//! gives the same bits. The public API ([`crate::Grp::generator_weights`], model files)
//! speaks row-major.
use std::sync::OnceLock;

use pulp::{Arch, Simd};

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

/// The instruction set the kernels run with: detected once per process (AVX-512 or AVX2 on
/// x86-64 where the CPU has them, NEON on aarch64, else portable code). Every choice computes
/// the same operations in the same order, so the same bits: Rust never contracts `a * b + c`
/// into an FMA nor reassociates a sum, and the kernels use separate multiplies and adds.
pub(crate) fn arch() -> Arch {
    static ARCH: OnceLock<Arch> = OnceLock::new();
    *ARCH.get_or_init(Arch::new)
}

/// Evaluates the unit (weights `wt` column-major). `scratch` has length 2n: writes `exp(s_i)`
/// into its first half (and the diagonal into the second). Returns `U(x)`, or `Err(s_i)` for
/// the first exponent that is above [`MAX_EXPONENT`] or NaN.
#[inline(always)]
pub(crate) fn eval<S: Simd>(
    simd: S,
    wt: &[f64],
    x: &[f64],
    scratch: &mut [f64],
) -> Result<f64, f64> {
    let n = x.len();
    let (exps, diag) = scratch[..2 * n].split_at_mut(n);
    diagonal(wt, diag);
    exponents(simd, wt, diag, x, exps)?;
    exp_in_place(exps);
    Ok(combine(diag, x, exps))
}

/// Copies the diagonal of the n×n matrix `w` (either layout) into `diag` (length n).
#[inline(always)]
pub(crate) fn diagonal(w: &[f64], diag: &mut [f64]) {
    let n = diag.len();
    for (i, d) in diag.iter_mut().enumerate() {
        *d = w[i * n + i];
    }
}

/// `out_i = a_i b_i`, in SIMD blocks.
#[inline(always)]
fn mul_into<S: Simd>(simd: S, a: &[f64], b: &[f64], out: &mut [f64]) {
    let (ah, at) = S::as_simd_f64s(a);
    let (bh, bt) = S::as_simd_f64s(b);
    let (oh, ot) = S::as_mut_simd_f64s(out);
    for ((o, &a), &b) in oh.iter_mut().zip(ah).zip(bh) {
        *o = simd.mul_f64s(a, b);
    }
    for ((o, a), b) in ot.iter_mut().zip(at).zip(bt) {
        *o = a * b;
    }
}

/// The first step of [`eval`]: writes the exponents `s_i` into `s` (length n), or returns
/// `Err(s_i)` for the first one that is above [`MAX_EXPONENT`] or NaN.
///
/// `s_i` is the full row sum `Σ_j W_ij x_j`, accumulated as four partial sums over
/// `j ≡ 0, 1, 2, 3 (mod 4)` in increasing j and added as `(a_0 + a_1) + (a_2 + a_3)`, minus
/// `W_ii x_i`; the diagonal thereby enters `s_i` only at rounding level (ε |W_ii x_i|). Each
/// partial sum is a vector over the rows. The order is fixed, the same on every instruction
/// set and for every n.
///
/// The training kernel computes the exponents of all 2m units first, then takes every `exp`
/// in one [`exp_in_place`] pass, then [`combine`]s: the same operations on each value as
/// [`eval`], so the same bits.
#[inline(always)]
pub(crate) fn exponents<S: Simd>(
    simd: S,
    wt: &[f64],
    diag: &[f64],
    x: &[f64],
    s: &mut [f64],
) -> Result<(), f64> {
    // The features' width (8) gets a kernel specialised for it (constant trip counts, unrolled).
    if x.len() == 8 {
        exponents_n(simd, &wt[..64], &diag[..8], &x[..8], &mut s[..8])
    } else {
        let n = x.len();
        exponents_n(simd, &wt[..n * n], &diag[..n], x, &mut s[..n])
    }
}

#[inline(always)]
fn exponents_n<S: Simd>(
    simd: S,
    wt: &[f64],
    diag: &[f64],
    x: &[f64],
    s: &mut [f64],
) -> Result<(), f64> {
    let n = x.len();
    let (sh, st) = S::as_mut_simd_f64s(s);
    let blocks = sh.len();
    // Rows in SIMD blocks: a_l += column_j[rows] · x_j, four columns at a time.
    for (b, sb) in sh.iter_mut().enumerate() {
        let col = |j: usize| S::as_simd_f64s(&wt[j * n..(j + 1) * n]).0[b];
        let mul = |j: usize| simd.mul_f64s(col(j), simd.splat_f64s(x[j]));
        let mut a = [simd.splat_f64s(0.0); 4];
        let full = n / 4 * 4;
        for j0 in (0..full).step_by(4) {
            for (l, al) in a.iter_mut().enumerate() {
                *al = simd.add_f64s(*al, mul(j0 + l));
            }
        }
        for (l, j) in (full..n).enumerate() {
            a[l] = simd.add_f64s(a[l], mul(j));
        }
        *sb = simd.add_f64s(simd.add_f64s(a[0], a[1]), simd.add_f64s(a[2], a[3]));
    }
    // The rows left over (n not a multiple of the lane count), in the same order.
    let i0 = blocks * S::F64_LANES;
    for (r, si) in st.iter_mut().enumerate() {
        let i = i0 + r;
        let mut a = [0.0f64; 4];
        for (j, xj) in x.iter().enumerate() {
            a[j % 4] += wt[j * n + i] * xj;
        }
        *si = (a[0] + a[1]) + (a[2] + a[3]);
    }
    // Minus the diagonal terms, in SIMD blocks.
    let (dh, dt) = S::as_simd_f64s(diag);
    let (xh, xt) = S::as_simd_f64s(x);
    let (sh, st) = S::as_mut_simd_f64s(s);
    for ((sb, &d), &xb) in sh.iter_mut().zip(dh).zip(xh) {
        *sb = simd.sub_f64s(*sb, simd.mul_f64s(d, xb));
    }
    for ((si, d), xi) in st.iter_mut().zip(dt).zip(xt) {
        *si -= d * xi;
    }
    let mut bad = false;
    for &v in s.iter() {
        bad |= v.is_nan() | (v > MAX_EXPONENT);
    }
    if bad { Err(first_bad(s)) } else { Ok(()) }
}

/// The first exponent that fails the check (slow path of [`exponents`]).
#[cold]
fn first_bad(s: &[f64]) -> f64 {
    s.iter()
        .copied()
        .find(|s| s.is_nan() || *s > MAX_EXPONENT)
        .unwrap_or(f64::NAN)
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

/// The last step of [`eval`]: `U = Σ_i W_ii x_i exp(s_i)` from the diagonal and the
/// exponentials, summed in order.
#[inline(always)]
pub(crate) fn combine(diag: &[f64], x: &[f64], exps: &[f64]) -> f64 {
    let mut u = 0.0;
    for ((wii, xi), e) in diag.iter().zip(x).zip(exps) {
        u += wii * xi * e;
    }
    u
}

/// Gradient factors of the unit. For both rules the gradient has the form
/// `∂U/∂W_ij = c_i x_j` (j ≠ i) and `∂U/∂W_ii = d_i`:
/// exact `c_i = T_i`, `d_i = x_i exp(s_i)`; paper `c_i = U`, `d_i = U / W_ii`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn factors<S: Simd>(
    simd: S,
    rule: GradientRule,
    diag: &[f64],
    x: &[f64],
    exps: &[f64],
    u: f64,
    c: &mut [f64],
    d: &mut [f64],
) {
    let n = x.len();
    let (c, d) = (&mut c[..n], &mut d[..n]);
    match rule {
        GradientRule::Exact => {
            mul_into(simd, x, exps, d);
            mul_into(simd, diag, d, c);
        }
        GradientRule::Paper => {
            for ((ci, di), wii) in c.iter_mut().zip(d.iter_mut()).zip(diag) {
                *ci = u;
                *di = u / wii;
            }
        }
    }
}

/// One gradient step: `out = w + rate (g ∂U/∂W − λ w)`, with `∂U/∂W` given by [`factors`]
/// (`wt` and `out` column-major). `g` is the outer factor of the loss (the error, `−∂J/∂U`).
///
/// Off the diagonal `out_ij = (1 − rate λ) W_ij + (rate g c_i) x_j`, on it
/// `out_ii = (1 − rate λ) W_ii + (rate g) d_i`; the new diagonal also goes to `out_diag`.
/// Overwrites the factors `c`, `d` (with `rate g c` and the new diagonal).
///
/// Returns a sum of the values written: finite whenever all of them are, so that a finite
/// sum proves the step finite without a second pass (the sum also includes the off-diagonal
/// formula at the diagonal positions, which are then overwritten: a non-finite sum is
/// therefore only a reason to look, see [`all_finite`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)] // a hot kernel: explicit slices, no struct packing
pub(crate) fn descend<S: Simd>(
    simd: S,
    wt: &[f64],
    diag: &[f64],
    x: &[f64],
    (c, d): (&mut [f64], &mut [f64]),
    (g, rate, lambda): (f64, f64, f64),
    out: &mut [f64],
    out_diag: &mut [f64],
) -> f64 {
    let n = x.len();
    if n == 8 {
        let (c, d) = (&mut c[..8], &mut d[..8]);
        let (w, dg, x, o, od) = (
            &wt[..64],
            &diag[..8],
            &x[..8],
            &mut out[..64],
            &mut out_diag[..8],
        );
        descend_n(simd, w, dg, x, (c, d), (g, rate, lambda), o, od)
    } else {
        let nn = n * n;
        let (c, d) = (&mut c[..n], &mut d[..n]);
        let (w, dg, o, od) = (&wt[..nn], &diag[..n], &mut out[..nn], &mut out_diag[..n]);
        descend_n(simd, w, dg, x, (c, d), (g, rate, lambda), o, od)
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn descend_n<S: Simd>(
    simd: S,
    wt: &[f64],
    diag: &[f64],
    x: &[f64],
    (c, d): (&mut [f64], &mut [f64]),
    (g, rate, lambda): (f64, f64, f64),
    out: &mut [f64],
    out_diag: &mut [f64],
) -> f64 {
    let n = x.len();
    let decay = 1.0 - rate * lambda;
    let rg = rate * g;
    let vdecay = simd.splat_f64s(decay);
    let vrg = simd.splat_f64s(rg);
    // c ← rg c and the new diagonal decay W_ii + rg d_i, in SIMD blocks; d ← the new diagonal.
    {
        let (ch, ct) = S::as_mut_simd_f64s(c);
        for cb in ch.iter_mut() {
            *cb = simd.mul_f64s(vrg, *cb);
        }
        for ci in ct.iter_mut() {
            *ci *= rg;
        }
        let (wh, wtl) = S::as_simd_f64s(diag);
        let (dh, dt) = S::as_mut_simd_f64s(d);
        for (db, &w) in dh.iter_mut().zip(wh) {
            *db = simd.add_f64s(simd.mul_f64s(vdecay, w), simd.mul_f64s(vrg, *db));
        }
        for (di, w) in dt.iter_mut().zip(wtl) {
            *di = decay * w + rg * *di;
        }
    }
    let (fh, ft) = S::as_simd_f64s(c);
    let mut vsum = simd.splat_f64s(0.0);
    let mut sum = 0.0;
    for ((ocol, wcol), &xj) in out.chunks_exact_mut(n).zip(wt.chunks_exact(n)).zip(x) {
        let vx = simd.splat_f64s(xj);
        let (oh, ot) = S::as_mut_simd_f64s(ocol);
        let (wh, wtail) = S::as_simd_f64s(wcol);
        for ((o, &w), &f) in oh.iter_mut().zip(wh).zip(fh) {
            *o = simd.add_f64s(simd.mul_f64s(vdecay, w), simd.mul_f64s(f, vx));
            vsum = simd.add_f64s(vsum, *o);
        }
        for ((o, &w), &f) in ot.iter_mut().zip(wtail).zip(ft) {
            *o = decay * w + f * xj;
            sum += *o;
        }
    }
    for (i, (&v, od)) in d.iter().zip(out_diag.iter_mut()).enumerate() {
        out[i * n + i] = v;
        *od = v;
        sum += v;
    }
    simd.reduce_sum_f64s(vsum) + sum
}

/// The full gradient `∂U/∂W` (n×n, **row-major**) from the factors.
pub(crate) fn unit_gradient(x: &[f64], c: &[f64], d: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (i, orow) in out.chunks_exact_mut(n).enumerate() {
        for (o, &xj) in orow.iter_mut().zip(x) {
            *o = c[i] * xj;
        }
        orow[i] = d[i];
    }
}

/// The transpose of a square n×n matrix (row-major ↔ column-major).
pub(crate) fn transposed(w: &[f64], n: usize) -> Vec<f64> {
    (0..n * n).map(|k| w[(k % n) * n + k / n]).collect()
}

/// True when every value is finite (the slow path of the check after [`descend`]).
#[cold]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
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

/// `ln(1 + u)` for `u ∈ [0, 1]`: `2 atanh(s)` with `s = u / (2 + u) ∈ [0, 1/3]`, its odd series
/// to `s³³` (truncation < 2·10⁻¹⁸ relative); max error a few ulp (tested against
/// `f64::ln_1p`). Plain IEEE arithmetic in a fixed order, so the same bits on every platform,
/// unlike libm's `ln_1p`.
#[inline]
fn ln_1p_unit(u: f64) -> f64 {
    const C: [f64; 17] = [
        1.0,
        1.0 / 3.0,
        1.0 / 5.0,
        1.0 / 7.0,
        1.0 / 9.0,
        1.0 / 11.0,
        1.0 / 13.0,
        1.0 / 15.0,
        1.0 / 17.0,
        1.0 / 19.0,
        1.0 / 21.0,
        1.0 / 23.0,
        1.0 / 25.0,
        1.0 / 27.0,
        1.0 / 29.0,
        1.0 / 31.0,
        1.0 / 33.0,
    ];
    let s = u / (2.0 + u);
    let s2 = s * s;
    let mut p = C[16];
    for c in C[..16].iter().rev() {
        p = p * s2 + c;
    }
    2.0 * s * p
}

/// `ln σ(z)`, stable for any z: `−ln(1 + e^{−z})` for z ≥ 0, `z − ln(1 + e^z)` below, from
/// [`exp_bounded`] and [`ln_1p_unit`] (the same bits on every platform, as the rest of the
/// learner's arithmetic).
#[inline]
fn ln_sigmoid(z: f64) -> f64 {
    if z >= 0.0 {
        -ln_1p_unit(exp_bounded(-z))
    } else {
        z - ln_1p_unit(exp_bounded(z))
    }
}

/// In-place numerically stable softmax of `v`.
#[inline(always)]
pub(crate) fn softmax_in_place(v: &mut [f64]) {
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for a in v.iter_mut() {
        *a -= max; // ≤ 0
    }
    exp_in_place(v);
    let sum: f64 = v.iter().sum();
    let inv = 1.0 / sum;
    for a in v.iter_mut() {
        *a *= inv;
    }
}

/// From RP activations `b` compute the responsibilities `pi` that weight the generators in the
/// output and, under the sigmoid and latched rules, the sigmoids `sig = σ(w b)` they train (`sig`
/// is left as it is under the softmax rule, which does not use it). Under the latched rule
/// `latch` is the layer in charge before this step: it advances by one when the next layer's
/// sigmoid exceeds ½, and `pi` is one-hot on it; the other rules ignore it. The latched rule's
/// sigmoids carry an intercept per layer, `σ(w b^k + c^k)` (`bias`); the others have none.
#[inline(always)]
pub(crate) fn responsibilities(
    rule: ResponsibilityRule,
    slope: f64,
    (b, bias): (&[f64], &[f64]),
    sig: &mut [f64],
    pi: &mut [f64],
    latch: &mut usize,
) {
    if rule == ResponsibilityRule::Latched {
        for ((s, &bk), &ck) in sig.iter_mut().zip(b).zip(bias) {
            *s = sigmoid(slope * bk + ck);
        }
    } else if rule != ResponsibilityRule::Softmax {
        for (s, &bk) in sig.iter_mut().zip(b) {
            *s = sigmoid(slope * bk);
        }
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
        ResponsibilityRule::Latched => {
            let c = (*latch).min(pi.len() - 1);
            let c = if c + 1 < pi.len() && sig[c + 1] > 0.5 {
                c + 1
            } else {
                c
            };
            *latch = c;
            pi.fill(0.0);
            pi[c] = 1.0;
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
        ResponsibilityRule::Latched => slope * (r_ref - sig),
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
    for (o, e) in out[..n].iter_mut().zip(&errors_abs[..n]) {
        *o = -gamma * (e.abs() - min); // ≤ 0; exactly 0 at the best layer (exp gives 1)
    }
    exp_in_place(&mut out[..n]);
    let sum: f64 = out[..n].iter().sum();
    let inv = 1.0 / sum;
    for o in &mut out[..n] {
        *o *= inv;
    }
}

#[cfg(test)]
mod tests;
