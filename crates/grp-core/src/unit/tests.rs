use super::*;

/// Evaluates and descends one unit of width n with `simd`; checks both against the
/// formulas written out on the row-major matrix; returns every value computed.
fn unit_step<S: Simd>(simd: S, n: usize) -> Vec<f64> {
    let w: Vec<f64> = (0..n * n)
        .map(|k| 0.37 * ((k * 7) % 11) as f64 / 11.0 - 0.15)
        .collect();
    let wt = transposed(&w, n);
    let x: Vec<f64> = (0..n).map(|i| 0.9 - 0.23 * i as f64).collect();
    let mut scratch = vec![0.0; 2 * n];
    let u = eval(simd, &wt, &x, &mut scratch).unwrap();
    let direct: f64 = (0..n)
        .map(|i| {
            let s: f64 = (0..n)
                .filter(|&j| j != i)
                .map(|j| w[i * n + j] * x[j])
                .sum();
            w[i * n + i] * x[i] * s.exp()
        })
        .sum();
    assert!(
        (u - direct).abs() <= 1e-14 * direct.abs(),
        "n = {n}: {u} vs {direct}"
    );
    let (exps, diag) = scratch.split_at(n);
    let (mut c, mut d) = (vec![0.0; n], vec![0.0; n]);
    factors(simd, GradientRule::Exact, diag, &x, exps, u, &mut c, &mut d);
    let mut g = vec![0.0; n * n];
    unit_gradient(&x, &c, &d, &mut g);
    let (mut out, mut out_diag) = (vec![0.0; n * n], vec![0.0; n]);
    let (g_out, rate, lambda) = (0.7, 1e-2, 1e-3);
    let sum = descend(
        simd,
        &wt,
        diag,
        &x,
        (&mut c, &mut d),
        (g_out, rate, lambda),
        &mut out,
        &mut out_diag,
    );
    assert!((sum - out.iter().sum::<f64>()).abs() < 1.0, "{sum}");
    let new = transposed(&out, n);
    for k in 0..n * n {
        let want = w[k] + rate * (g_out * g[k] - lambda * w[k]);
        assert!((new[k] - want).abs() <= 1e-15, "n = {n}, {k}");
    }
    for i in 0..n {
        assert_eq!(out_diag[i], out[i * n + i]);
    }
    let mut all = vec![u];
    all.extend(scratch.iter().chain(&out));
    all
}

#[test]
fn kernels_match_the_formulas_and_every_instruction_set_gives_the_same_bits() {
    struct Op(usize);
    impl pulp::WithSimd for Op {
        type Output = Vec<f64>;
        fn with_simd<S: Simd>(self, simd: S) -> Vec<f64> {
            unit_step(simd, self.0)
        }
    }
    // n = 8 takes the specialised path; 3, 5 and 11 leave rows over for the scalar tail.
    for n in [1, 3, 5, 8, 11] {
        let portable = unit_step(pulp::Scalar::new(), n);
        let detected = arch().dispatch(Op(n));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&portable), bits(&detected), "n = {n}, {:?}", arch());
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

/// `ln_sigmoid` of -3.5, -0.25, 0, 0.7 and 12 (ln σ(0) = −ln 2 is 1 ulp above the correctly
/// rounded value).
const PINNED_LN_SIGMOID: [u64; 5] = [
    0xc00c_3ced_c98c_2f91,
    0xbfea_6e18_819b_6b46,
    0xbfe6_2e42_fefa_39ee,
    0xbfd9_cdcc_db8a_a7eb,
    0xbed9_c547_0b03_3d21,
];

#[test]
fn ln_sigmoid_matches_libm_and_is_our_own_arithmetic() {
    let mut worst = 0.0f64;
    let mut u = 0.0;
    while u <= 1.0 {
        let (a, b) = (ln_1p_unit(u), u.ln_1p());
        if b != 0.0 {
            worst = worst.max(((a - b) / b).abs());
        }
        u += 0.000_731;
    }
    for u in [1e-300, 1e-17, 1e-8, 0.5, 1.0] {
        let (a, b) = (ln_1p_unit(u), u.ln_1p());
        worst = worst.max(((a - b) / b).abs());
    }
    assert!(
        worst < 4.0 * f64::EPSILON,
        "ln_1p: worst relative error {worst:e}"
    );
    assert_eq!(ln_1p_unit(0.0), 0.0);
    let libm = |z: f64| {
        if z >= 0.0 {
            -(-z).exp().ln_1p()
        } else {
            z - z.exp().ln_1p()
        }
    };
    let mut worst = 0.0f64;
    let mut z = -40.0;
    while z <= 40.0 {
        let (a, b) = (ln_sigmoid(z), libm(z));
        worst = worst.max(((a - b) / b).abs());
        z += 0.0173;
    }
    assert!(
        worst < 8.0 * f64::EPSILON,
        "ln σ: worst relative error {worst:e}"
    );
    assert_eq!(ln_sigmoid(-1e6), -1e6);
    assert_eq!(ln_sigmoid(1e6), -0.0);
    // The same bits on every platform: pinned.
    let bits: Vec<u64> = [-3.5, -0.25, 0.0, 0.7, 12.0]
        .iter()
        .map(|&z| ln_sigmoid(z).to_bits())
        .collect();
    assert_eq!(bits, PINNED_LN_SIGMOID, "{bits:#x?}");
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

/// The latched rule advances one layer at a time, only when the next layer's sigmoid is
/// above ½, and never goes back.
#[test]
fn latched_responsibility_advances_by_one_and_never_back() {
    let (mut s, mut p, mut c) = ([0.0; 3], [0.0; 3], 0usize);
    let mut step = |b: [f64; 3], c: &mut usize| {
        responsibilities(
            ResponsibilityRule::Latched,
            1.0,
            (&b, &[0.0; 3]),
            &mut s,
            &mut p,
            c,
        );
        p
    };
    assert_eq!(step([5.0, -1.0, 9.0], &mut c), [1.0, 0.0, 0.0]); // layer 2 cannot jump in
    assert_eq!(step([0.0, 0.1, 9.0], &mut c), [0.0, 1.0, 0.0]);
    assert_eq!(step([9.0, -9.0, -1.0], &mut c), [0.0, 1.0, 0.0]); // no way back
    assert_eq!(step([0.0, 0.0, 0.2], &mut c), [0.0, 0.0, 1.0]);
    assert_eq!(step([0.0, 0.0, -9.0], &mut c), [0.0, 0.0, 1.0]); // the last layer stays
    assert_eq!(c, 2);
}

#[test]
fn normalised_sigmoid_survives_underflow() {
    let b = [-1e4, -2e4];
    let (mut s, mut p) = ([0.0; 2], [0.0; 2]);
    responsibilities(
        ResponsibilityRule::NormalisedSigmoid,
        1.0,
        (&b, &[0.0; 2]),
        &mut s,
        &mut p,
        &mut 0,
    );
    assert!(p.iter().all(|v| v.is_finite()));
    assert!((p[0] + p[1] - 1.0).abs() < 1e-12);
}
