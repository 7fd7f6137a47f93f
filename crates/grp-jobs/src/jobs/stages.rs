//! What [`train_pair_observed`] reports besides the episodes: each learner's stages (merge,
//! split, calibration; [`grp_core::Stage`]) and the closed-loop switch choice, for progress
//! displays. Observing never changes what is computed.

use super::*;

/// A stage of a pair's training besides its episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TrainStage {
    /// A learner's merge, split or calibration.
    Learner(grp_core::Stage),
    /// The switch detectors re-chosen by closed loop ([`choose_switches`]): one unit of work per
    /// candidate (detectors × angles).
    SwitchChoice,
}

impl TrainStage {
    /// `"merge"`, `"split"`, `"calibration"` or `"switch choice"`.
    pub fn name(self) -> &'static str {
        match self {
            TrainStage::Learner(s) => s.name(),
            TrainStage::SwitchChoice => "switch choice",
        }
    }
}

/// One report of a running stage of [`train_pair_observed`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrainEvent {
    /// The joint whose learner runs the stage; `None` for both (segmented together, and the
    /// switch choice).
    pub joint: Option<Joint>,
    /// The stage.
    pub stage: TrainStage,
    /// What happened.
    pub step: grp_core::StageStep,
}

/// Receives [`TrainEvent`]s, from any thread.
pub type TrainStages<'a> = &'a (dyn Fn(TrainEvent) + Sync);

/// The observer that ignores every event.
pub fn no_train_stages(_: TrainEvent) {}
