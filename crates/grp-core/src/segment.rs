//! Left-to-right segmentation of one sequence (the `segments` reference rule): the labelling
//! `l_0 … l_{T−1}` that minimises
//!
//! `Σ_t cost[t][l_t] + penalty · #{t : l_t ≠ l_{t−1}}`
//!
//! over labellings with `l_0 = 0` and `l_t ∈ {l_{t−1}, l_{t−1} + 1}` (labels only advance, one
//! at a time; a sequence may end before the last label). Exact, by dynamic programming in
//! `O(T m)` time; ties keep the current label (the earliest labelling switches latest).

/// Reusable buffers of [`left_to_right`].
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    /// Best cost of a labelling of `0..=t` ending in label k (one row per t, reused).
    best: Vec<f64>,
    next: Vec<f64>,
    /// `advanced[t m + k]`: the best labelling of `0..=t` ending in k switched at t.
    advanced: Vec<bool>,
}

/// Writes the optimal labels of a sequence of `out.len()` steps into `out`; `cost` holds
/// `cost[t m + k]`, the cost of giving step t label k (finite). `m` ≥ 1 labels, at most 256.
pub fn left_to_right(cost: &[f64], m: usize, penalty: f64, s: &mut Scratch, out: &mut [u8]) {
    let len = out.len();
    debug_assert_eq!(cost.len(), len * m);
    if len == 0 {
        return;
    }
    s.best.clear();
    s.best.resize(m, f64::INFINITY);
    s.next.resize(m, 0.0);
    s.advanced.clear();
    s.advanced.resize(len * m, false);
    s.best[0] = cost[0];
    for t in 1..len {
        for k in 0..m {
            let stay = s.best[k];
            let adv = if k > 0 {
                s.best[k - 1] + penalty
            } else {
                f64::INFINITY
            };
            let (v, a) = if adv < stay {
                (adv, true)
            } else {
                (stay, false)
            };
            s.next[k] = v + cost[t * m + k];
            s.advanced[t * m + k] = a;
        }
        std::mem::swap(&mut s.best, &mut s.next);
    }
    // The best final label (the lowest on ties), then back along the switches.
    let mut k = 0;
    for j in 1..m {
        if s.best[j] < s.best[k] {
            k = j;
        }
    }
    for t in (0..len).rev() {
        out[t] = k as u8;
        if s.advanced[t * m + k] {
            k -= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(cost: &[f64], m: usize, penalty: f64) -> Vec<u8> {
        let mut out = vec![9; cost.len() / m];
        left_to_right(cost, m, penalty, &mut Scratch::default(), &mut out);
        out
    }

    /// Every labelling that starts at 0 and advances by at most one per step, with its cost.
    fn brute_force(cost: &[f64], m: usize, penalty: f64) -> f64 {
        let len = cost.len() / m;
        let mut best = f64::INFINITY;
        for mask in 0u32..(1 << (len - 1)) {
            let mut k = 0;
            let mut c = cost[0];
            let mut ok = true;
            for t in 1..len {
                if mask >> (t - 1) & 1 == 1 {
                    k += 1;
                    c += penalty;
                }
                if k >= m {
                    ok = false;
                    break;
                }
                c += cost[t * m + k];
            }
            if ok {
                best = best.min(c);
            }
        }
        best
    }

    fn cost_of(cost: &[f64], m: usize, penalty: f64, l: &[u8]) -> f64 {
        let mut c = 0.0;
        for (t, &k) in l.iter().enumerate() {
            c += cost[t * m + usize::from(k)];
            if t > 0 && l[t] != l[t - 1] {
                c += penalty;
            }
        }
        c
    }

    #[test]
    fn finds_the_boundaries_of_a_clean_sequence() {
        // Three regimes of 4, 3 and 5 steps: label k costs 0 inside regime k, 1 elsewhere.
        let regime = [0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2];
        let m = 4;
        let cost: Vec<f64> = regime
            .iter()
            .flat_map(|&r| (0..m).map(move |k| if k == r { 0.0 } else { 1.0 }))
            .collect();
        let l = labels(&cost, m, 0.1);
        assert_eq!(l, regime.map(|r| r as u8)); // label 3 is never reached (retired)
        // A penalty above what a regime saves merges it into its neighbour.
        let l = labels(&cost, m, 10.0);
        assert!(l.iter().all(|&k| k == 0), "{l:?}");
    }

    #[test]
    fn is_optimal_against_brute_force() {
        let mut x = 12345u64;
        let mut rnd = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..200 {
            let (len, m) = (1 + trial % 11, 1 + trial % 4);
            let cost: Vec<f64> = (0..len * m).map(|_| rnd()).collect();
            let penalty = rnd() * 0.5;
            let l = labels(&cost, m, penalty);
            assert_eq!(l[0], 0);
            assert!(l.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1));
            let got = cost_of(&cost, m, penalty, &l);
            let want = brute_force(&cost, m, penalty);
            assert!((got - want).abs() < 1e-12, "trial {trial}: {got} vs {want}");
        }
    }
}
