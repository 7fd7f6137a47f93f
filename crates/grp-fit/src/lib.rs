//! GRP on anyone's demonstrations (`docs/fit.md`): episodes of observations and actions in, a
//! model of J outputs sharing one segmentation out, with the input map a user would otherwise
//! hand-write stored in the model file, and the per-episode report of which layer is in charge.
//!
//! ```
//! use grp_fit::{Demos, Episode, FitConfig, fit};
//! // Two regimes: a = 2x while x < 0.5, then a = -x.
//! let episodes = (0..4)
//!     .map(|e| {
//!         let x: Vec<f64> = (0..40).map(|t| 0.2 + 0.02 * t as f64 + 0.01 * e as f64).collect();
//!         let a = x.iter().map(|&x| if x < 0.5 { 2.0 * x } else { -x }).collect();
//!         Episode { observations: x, actions: a, labels: None }
//!     })
//!     .collect();
//! let demos = Demos::unnamed(1, 1, episodes).unwrap();
//! let cfg = FitConfig { episodes: 50, ..FitConfig::default() };
//! let fitted = fit(&demos, &cfg, 1, &mut |_| std::ops::ControlFlow::Continue(())).unwrap();
//! let mut policy = fitted.model.policy().unwrap();
//! let action = policy.step(&[0.3]).unwrap()[0];
//! assert!(action.is_finite());
//! ```

pub mod config;
pub mod demos;
#[cfg(feature = "files")]
pub mod files;
mod learn;
mod model;

pub use config::{Center, FitConfig};
pub use demos::{DemoError, Demos, Episode};
pub use learn::{
    EpisodeLayers, FitProgress, FitReport, Fitted, Modularity, OutputFit, fit, input_map,
    learner_seed, report,
};
pub use model::{FORMAT, FitModel, VERSION};

/// An error of [`fit`] or of a fit model file.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The demonstrations are malformed.
    #[error("demonstrations: {0}")]
    Demos(#[from] DemoError),
    /// A setting is out of range.
    #[error("fit config: {0}")]
    Config(String),
    /// A learner failed.
    #[error("training{}: {source}", .output.as_ref().map(|o| format!(" the model of {o:?}")).unwrap_or_default())]
    Learn {
        /// The action column whose model failed, `None` for the shared stages.
        output: Option<String>,
        /// The learner's error.
        source: Box<grp_core::GrpError>,
    },
    /// A model (file) is malformed.
    #[error("fit model: {0}")]
    Model(String),
}
