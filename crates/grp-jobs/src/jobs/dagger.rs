//! DAgger: a learned pair's own swings, labelled by the target controller run along them.

use super::*;

/// The DAgger swings of a pair: from the initial condition of each demonstration, under the
/// disturbance it was made under (a push for a pushed copy), the pair drives the leg (within the
/// default [`Guard`]) while the target controller runs alongside on what the pair's leg does, its
/// phase machine following that trajectory; the swing is recorded with the target's torques and
/// phases as the labels. The learner is never told the phases: they are recorded for scoring.
pub fn dagger_swings(
    sc: &Scenario,
    pair: &ModelPair,
    demos: &Demonstrations,
) -> Result<Vec<Swing>, JobError> {
    demos
        .swings
        .par_iter()
        .enumerate()
        .map(|(i, d)| {
            let mut ctrl = Labelled {
                learner: LearnedController::new(&pair.hip, &pair.knee),
                target: TargetController::new(sc),
                labels: Vec::new(),
                phases: Vec::new(),
            };
            let mut sw =
                rollout_disturbed(sc, &d.initial, &mut ctrl, &d.disturbance).map_err(|source| {
                    JobError::Sim {
                        stage: format!("DAgger swing {i}"),
                        source: Box::new(source),
                    }
                })?;
            let n = sw.len();
            sw.torques = ctrl.labels;
            sw.torques.truncate(n);
            sw.phases = ctrl.phases;
            sw.phases.truncate(n);
            Ok(sw)
        })
        .collect()
}

/// A learned pair driving the leg with the target controller labelling each step it sees.
struct Labelled {
    learner: LearnedController,
    target: TargetController,
    labels: Vec<Torque>,
    phases: Vec<u8>,
}

impl swingleg_sim::Controller for Labelled {
    fn reset(&mut self, ic: &InitialCondition) {
        self.learner.reset(ic);
        self.target.reset(ic);
        self.labels.clear();
        self.phases.clear();
    }

    fn control(
        &mut self,
        obs: &swingleg_sim::Observation<'_>,
    ) -> Result<Torque, swingleg_sim::ControlError> {
        let label = self.target.control(obs)?;
        let tau = self.learner.control(obs)?;
        self.labels.push(label);
        self.phases.push(self.target.phase());
        Ok(tau)
    }
}
