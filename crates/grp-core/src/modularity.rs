//! How well a model's modules agree with a known segmentation: pure functions over label
//! sequences (e.g. the arg-max layer of a GRP model at each step against the phase of the
//! controller it imitates).
//!
//! Labels are `usize` in `0..n`. For two labelings `a` (rows, `0..r`) and `b` (columns,
//! `0..c`) of the same N steps, the **contingency table** holds `n_ij` = steps with `a = i`
//! and `b = j`, with row sums `a_i`, column sums `b_j`. From it:
//!
//! - **normalised mutual information**, with the arithmetic-mean normalisation (scikit-learn's
//!   `normalized_mutual_info_score` default):
//!   `NMI = I(a; b) / ((H(a) + H(b)) / 2)`, `I = Σ_ij (n_ij/N) ln(N n_ij / (a_i b_j))`,
//!   `H(a) = −Σ_i (a_i/N) ln(a_i/N)`; 1 when both labelings have a single (the same) class,
//!   0 when `I = 0`. It is 1 when one labeling is a relabelling of the other and near 0 when
//!   they are independent; it does not depend on how the labels are numbered.
//! - **adjusted Rand index** (scikit-learn's `adjusted_rand_score`), from the pair-confusion
//!   counts over ordered pairs of distinct steps: `tp = Σ n_ij² − N`,
//!   `fp = Σ_j b_j² − Σ n_ij²`, `fn = Σ_i a_i² − Σ n_ij²`, `tn = N² − tp − fp − fn − N`,
//!   `ARI = 2 (tp tn − fn fp) / ((tp + fn)(fn + tn) + (tp + fp)(fp + tn))`, and 1 when
//!   `fn = fp = 0`. 1 for identical partitions, 0 in expectation for random ones (it can be
//!   negative).
//!
//! Along one sequence: **switches** (steps whose label differs from the previous step's) and
//! **active labels** (labels that hold for at least a given number of steps, contiguous or
//! not).
//!
//! Reference partitions that know nothing of the controller, to tell what a "good" score is:
//! [`equal_time_bins`] (k equal bins of a sequence's steps) and [`kmeans`] (Lloyd's
//! algorithm with k-means++ seeding on [`standardise`]d features, seeded, sequential and
//! deterministic).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Why a modularity measure could not be computed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ModularityError {
    /// The two labelings have different lengths.
    #[error(
        "the two labelings have {a} and {b} steps; pass one label of each per step of the same sequence"
    )]
    LengthMismatch {
        /// Steps of the first labeling.
        a: usize,
        /// Steps of the second labeling.
        b: usize,
    },
    /// A label is not below the number of labels given.
    #[error(
        "{which} labeling: label {label} at step {step} is not below the number of labels {n}; \
         give labels in 0..{n} or a larger number of labels"
    )]
    LabelOutOfRange {
        /// `first` or `second`.
        which: &'static str,
        /// The label.
        label: usize,
        /// Its step.
        step: usize,
        /// The number of labels.
        n: usize,
    },
    /// k-means was asked for an impossible clustering.
    #[error("k-means: {0}")]
    KMeans(String),
}

/// The contingency table `n[i][j]` = steps with `a = i` and `b = j`, for labels `a` in
/// `0..rows` and `b` in `0..cols` (rows and columns may be empty).
pub fn contingency(
    a: &[usize],
    b: &[usize],
    rows: usize,
    cols: usize,
) -> Result<Vec<Vec<usize>>, ModularityError> {
    if a.len() != b.len() {
        return Err(ModularityError::LengthMismatch {
            a: a.len(),
            b: b.len(),
        });
    }
    let mut n = vec![vec![0usize; cols]; rows];
    for (step, (&i, &j)) in a.iter().zip(b).enumerate() {
        if i >= rows {
            return Err(ModularityError::LabelOutOfRange {
                which: "first",
                label: i,
                step,
                n: rows,
            });
        }
        if j >= cols {
            return Err(ModularityError::LabelOutOfRange {
                which: "second",
                label: j,
                step,
                n: cols,
            });
        }
        n[i][j] += 1;
    }
    Ok(n)
}

fn row_sums(n: &[Vec<usize>]) -> Vec<usize> {
    n.iter().map(|r| r.iter().sum()).collect()
}

fn col_sums(n: &[Vec<usize>]) -> Vec<usize> {
    let cols = n.first().map_or(0, Vec::len);
    (0..cols).map(|j| n.iter().map(|r| r[j]).sum()).collect()
}

