//! The jobs that join the simulator (`swingleg-sim`) and the learner (`grp-core`):
//! demonstrations, training, evaluation, sweeps and the reproduction report, with their run
//! config, model files, MCAP logs and figures.
//!
//! Both the `grp` binary (`grp-cli`) and the `grp_model` Python wheel are thin layers over this
//! library, so that Python and the command line run the same code. It depends on no
//! command-line crate: progress reaches the caller through observer callbacks, and an
//! interruption through a flag the caller sets.

pub mod baseline;
pub mod bench;
pub mod config;
pub mod input;
pub mod jobs;
pub mod logs;
pub mod mcaplog;
pub mod model_file;
pub mod output;
pub mod plot;
pub mod policy;
pub mod recipes;
pub mod reproduce;
pub mod robustness;
pub mod sweep;
