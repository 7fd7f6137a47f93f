//! # grp-core: the GRP learner (Generator and Responsibility Predictor, Li & Dai)
//!
//! A GRP model learns a scalar signal `r(x)` of n inputs online, from demonstrations, with m
//! parallel layers. Layer k has a **generator** `G^k(x)` (its own guess of the signal) and a
//! **responsibility predictor** (RP) whose output `π^k(x)` says how much layer k is in charge.
//! The model output is `Σ_k G^k π^k`. The crate knows nothing of legs.
//!
//! ## The multiplicative unit
//! Both the generator and the RP are units of the form
//! `U(x) = Σ_i W_ii x_i Π_{j≠i} exp(W_ij x_j) = Σ_i T_i`, `T_i = W_ii x_i exp(s_i)`,
//! `s_i = Σ_{j≠i} W_ij x_j` with an n×n weight matrix (one `exp` per row). The RP unit's value
//! `b^k` becomes `π^k` by the [`ResponsibilityRule`] (the paper's: `π^k = σ(w b^k)`).
//! Its exact gradient is `∂U/∂W_ii = x_i exp(s_i)`, `∂U/∂W_ij = T_i x_j` (j ≠ i); the paper's
//! printed formulas ([`GradientRule::Paper`]) put `U` where `T_i` belongs.
//!
//! ## Learning (one update per sample)
//! With the target `r` (divided by `target_scale`) and inputs divided by their scales
//! ([`InputNormalisation`]):
//! - `e_G^k = r − G^k`; reference responsibilities `r_RP = softmax_k(−γ |e_G^k|)`
//!   ([`reference_responsibility`], stable);
//! - generator k descends `J_G^k = ½((e_G^k)² + λ Σ W²)` with rate `r_RP^k μ`, i.e.
//!   `W += r_RP^k μ (e_G^k ∂G^k/∂W − λ W)`;
//! - RP k descends the loss of the responsibility rule towards `r_RP^k` with rate `μ_RP`
//!   (for the paper's sigmoid: `J_RP^k = ½((r_RP^k − π^k)² + λ Σ R²)`);
//! - after each episode `γ ← β γ` (optionally capped).
//!
//! All updates of a sample are computed from the same forward pass, into spare buffers, and
//! committed only when every exponent stayed below [`MAX_EXPONENT`] and every value is finite;
//! otherwise training stops with [`GrpError::Overflow`] / [`GrpError::NonFinite`] naming the
//! episode, sample, layer and unit, and the weights are those before the failing sample.
//!
//! Determinism: weights are drawn from `ChaCha8Rng` (layer k on stream k + 1 of the seed, the
//! episode shuffle on stream 0); same seed and data give bit-identical weights.
//!
//! ## Example
//! ```
//! use grp_core::{train, GrpConfig, ResponsibilityRule, Sequence};
//! use std::ops::ControlFlow;
//!
//! // Learn r = 2 x0 − x1 from one short sequence (2 inputs).
//! let inputs: Vec<f64> = (0..200).flat_map(|t| {
//!     let a = (t as f64 * 0.05).sin();
//!     [a.max(0.0), (-a).max(0.0)]
//! }).collect();
//! let targets = inputs.chunks(2).map(|x| 2.0 * x[0] - x[1]).collect();
//! let data = [Sequence { inputs, targets }];
//! let cfg = GrpConfig {
//!     inputs: 2,
//!     target_scale: 1.0,
//!     mu: 0.05,
//!     episodes: 200,
//!     // normalised π: with one layer exactly 1 (the paper's sigmoid would still be learning it)
//!     responsibility: ResponsibilityRule::NormalisedSigmoid,
//!     ..GrpConfig::default()
//! }
//! .validate()?;
//! let out = train(&cfg, &data, 7, &mut |m| {
//!     // progress leaves through the observer; stop early once good enough
//!     if m.rmse < 0.01 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
//! })?;
//! let y = out.model.predict(&[0.5, 0.0])?; // Σ G π
//! assert!((y - 1.0).abs() < 0.05, "{y}");
//! # Ok::<(), grp_core::GrpError>(())
//! ```

mod config;
mod error;
mod file;
mod fit;
pub mod gradcheck;
pub mod json_errors;
mod kernel;
mod merge;
mod model;
pub mod modularity;
mod policy;
pub mod segment;
mod shared;
mod split;
mod stages;
mod switches;
mod train;
mod unit;

pub use config::{
    GradientRule, GrpConfig, InputNormalisation, ReferenceRule, ResponsibilityRule,
    SPLIT_REFIT_EPISODES, ValidConfig,
};
pub use error::GrpError;
pub use file::{FORMAT, FORMAT_VERSION};
pub use fit::{FitReport, fit_report};
pub use merge::{MAX_REFIT_EPISODES, RETIRED_BIAS};
pub use model::{Grp, LayerValues};
pub use policy::{InputMap, InputPart, Policy, Sign, StepError};
pub use shared::{
    LearnerError, SharedTrainer, shared_setting_mismatch, train_shared, train_shared_observed,
};
pub use split::{MIN_SPLIT_SHARE, SPLIT_REFITS, SPLIT_ROUNDS};
pub use stages::{Stage, StageEvent, StageObserver, StageStep, no_stages, train_observed};
pub use train::{EpisodeMetrics, Sequence, TrainOutcome, Trainer, UpdateInfo, fit_max_abs, train};
pub use unit::{MAX_EXPONENT, reference_responsibility};