/// Entropy (nats) of the distribution given by counts.
fn entropy(counts: &[usize]) -> f64 {
    let total: usize = counts.iter().sum();
    if total == 0 {
        return 0.0;
    }
    let t = total as f64;
    -counts
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| (c as f64 / t) * ((c as f64).ln() - t.ln()))
        .sum::<f64>()
}

/// Mutual information I(a; b) in nats of a contingency table (scikit-learn's
/// `mutual_info_score`: terms below machine epsilon are dropped, the sum is clipped at 0).
pub fn mutual_information(n: &[Vec<usize>]) -> f64 {
    let (a, b) = (row_sums(n), col_sums(n));
    let total: usize = a.iter().sum();
    if total == 0 {
        return 0.0;
    }
    let t = total as f64;
    let mut mi = 0.0;
    for (i, row) in n.iter().enumerate() {
        for (j, &nij) in row.iter().enumerate() {
            if nij == 0 {
                continue;
            }
            let p = nij as f64 / t;
            let term = p * ((nij as f64).ln() - t.ln())
                + p * (-((a[i] as f64) * (b[j] as f64)).ln() + t.ln() + t.ln());
            if term.abs() >= f64::EPSILON {
                mi += term;
            }
        }
    }
    mi.max(0.0)
}

/// Normalised mutual information of a contingency table, arithmetic-mean normalisation (see
/// the module doc). An empty table gives 1, as scikit-learn does for two empty labelings.
pub fn nmi(n: &[Vec<usize>]) -> f64 {
    let (a, b) = (row_sums(n), col_sums(n));
    let classes = a.iter().filter(|&&c| c > 0).count();
    let clusters = b.iter().filter(|&&c| c > 0).count();
    if (classes == 1 && clusters == 1) || (classes == 0 && clusters == 0) {
        return 1.0;
    }
    let mi = mutual_information(n);
    if mi == 0.0 {
        return 0.0;
    }
    let norm = ((entropy(&a) + entropy(&b)) / 2.0).max(f64::EPSILON);
    mi / norm
}

/// Adjusted Rand index of a contingency table (see the module doc). Exact integer pair
/// counts, converted to `f64` at the end.
pub fn ari(n: &[Vec<usize>]) -> f64 {
    let (a, b) = (row_sums(n), col_sums(n));
    let total: i128 = a.iter().map(|&x| x as i128).sum();
    let sq = |v: &mut dyn Iterator<Item = usize>| v.map(|x| (x as i128) * (x as i128)).sum();
    let sum_sq: i128 = sq(&mut n.iter().flatten().copied());
    let tp = sum_sq - total;
    let fp = sq(&mut b.iter().copied()) - sum_sq;
    let fn_ = sq(&mut a.iter().copied()) - sum_sq;
    let tn = total * total - fp - fn_ - sum_sq;
    if fn_ == 0 && fp == 0 {
        return 1.0;
    }
    let num = 2.0 * ((tp as f64) * (tn as f64) - (fn_ as f64) * (fp as f64));
    let den = ((tp + fn_) as f64) * ((fn_ + tn) as f64) + ((tp + fp) as f64) * ((fp + tn) as f64);
    num / den
}

/// Steps whose label differs from the previous step's.
pub fn switches(labels: &[usize]) -> usize {
    labels.windows(2).filter(|w| w[0] != w[1]).count()
}

/// Steps each label `0..n` holds (labels ≥ n are not counted).
pub fn label_steps(labels: &[usize], n: usize) -> Vec<usize> {
    let mut steps = vec![0; n];
    for &k in labels {
        if let Some(s) = steps.get_mut(k) {
            *s += 1;
        }
    }
    steps
}

/// The labels in `0..n` (ascending) that hold for at least `min_steps` steps of the sequence,
/// contiguous or not.
pub fn active_labels(labels: &[usize], n: usize, min_steps: usize) -> Vec<usize> {
    label_steps(labels, n)
        .iter()
        .enumerate()
        .filter(|&(_, &s)| s >= min_steps)
        .map(|(k, _)| k)
        .collect()
}

/// `bins` equal time bins of a sequence of `len` steps: step t gets label ⌊bins · t / len⌋.
pub fn equal_time_bins(len: usize, bins: usize) -> Vec<usize> {
    (0..len).map(|t| bins * t / len.max(1)).collect()
}

