//! What a training reports about its stages between episodes, for progress displays.
//!
//! Under the `segments` reference a training is not only its episodes: after the last
//! segmentation the layers are merged ([`Stage::Merge`]) and split ([`Stage::Split`]), each a
//! set of seeded refits that takes as long as hundreds of episodes, and after the last episode
//! the switch detectors are calibrated ([`Stage::Calibration`]). [`train_observed`] and
//! [`train_shared_observed`] tell a [`StageObserver`] when each stage starts, how far its work
//! is, and what it changed.
//!
//! Observing never changes what is computed: the events are sent after the work they count,
//! from whichever thread did it (so in any order within a stage), and nothing reads anything
//! back.
//!
//! [`train_shared_observed`]: crate::train_shared_observed

use std::ops::ControlFlow;

use crate::{EpisodeMetrics, GrpError, Sequence, TrainOutcome, Trainer, ValidConfig};

/// A stage of a training besides its episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Retiring the layers the segmentation does not need (`merge_tolerance`): each pair of
    /// neighbouring segments refitted as one, round after round.
    Merge,
    /// Splitting segments that hold two laws (`split_tolerance`): each live segment tried as
    /// two halves, [`SPLIT_REFITS`] refits per segment and learner.
    ///
    /// [`SPLIT_REFITS`]: crate::SPLIT_REFITS
    Split,
    /// Calibrating the switch detectors after the last episode (`calibrate_switches`,
    /// latched rule).
    Calibration,
}

impl Stage {
    /// `"merge"`, `"split"` or `"calibration"`.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Merge => "merge",
            Stage::Split => "split",
            Stage::Calibration => "calibration",
        }
    }
}

/// One report of a running stage: which stage, and what happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StageEvent {
    /// The stage.
    pub stage: Stage,
    /// What happened.
    pub step: StageStep,
}

/// What a running stage reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StageStep {
    /// The stage starts. `work`: the units of work it will do when known in advance (the
    /// split's refits), `None` when it depends on what the stage finds (the merge's rounds,
    /// the calibration's restarts).
    Started {
        /// Units of work ahead, when known.
        work: Option<u64>,
    },
    /// `by` more units of work done: refits (merge, split) or detectors calibrated.
    Advanced {
        /// Units done since the last event.
        by: u64,
    },
    /// The stage ended. `changed`: layers retired (merge), splits made (split), or detectors
    /// changed (calibration, its retired one-step layers counted among them).
    Finished {
        /// What it changed.
        changed: usize,
    },
}

/// Receives [`StageEvent`]s, from any thread.
pub type StageObserver<'a> = &'a (dyn Fn(StageEvent) + Sync);

/// The observer that ignores every event.
pub fn no_stages(_: StageEvent) {}

/// [`train`](crate::train) with its merge, split and calibration reported to `stages` (the same model).
pub fn train_observed(
    cfg: &ValidConfig,
    data: &[Sequence],
    seed: u64,
    observer: &mut dyn FnMut(&EpisodeMetrics) -> ControlFlow<()>,
    stages: StageObserver<'_>,
) -> Result<TrainOutcome, GrpError> {
    let mut trainer = Trainer::new(cfg, data, seed)?;
    let mut history = Vec::with_capacity(cfg.episodes);
    let mut stopped_early = false;
    for _ in 0..cfg.episodes {
        let m = trainer.run_episode_observed(stages)?;
        let flow = observer(&m);
        history.push(m);
        if flow.is_break() {
            stopped_early = history.len() < cfg.episodes;
            break;
        }
    }
    if cfg.calibrate_switches {
        trainer.calibrate_switches_with(stages)?;
    }
    Ok(TrainOutcome {
        model: trainer.into_model(),
        history,
        stopped_early,
    })
}

/// An observer bound to one stage, as the stages' code uses it.
#[derive(Clone, Copy)]
pub(crate) struct Ticker<'a> {
    stage: Stage,
    observer: StageObserver<'a>,
}

impl<'a> Ticker<'a> {
    /// Sends [`StageEvent::Started`] and returns the ticker of the stage.
    pub(crate) fn start(observer: StageObserver<'a>, stage: Stage, work: Option<u64>) -> Self {
        observer(StageEvent {
            stage,
            step: StageStep::Started { work },
        });
        Ticker { stage, observer }
    }

    /// `by` units of work done (nothing is sent for 0).
    pub(crate) fn tick(&self, by: u64) {
        if by > 0 {
            (self.observer)(StageEvent {
                stage: self.stage,
                step: StageStep::Advanced { by },
            });
        }
    }

    /// Sends [`StageEvent::Finished`].
    pub(crate) fn finish(&self, changed: usize) {
        (self.observer)(StageEvent {
            stage: self.stage,
            step: StageStep::Finished { changed },
        });
    }
}
