//! A behaviour-cloning baseline for `grp reproduce`: linear least squares from the features
//! (and a constant) to the hip and knee torque.
//!
//! With the N training steps stacked as rows, `X = [x_t^T 1]` (N × 9, the 8 features of
//! [`swingleg_sim::FEATURE_NAMES_ASCII`] in their physical units and a 1) and
//! `Y = [τ_h τ_k]` (N × 2), the weights are the minimum-norm least-squares solution
//! `W = argmin ‖X W − Y‖²` (9 × 2), computed by nalgebra's singular value decomposition of `X`
//! (singular values below `1e-12 · σ_max` treated as zero), never by forming `XᵀX`. The
//! controller commands `τ = W^T [x; 1]` at every step: it has no state, so one swing does not
//! influence the next.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use swingleg_sim::{ControlError, Controller, N_FEATURES, Observation, Swing, Torque};

use crate::jobs::{Demonstrations, JobError};

/// Relative threshold below which a singular value of the design matrix counts as zero.
pub const SVD_RELATIVE_EPS: f64 = 1e-12;

/// Why the baseline could not be fitted.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    /// There is nothing to fit.
    #[error(
        "linear behaviour cloning: the demonstrations have no step; give at least one training swing"
    )]
    Empty,
    /// The solve failed (e.g. non-finite data).
    #[error("linear behaviour cloning: the least-squares solve failed: {0}")]
    Solve(String),
}

/// Linear least-squares behaviour cloning: `τ_h = w_h · [x; 1]`, `τ_k = w_k · [x; 1]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearBc {
    /// Hip weights: one per feature (N·m per feature unit), then the constant (N·m).
    pub hip: Vec<f64>,
    /// Knee weights, as `hip`.
    pub knee: Vec<f64>,
}

impl LinearBc {
    /// Fits the weights on every step of the demonstrations (see the module doc).
    pub fn fit(demos: &Demonstrations) -> Result<Self, BaselineError> {
        let rows: usize = demos.swings.iter().map(Swing::len).sum();
        if rows == 0 {
            return Err(BaselineError::Empty);
        }
        let cols = N_FEATURES + 1;
        let mut x = DMatrix::<f64>::zeros(rows, cols);
        let mut y = DMatrix::<f64>::zeros(rows, 2);
        let mut r = 0;
        for s in &demos.swings {
            for (f, t) in s.features.iter().zip(&s.torques) {
                for (j, v) in f.iter().enumerate() {
                    x[(r, j)] = *v;
                }
                x[(r, N_FEATURES)] = 1.0;
                y[(r, 0)] = t.hip_nm;
                y[(r, 1)] = t.knee_nm;
                r += 1;
            }
        }
        if !x.iter().chain(y.iter()).all(|v| v.is_finite()) {
            return Err(BaselineError::Solve(
                "the data hold a non-finite value".into(),
            ));
        }
        let svd = x.svd(true, true);
        let eps = SVD_RELATIVE_EPS * svd.singular_values.max();
        let w = svd
            .solve(&y, eps)
            .map_err(|e| BaselineError::Solve(e.to_string()))?;
        Ok(LinearBc {
            hip: w.column(0).iter().copied().collect(),
            knee: w.column(1).iter().copied().collect(),
        })
    }

    /// The torque for one step's features.
    pub fn torque(&self, x: &[f64; N_FEATURES]) -> Torque {
        let v = DVector::from_iterator(N_FEATURES + 1, x.iter().copied().chain([1.0]));
        let dot = |w: &[f64]| w.iter().zip(v.iter()).map(|(a, b)| a * b).sum::<f64>();
        Torque {
            hip_nm: dot(&self.hip),
            knee_nm: dot(&self.knee),
        }
    }

    /// The torques along a recorded swing (open loop).
    pub fn torques_along(&self, swing: &Swing) -> Result<Vec<Torque>, JobError> {
        Ok(swing.features.iter().map(|x| self.torque(x)).collect())
    }
}

impl Controller for &LinearBc {
    fn control(&mut self, obs: &Observation<'_>) -> Result<Torque, ControlError> {
        let t = self.torque(&obs.features);
        if t.hip_nm.is_finite() && t.knee_nm.is_finite() {
            Ok(t)
        } else {
            Err(ControlError::diverged("linear BC: non-finite torque"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swingleg_sim::{Scenario, ScenarioConfig};

    #[test]
    fn recovers_an_exactly_linear_law() {
        // Replace the target's torques with a known linear law of the features: the fit must
        // return its weights.
        let sc: Scenario = ScenarioConfig {
            train_swings: 3,
            ..ScenarioConfig::default()
        }
        .validate()
        .unwrap();
        let mut demos = Demonstrations::generate(&sc, &sc.training_set()).unwrap();
        let wh: Vec<f64> = (0..=N_FEATURES).map(|j| 0.5 * j as f64 - 1.0).collect();
        let wk: Vec<f64> = (0..=N_FEATURES).map(|j| (j as f64).sin()).collect();
        let law = LinearBc {
            hip: wh.clone(),
            knee: wk.clone(),
        };
        for s in &mut demos.swings {
            s.torques = s.features.iter().map(|x| law.torque(x)).collect();
        }
        let fit = LinearBc::fit(&demos).unwrap();
        for (a, b) in fit.hip.iter().zip(&wh).chain(fit.knee.iter().zip(&wk)) {
            assert!((a - b).abs() < 1e-6 * (1.0 + b.abs()), "{a} vs {b}");
        }
        // On the real target torques the fit is a least-squares fit: its residual is smaller
        // than that of the law above.
        let real = Demonstrations::generate(&sc, &sc.training_set()).unwrap();
        let bc = LinearBc::fit(&real).unwrap();
        let sse = |m: &LinearBc| -> f64 {
            real.swings
                .iter()
                .flat_map(|s| s.features.iter().zip(&s.torques))
                .map(|(x, t)| {
                    let p = m.torque(x);
                    (p.hip_nm - t.hip_nm).powi(2) + (p.knee_nm - t.knee_nm).powi(2)
                })
                .sum()
        };
        assert!(sse(&bc) < sse(&law));
        assert!(matches!(
            LinearBc::fit(&Demonstrations { swings: vec![] }),
            Err(BaselineError::Empty)
        ));
    }
}