/// Standardises `rows × dim` row-major data in place: each column to mean 0 and (population)
/// standard deviation 1; a constant column is only centred.
pub fn standardise(data: &mut [f64], dim: usize) {
    if dim == 0 || data.is_empty() {
        return;
    }
    let rows = data.len() / dim;
    for j in 0..dim {
        let mean = (0..rows).map(|i| data[i * dim + j]).sum::<f64>() / rows as f64;
        let var = (0..rows)
            .map(|i| (data[i * dim + j] - mean).powi(2))
            .sum::<f64>()
            / rows as f64;
        let sd = if var > 0.0 { var.sqrt() } else { 1.0 };
        for i in 0..rows {
            data[i * dim + j] = (data[i * dim + j] - mean) / sd;
        }
    }
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

/// One k-means run from a k-means++ seeding: (labels, inertia).
fn kmeans_once(data: &[f64], dim: usize, k: usize, rng: &mut ChaCha8Rng) -> (Vec<usize>, f64) {
    let rows = data.len() / dim;
    let row = |i: usize| &data[i * dim..(i + 1) * dim];
    // k-means++: the first centre uniformly, each next one with probability ∝ D².
    let mut centres: Vec<f64> = Vec::with_capacity(k * dim);
    centres.extend_from_slice(row(rng.random_range(0..rows)));
    let mut d2: Vec<f64> = (0..rows).map(|i| dist2(row(i), &centres[..dim])).collect();
    while centres.len() < k * dim {
        let total: f64 = d2.iter().sum();
        let pick = if total > 0.0 {
            let u = rng.random::<f64>() * total;
            let mut acc = 0.0;
            let mut pick = rows - 1;
            for (i, &d) in d2.iter().enumerate() {
                acc += d;
                if acc > u {
                    pick = i;
                    break;
                }
            }
            pick
        } else {
            rng.random_range(0..rows)
        };
        let c = centres.len() / dim;
        centres.extend_from_slice(row(pick));
        for (i, d) in d2.iter_mut().enumerate() {
            *d = d.min(dist2(row(i), &centres[c * dim..(c + 1) * dim]));
        }
    }
    let mut labels = vec![usize::MAX; rows];
    let mut inertia = f64::INFINITY;
    for _ in 0..300 {
        // Assignment (ties to the lower centre).
        let mut changed = false;
        inertia = 0.0;
        for (i, l) in labels.iter_mut().enumerate() {
            let (mut best, mut bd) = (0, f64::INFINITY);
            for c in 0..k {
                let d = dist2(row(i), &centres[c * dim..(c + 1) * dim]);
                if d < bd {
                    (best, bd) = (c, d);
                }
            }
            changed |= *l != best;
            *l = best;
            inertia += bd;
        }
        if !changed {
            break;
        }
        // Update; an empty cluster takes the point farthest from its centre.
        let mut sums = vec![0.0; k * dim];
        let mut counts = vec![0usize; k];
        for (i, &l) in labels.iter().enumerate() {
            counts[l] += 1;
            for (s, x) in sums[l * dim..(l + 1) * dim].iter_mut().zip(row(i)) {
                *s += x;
            }
        }
        for c in 0..k {
            if counts[c] == 0 {
                let far = (0..rows)
                    .max_by(|&i, &j| {
                        let di = dist2(row(i), &centres[labels[i] * dim..(labels[i] + 1) * dim]);
                        let dj = dist2(row(j), &centres[labels[j] * dim..(labels[j] + 1) * dim]);
                        di.total_cmp(&dj).then(j.cmp(&i))
                    })
                    .unwrap_or(0);
                centres[c * dim..(c + 1) * dim].copy_from_slice(row(far));
            } else {
                for (dst, s) in centres[c * dim..(c + 1) * dim]
                    .iter_mut()
                    .zip(&sums[c * dim..(c + 1) * dim])
                {
                    *dst = s / counts[c] as f64;
                }
            }
        }
    }
    (labels, inertia)
}

/// k-means clustering of `rows × dim` row-major `data` into `k` clusters: `restarts` runs of
/// Lloyd's algorithm (at most 300 iterations each) from k-means++ seedings drawn from
/// `ChaCha8Rng::seed_from_u64(seed)`, keeping the run of least inertia (the first on ties).
/// Sequential: the labels depend only on the data, `k`, `restarts` and `seed`.
pub fn kmeans(
    data: &[f64],
    dim: usize,
    k: usize,
    restarts: usize,
    seed: u64,
) -> Result<Vec<usize>, ModularityError> {
    if dim == 0 || !data.len().is_multiple_of(dim) {
        return Err(ModularityError::KMeans(format!(
            "{} values do not make rows of {dim} features",
            data.len()
        )));
    }
    let rows = data.len() / dim;
    if k == 0 || k > rows {
        return Err(ModularityError::KMeans(format!(
            "k = {k} clusters of {rows} points: k must be in 1..={rows}"
        )));
    }
    if restarts == 0 {
        return Err(ModularityError::KMeans(
            "restarts must be at least 1".into(),
        ));
    }
    if !data.iter().all(|x| x.is_finite()) {
        return Err(ModularityError::KMeans(
            "the data hold a non-finite value".into(),
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(Vec<usize>, f64)> = None;
    for _ in 0..restarts {
        let (labels, inertia) = kmeans_once(data, dim, k, &mut rng);
        if best.as_ref().is_none_or(|(_, b)| inertia < *b) {
            best = Some((labels, inertia));
        }
    }
    Ok(best.map(|(l, _)| l).unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// A hand-computed case. a = [0,0,0,1,1,1], b = [0,0,1,1,2,2]:
    /// n = [[2,1,0],[0,1,2]], a_i = (3,3), b_j = (2,2,2), N = 6.
    /// I = 2·(2/6) ln(6·2/(3·2)) + 2·(1/6) ln(6·1/(3·2)) = (2/3) ln 2;
    /// H(a) = ln 2, H(b) = ln 3; NMI = (2/3) ln 2 / ((ln 2 + ln 3)/2) = (4/3) ln 2 / ln 6.
    /// Pairs: Σ n_ij² = 10, tp = 4, fp = 12 − 10 = 2, fn = 18 − 10 = 8, tn = 36 − 2 − 8 − 10 = 16;
    /// ARI = 2 (4·16 − 8·2) / ((4 + 8)(8 + 16) + (4 + 2)(2 + 16)) = 96 / 396 = 8/33.
    #[test]
    fn hand_computed_contingency_table() {
        let a = [0, 0, 0, 1, 1, 1];
        let b = [0, 0, 1, 1, 2, 2];
        let n = contingency(&a, &b, 2, 3).unwrap();
        assert_eq!(n, vec![vec![2, 1, 0], vec![0, 1, 2]]);
        assert!(close(mutual_information(&n), (2.0 / 3.0) * 2f64.ln()));
        assert!(close(nmi(&n), (4.0 / 3.0) * 2f64.ln() / 6f64.ln()));
        assert!(close(ari(&n), 8.0 / 33.0));
        // Empty rows and columns change nothing.
        let padded = contingency(&a, &b, 4, 5).unwrap();
        assert!(close(nmi(&padded), nmi(&n)));
        assert!(close(ari(&padded), ari(&n)));
        // Symmetric in the two labelings.
        let t = contingency(&b, &a, 3, 2).unwrap();
        assert!(close(nmi(&t), nmi(&n)) && close(ari(&t), ari(&n)));
    }

    /// Values from scikit-learn 1.9.1 (`normalized_mutual_info_score(a, b)` and
    /// `adjusted_rand_score(a, b)`, default arguments), computed in a scratch virtual
    /// environment outside the repository and pasted here with 17 significant digits.
    #[test]
    fn agrees_with_scikit_learn() {
        let a = [0, 0, 1, 1, 1, 2, 2, 2, 2, 3, 3, 0, 1, 2, 3, 3, 3, 1];
        let b = [1, 1, 1, 0, 0, 2, 2, 2, 1, 3, 3, 3, 0, 2, 2, 3, 1, 0];
        let n = contingency(&a, &b, 4, 4).unwrap();
        assert!((nmi(&n) - SKLEARN_NMI).abs() < 1e-12, "{}", nmi(&n));
        assert!((ari(&n) - SKLEARN_ARI).abs() < 1e-12, "{}", ari(&n));
        // A negative ARI.
        let c = [0, 1, 2, 0, 1, 2, 0, 1];
        let d = [0, 0, 0, 1, 1, 1, 2, 2];
        let n = contingency(&c, &d, 3, 3).unwrap();
        assert!((ari(&n) - SKLEARN_ARI_NEG).abs() < 1e-12, "{}", ari(&n));
        assert!((nmi(&n) - SKLEARN_NMI_NEG).abs() < 1e-12, "{}", nmi(&n));
    }

    // scikit-learn 1.9.1 (Python 3, numpy), e.g.
    // `normalized_mutual_info_score([0, 0, 1, ...], [1, 1, 1, ...])` with the sequences above.
    const SKLEARN_NMI: f64 = 0.5331461319263204;
    const SKLEARN_ARI: f64 = 0.35541937954806585;
    const SKLEARN_NMI_NEG: f64 = 0.0784973842893764;
    const SKLEARN_ARI_NEG: f64 = -0.3333333333333333;

    #[test]
    fn special_cases_follow_scikit_learn() {
        // Identical up to relabelling.
        let n = contingency(&[0, 0, 1, 2], &[2, 2, 0, 1], 3, 3).unwrap();
        assert!(close(nmi(&n), 1.0) && close(ari(&n), 1.0));
        // Both a single class.
        let n = contingency(&[0, 0, 0], &[1, 1, 1], 1, 2).unwrap();
        assert_eq!((nmi(&n), ari(&n)), (1.0, 1.0));
        // One class against many: no information.
        let n = contingency(&[0, 0, 0, 0], &[0, 1, 2, 3], 1, 4).unwrap();
        assert_eq!(nmi(&n), 0.0);
        assert!(close(ari(&n), 0.0));
        assert_eq!(nmi(&[]), 1.0);
    }

    #[test]
    fn bad_labelings_are_refused_with_the_fix() {
        let e = contingency(&[0, 1], &[0], 2, 2).unwrap_err();
        assert_eq!(e, ModularityError::LengthMismatch { a: 2, b: 1 });
        let e = contingency(&[0, 5], &[0, 0], 2, 2).unwrap_err();
        assert!(e.to_string().contains("label 5 at step 1"), "{e}");
        let e = contingency(&[0, 1], &[0, 2], 2, 2).unwrap_err();
        assert!(e.to_string().contains("second labeling"), "{e}");
    }

    #[test]
    fn switches_and_active_labels() {
        let l = [0, 0, 1, 1, 1, 0, 2, 2, 2, 2];
        assert_eq!(switches(&l), 3);
        assert_eq!(switches(&[]), 0);
        assert_eq!(switches(&[4]), 0);
        assert_eq!(label_steps(&l, 4), vec![3, 3, 4, 0]);
        assert_eq!(active_labels(&l, 4, 3), vec![0, 1, 2]);
        assert_eq!(active_labels(&l, 4, 4), vec![2]);
        assert_eq!(active_labels(&l, 4, 5), Vec::<usize>::new());
    }

    #[test]
    fn equal_bins_split_a_sequence_evenly() {
        assert_eq!(equal_time_bins(8, 4), vec![0, 0, 1, 1, 2, 2, 3, 3]);
        assert_eq!(equal_time_bins(5, 4), vec![0, 0, 1, 2, 3]);
        assert!(equal_time_bins(0, 4).is_empty());
    }

    #[test]
    fn kmeans_finds_separated_blobs_and_is_seeded() {
        // Four blobs of 25 points in 3-D, far apart, with a deterministic jitter.
        let mut data = Vec::new();
        let mut truth = Vec::new();
        for c in 0..4 {
            for i in 0..25 {
                let j = (i as f64 * 0.37).sin() * 0.1;
                data.extend([
                    c as f64 * 10.0 + j,
                    (c % 2) as f64 * 5.0 - j,
                    (c / 2) as f64 * 8.0 + j,
                ]);
                truth.push(c);
            }
        }
        standardise(&mut data, 3);
        let labels = kmeans(&data, 3, 4, 5, 7).unwrap();
        let n = contingency(&truth, &labels, 4, 4).unwrap();
        assert!(close(ari(&n), 1.0), "{n:?}");
        assert_eq!(labels, kmeans(&data, 3, 4, 5, 7).unwrap());
        assert!(kmeans(&data, 3, 0, 1, 7).is_err());
        assert!(kmeans(&data, 3, 101, 1, 7).is_err());
        assert!(kmeans(&data[..4], 3, 1, 1, 7).is_err());
    }

    #[test]
    fn standardised_columns_have_unit_spread() {
        let mut d = vec![1.0, 5.0, 3.0, 5.0, 5.0, 5.0];
        standardise(&mut d, 2);
        assert!(close(d[0], -1.224744871391589) && close(d[2], 0.0));
        assert_eq!([d[1], d[3], d[5]], [0.0; 3]);
    }
}
