//! The progress of `grp train`: a bar per stage of the pair's training — the demonstrations,
//! the segmentation rounds, each joint's episodes, the merge, the split, the calibration and the
//! closed-loop switch choice — each ticking while its stage runs ([`Progress`]: bars in a
//! terminal, lines on stderr otherwise).

use std::collections::HashMap;
use std::ops::ControlFlow;
use std::sync::Mutex;

use grp_core::{EpisodeMetrics, ReferenceRule, Stage, StageStep};
use grp_jobs::config::ValidRun;
use grp_jobs::jobs::{Joint, TrainEvent, TrainStage};

use super::interrupt;
use super::progress::{Bar, Progress};

/// A number of N·m in at most 6 characters (two decimals below 100).
pub fn nm(v: f64) -> String {
    if v.abs() < 99.995 {
        format!("{v:.2}")
    } else {
        format!("{v:.0}")
    }
}

/// What the episode bars show of an episode: under the `segments` reference the RMSE of each
/// sample's own segment generator (`rmse_reference`), which is what the generators are trained
/// on; the online output `Σ G^k π^k` (`rmse`) follows switch detectors that are only
/// calibrated after the last episode, so it says little after the last segmentation
/// (`docs/model.md`). Under `per_step`, the online RMSE.
pub fn episode_message(reference: ReferenceRule, m: &EpisodeMetrics) -> String {
    match reference {
        ReferenceRule::Segments => format!("segment RMSE {} N·m", nm(m.rmse_reference)),
        ReferenceRule::PerStep => format!("online RMSE {} N·m", nm(m.rmse)),
    }
}

/// A running stage: its joint (`None`: both) and what it is.
type StageKey = (Option<Joint>, TrainStage);

/// The bars of one training.
pub struct TrainBars<'a> {
    progress: &'a Progress,
    hip: Bar,
    knee: Bar,
    references: [ReferenceRule; 2],
    /// Segmentation rounds and the episodes between them (none under `per_step`).
    segmentation: Option<(Bar, usize)>,
    stages: Mutex<HashMap<StageKey, (Bar, u64)>>,
}

impl<'a> TrainBars<'a> {
    /// The segmentation bar (when the run segments) and one episode bar per joint.
    pub fn new(progress: &'a Progress, run: &ValidRun) -> Self {
        let (h, k) = (run.hip.config(), run.knee.config());
        let rounds = if h.reference == ReferenceRule::Segments {
            h.segment_rounds.min(h.episodes / h.segment_every)
        } else {
            0
        };
        let segmentation = (rounds > 0).then(|| {
            let every = format!("every {} episodes", h.segment_every);
            let bar = progress.bar_with("segmentation", rounds as u64, &every);
            (bar, h.segment_every)
        });
        TrainBars {
            progress,
            hip: progress.bar("hip episodes", h.episodes as u64),
            knee: progress.bar("knee episodes", k.episodes as u64),
            references: [h.reference, k.reference],
            segmentation,
            stages: Mutex::new(HashMap::new()),
        }
    }

    /// After each episode of a joint; stops at the end of the episode on Ctrl-C.
    pub fn episode(&self, joint: Joint, m: &EpisodeMetrics) -> ControlFlow<()> {
        let (bar, reference) = match joint {
            Joint::Hip => (&self.hip, self.references[0]),
            Joint::Knee => (&self.knee, self.references[1]),
        };
        bar.set(m.episode as u64 + 1, episode_message(reference, m));
        if let Some((seg, every)) = &self.segmentation
            && joint == Joint::Hip
        {
            let round = ((m.episode as u64 + 1) / *every as u64).min(seg.length().unwrap_or(0));
            if round > seg.position() {
                seg.set_position(round);
                if Some(round) == seg.length() {
                    seg.finish();
                }
            }
        }
        // Stop at the end of this episode on Ctrl-C (`train_pair` also stops a learner when the
        // other one has failed).
        if interrupt::requested() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    /// A stage's report: its bar (a spinner when its work is not known) starts, ticks and ends.
    pub fn stage(&self, e: TrainEvent) {
        let mut stages = self.stages.lock().unwrap_or_else(|p| p.into_inner());
        let key = (e.joint, e.stage);
        let joint = e.joint.map_or(String::new(), |j| format!("{}: ", j.name()));
        match e.step {
            StageStep::Started { work } => {
                if e.stage == TrainStage::Learner(Stage::Merge)
                    && let Some((seg, _)) = &self.segmentation
                {
                    // The last segmentation came just before the merge.
                    seg.finish();
                }
                let msg = format!("{joint}{}", unit(e.stage, 0));
                let bar = match work {
                    Some(n) => self.progress.bar_with(e.stage.name(), n, &msg),
                    None => self.progress.spinner(e.stage.name(), &msg),
                };
                stages.insert(key, (bar, 0));
            }
            StageStep::Advanced { by } => {
                if let Some((bar, done)) = stages.get_mut(&key) {
                    *done += by;
                    bar.set_message(format!("{joint}{}", unit(e.stage, *done)));
                    bar.inc(by);
                }
            }
            StageStep::Finished { changed } => {
                if let Some((bar, _)) = stages.get(&key) {
                    bar.set_message(format!("{joint}{}", outcome(e.stage, changed)));
                    bar.finish();
                }
                // The episodes paused for the stage: their time estimate starts again.
                self.hip.reset_eta();
                self.knee.reset_eta();
            }
        }
    }

    /// Every bar stays where it stopped (all episodes, or where Ctrl-C or an error stopped it).
    pub fn end(&self) {
        self.hip.abandon();
        self.knee.abandon();
        if let Some((seg, _)) = &self.segmentation {
            seg.abandon();
        }
        for (bar, _) in self
            .stages
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .values()
        {
            bar.abandon();
        }
    }
}

/// What a running stage has done, for its bar.
fn unit(stage: TrainStage, done: u64) -> String {
    match stage {
        TrainStage::Learner(Stage::Merge) => format!("{done} refits"),
        TrainStage::Learner(Stage::Split) => "refits".to_string(),
        TrainStage::Learner(Stage::Calibration) => format!("{done} detectors"),
        TrainStage::SwitchChoice => "candidates".to_string(),
    }
}

/// What a stage changed, for its bar when it ends.
fn outcome(stage: TrainStage, changed: usize) -> String {
    let s = if changed == 1 { "" } else { "s" };
    match stage {
        TrainStage::Learner(Stage::Merge) => format!("retired {changed} layer{s}"),
        TrainStage::Learner(Stage::Split) => format!("made {changed} split{s}"),
        TrainStage::Learner(Stage::Calibration) => format!("changed {changed} detector{s}"),
        TrainStage::SwitchChoice => format!("re-chose {changed} detector{s}"),
    }
}
