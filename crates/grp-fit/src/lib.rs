//! GRP on anyone's demonstrations (`docs/fit.md`): episodes of observations and actions in, a
//! model of J outputs sharing one segmentation out, with the input map a user would otherwise
//! hand-write stored in the model file, and the per-episode report of which layer is in charge.

pub mod demos;
#[cfg(feature = "files")]
pub mod files;

pub use demos::{DemoError, Demos, Episode};
