//! The plan of a reproduction: which configurations to train on which swings, and training them.

use super::*;

/// One configuration to train.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// `hip-1`, `knee-3`, …
    pub name: String,
    /// The joint it learns.
    pub joint: Joint,
    /// The learner configuration (the run's for this joint with `layers` changed), validated.
    pub config: ValidConfig,
    /// The learner seed.
    pub seed: u64,
}

/// The name of a configuration, e.g. `knee-3`.
pub fn experiment_name(joint: Joint, layers: usize) -> String {
    format!("{}-{layers}", joint.name())
}

/// Everything a reproduction depends on, validated.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The run configuration.
    pub run: ValidRun,
    /// The configurations, in [`EXPERIMENTS`] order.
    pub experiments: Vec<Experiment>,
    /// Number of extra closed-loop test swings (0 = none).
    pub extra_test_swings: usize,
    /// Seed of the extra test swings.
    pub extra_test_seed: u64,
    /// The recipes compared side by side ([`crate::recipes`]).
    pub recipes: Vec<crate::recipes::Recipe>,
}

impl Plan {
    /// Validates the run configuration and derives the six learner configurations.
    pub fn new(
        config: RunConfig,
        extra_test_swings: usize,
        extra_test_seed: u64,
    ) -> Result<Plan, ReproduceError> {
        let run = config.validate()?;
        let sc = &run.config.scenario;
        if extra_test_swings > 0
            && (extra_test_seed == sc.test_seed
                || extra_test_seed == sc.train_seed
                || (sc.validation_swings > 0 && extra_test_seed == sc.validation_seed))
        {
            return Err(ReproduceError::Options(format!(
                "--extra-test-seed {extra_test_seed} is the scenario's training, validation or \
                 test seed; choose another one so that the extra swings are new"
            )));
        }
        let experiments = EXPERIMENTS
            .iter()
            .map(|&(joint, layers)| {
                let base = match joint {
                    Joint::Hip => &run.config.hip,
                    Joint::Knee => &run.config.knee,
                };
                let cfg = GrpConfig {
                    layers,
                    ..base.clone()
                };
                let name = experiment_name(joint, layers);
                let config = cfg.validate().map_err(|source| ReproduceError::Learner {
                    name: name.clone(),
                    source: Box::new(source),
                })?;
                Ok(Experiment {
                    name,
                    joint,
                    config,
                    seed: learner_seed(run.config.seed, joint),
                })
            })
            .collect::<Result<Vec<_>, ReproduceError>>()?;
        let recipes = crate::recipes::recipes(&run.config)?;
        Ok(Plan {
            run,
            experiments,
            extra_test_swings,
            extra_test_seed,
            recipes,
        })
    }

    /// Every learner to train: the six configurations, then each recipe's hip and knee.
    pub fn learners(&self) -> Vec<&Experiment> {
        self.experiments
            .iter()
            .chain(self.recipes.iter().flat_map(|r| &r.learners))
            .collect()
    }

    /// The index of a configuration in [`Plan::experiments`].
    pub fn index(&self, joint: Joint, layers: usize) -> Option<usize> {
        self.experiments
            .iter()
            .position(|e| e.joint == joint && e.config.config().layers == layers)
    }
}

/// Trains every learner of the plan ([`Plan::learners`]) in parallel (longest first, one
/// sequential learner per task) and returns the outcomes in that order. `observer(i, metrics)`
/// is called after each episode of learner `i`, and may stop it. Each outcome comes with the wall time
/// its training took, in seconds (for the summary; never part of the results).
pub fn train_all(
    plan: &Plan,
    demos: &Demonstrations,
    observer: &(dyn Fn(usize, &EpisodeMetrics) -> ControlFlow<()> + Sync),
) -> Vec<(Result<grp_core::TrainOutcome, JobError>, f64)> {
    let learners = plan.learners();
    let n = learners.len();
    // Tasks: one learner, or a recipe's hip and knee segmented together.
    let mut tasks: Vec<Vec<usize>> = (0..plan.experiments.len()).map(|i| vec![i]).collect();
    for (r, recipe) in plan.recipes.iter().enumerate() {
        let (hip, knee) = (
            plan.experiments.len() + 2 * r,
            plan.experiments.len() + 2 * r + 1,
        );
        if recipe.together {
            tasks.push(vec![hip, knee]);
        } else {
            tasks.extend([vec![hip], vec![knee]]);
        }
    }
    // Cost per sample grows with the layer count; a stable sort keeps ties in plan order.
    tasks.sort_by_key(|t| {
        std::cmp::Reverse(
            t.iter()
                .map(|&i| learners[i].config.config().layers)
                .sum::<usize>(),
        )
    });
    let next = AtomicUsize::new(0);
    type Slot = Mutex<Option<(Result<grp_core::TrainOutcome, JobError>, f64)>>;
    let slots: Vec<Slot> = (0..n).map(|_| Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().clamp(1, tasks.len().max(1));
    let put = |i: usize, r, secs| {
        *slots[i].lock().expect("no panic while holding the lock") = Some((r, secs));
    };
    rayon::scope(|s| {
        for _ in 0..workers {
            s.spawn(|_| {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(task) = tasks.get(k) else { break };
                    let started = std::time::Instant::now();
                    if let [a, b] = task[..] {
                        let (ea, eb) = (learners[a], learners[b]);
                        let pair = [
                            (&ea.config, ea.joint, ea.seed),
                            (&eb.config, eb.joint, eb.seed),
                        ];
                        let r = crate::jobs::train_together(pair, demos, &|joint, m| {
                            observer(if joint == ea.joint { a } else { b }, m)
                        });
                        let secs = started.elapsed().as_secs_f64();
                        match r {
                            Ok([ra, rb]) => {
                                put(a, Ok(ra), secs);
                                put(b, Ok(rb), secs);
                            }
                            Err(e) => {
                                // The partner's slot says why it has no model.
                                let partner = JobError::Learn {
                                    joint: eb.joint.name(),
                                    source: Box::new(grp_core::GrpError::InvalidData {
                                        sequence: None,
                                        reason: format!("trained together with {}: {e}", ea.name),
                                    }),
                                };
                                put(a, Err(e), secs);
                                put(b, Err(partner), secs);
                            }
                        }
                    } else {
                        let e = learners[task[0]];
                        let r = train_joint(&e.config, demos, e.joint, e.seed, &|_, m| {
                            observer(task[0], m)
                        });
                        put(task[0], r, started.elapsed().as_secs_f64());
                    }
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .expect("no panic while holding the lock")
                .expect("every configuration was trained")
        })
        .collect()
}
