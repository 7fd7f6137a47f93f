//! The `grp` command-line tool's library: the jobs that join the simulator and the learner
//! (demonstrations, training, evaluation), MCAP logging and figures.
//! The `grp_model` Python wheel reuses this library so that Python and the CLI run the same code.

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
pub mod sweep;
