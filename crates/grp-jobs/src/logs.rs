//! Swings as MCAP logs: states, the target controller's terms (as the controller or as the
//! reference), each GRP layer's G^k, π^k and r_RP^k, a disturbed swing's push and observed
//! state, the swing outcomes, and the leg's pose for Foxglove's 3D panel. The file layout is documented in [`crate::mcaplog`].

use std::collections::BTreeMap;
use std::path::Path;

use grp_core::{Grp, LayerValues, reference_responsibility};
use swingleg_sim::{Scenario, Swing, TargetTerms, kinematics};

use crate::config::ValidRun;
use crate::jobs::{Demonstrations, EvalSwing, Evaluation, reference_terms};
use crate::mcaplog::{
    BackgroundLog, DisturbanceMsg, GrpMsg, Joint, LayerMsg, LegPose, LogError, LogWriter, Outcome,
    Point2, StateMsg, SwingClock, SwingEncoder, SwingMsg, TargetMsg,
};
use crate::model_file::ModelPair;
use crate::policy::PolicyStep;
use rayon::prelude::*;

/// One swing to log.
#[derive(Clone, Copy, Debug)]
pub struct SwingLog<'a> {
    /// The simulated swing.
    pub swing: &'a Swing,
    /// Which controller drove it: `target` or `learned:<model hash>`.
    pub controller: &'a str,
    /// The learned models' per-layer values at each step (none for the target controller
    /// unless the models are evaluated along its swing).
    pub policy: Option<&'a [PolicyStep]>,
    /// The models, for γ (the reference responsibilities) when `policy` is given.
    pub models: Option<&'a ModelPair>,
}

/// The models' per-layer values along a recorded swing (open loop: the swing's own features),
/// each model through [`crate::jobs::values_along`].
pub fn policy_along(
    models: &ModelPair,
    swing: &Swing,
) -> Result<Vec<PolicyStep>, grp_core::GrpError> {
    let hip = crate::jobs::values_along(&models.hip, swing)?;
    let knee = crate::jobs::values_along(&models.knee, swing)?;
    Ok(hip
        .into_iter()
        .zip(knee)
        .map(|(hip, knee)| PolicyStep { hip, knee })
        .collect())
}

fn grp_msg(
    swing: u32,
    t_s: f64,
    model: &Grp,
    v: &LayerValues,
    target_nm: f64,
    r: &mut [f64],
) -> GrpMsg {
    let errors: Vec<f64> = v.generator.iter().map(|g| (target_nm - g).abs()).collect();
    reference_responsibility(&errors, model.gamma(), r);
    GrpMsg {
        swing,
        t_s,
        layers: (0..model.layers())
            .map(|k| LayerMsg {
                generator_nm: v.generator[k],
                responsibility: v.responsibility[k],
                reference_responsibility: Some(r[k]),
            })
            .collect(),
        total_nm: v.total,
        target_nm: Some(target_nm),
    }
}

fn target_msg(swing: u32, t_s: f64, t: &TargetTerms) -> TargetMsg {
    TargetMsg {
        swing,
        t_s,
        terms: *t,
    }
}

/// How much of a swing goes into a log (`grp eval --log`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LogMode {
    /// Every step: states, the target controller's terms, each layer's values, the leg's pose
    /// (about 0.3 MB of message data per swing at the default 1 ms step).
    #[default]
    Full,
    /// One `/swingleg/swing` message per swing: initial condition, outcome, landing error.
    Summary,
    /// No log file.
    None,
}

/// Swings encoded per parallel batch by [`write_swings`], and batches queued for its writer
/// thread: at most `2 · ENCODE_BATCH` encoded swings are held at once.
const ENCODE_BATCH: usize = 16;

/// Encodes one swing (index `k`) into `enc`: with [`LogMode::Full`] every step's messages
/// (`/swingleg/disturbance` too when the swing is disturbed, and only then), then (in every
/// mode) its `/swingleg/swing` summary.
pub fn encode_swing(
    enc: &mut SwingEncoder,
    sc: &Scenario,
    k: u32,
    entry: &SwingLog<'_>,
    mode: LogMode,
) -> Result<(), LogError> {
    let swing = entry.swing;
    if mode == LogMode::Full {
        let plant = sc.plant();
        let ground_y = -sc.touchdown_length_m() * swing.initial.alpha_tgt_rad.sin();
        let reference = reference_terms(sc, swing);
        let mut r_hip = vec![0.0; entry.models.map_or(0, |m| m.hip.layers())];
        let mut r_knee = vec![0.0; entry.models.map_or(0, |m| m.knee.layers())];
        // An undisturbed swing's log has no `/swingleg/disturbance` channel at all.
        let disturbed = !swing.disturbance.is_none();
        for i in 0..swing.len() {
            let (t_s, x, tau) = (swing.t_s[i], &swing.states[i], &swing.torques[i]);
            let kin = kinematics(plant, x);
            enc.state(&StateMsg {
                swing: k,
                t_s,
                hip_angle_rad: x.hip_angle_rad,
                knee_angle_rad: x.knee_angle_rad,
                hip_velocity_rad_s: x.hip_velocity_rad_s,
                knee_velocity_rad_s: x.knee_velocity_rad_s,
                leg_angle_rad: kin.leg_angle_rad,
                leg_length_m: kin.leg_length_m,
                foot_x_m: kin.foot_x_m,
                foot_y_m: kin.foot_y_m,
                phase: f64::from(swing.phases[i]),
                hip_torque_nm: tau.hip_nm,
                knee_torque_nm: tau.knee_nm,
            })?;
            if disturbed {
                let push = swing.disturbance.push_at(i);
                // What the controller saw: the noisy state, or the true one without noise.
                let seen = swing.observed.get(i).unwrap_or(x);
                enc.disturbance(&DisturbanceMsg {
                    swing: k,
                    t_s,
                    push_hip_nm: push.hip_nm,
                    push_knee_nm: push.knee_nm,
                    observed_hip_angle_rad: seen.hip_angle_rad,
                    observed_knee_angle_rad: seen.knee_angle_rad,
                    observed_hip_velocity_rad_s: seen.hip_velocity_rad_s,
                    observed_knee_velocity_rad_s: seen.knee_velocity_rad_s,
                })?;
            }
            let terms = &reference[i];
            enc.target(&target_msg(k, t_s, terms))?;
            if let (Some(policy), Some(models)) = (entry.policy, entry.models) {
                let p = &policy[i];
                enc.grp(
                    Joint::Hip,
                    &grp_msg(k, t_s, &models.hip, &p.hip, terms.hip_nm, &mut r_hip),
                )?;
                enc.grp(
                    Joint::Knee,
                    &grp_msg(k, t_s, &models.knee, &p.knee, terms.knee_nm, &mut r_knee),
                )?;
            }
            let mid =
                |a: (f64, f64), b: (f64, f64)| Point2::new((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
            let (hip, knee, foot) = (
                (0.0, 0.0),
                (kin.knee_x_m, kin.knee_y_m),
                (kin.foot_x_m, kin.foot_y_m),
            );
            enc.leg(
                k,
                t_s,
                &LegPose {
                    hip: Point2::new(hip.0, hip.1),
                    knee: Point2::new(knee.0, knee.1),
                    foot: Point2::new(foot.0, foot.1),
                    thigh_mass: mid(hip, knee),
                    shank_mass: mid(knee, foot),
                    ground_y,
                },
            )?;
        }
    }
    let touchdown = swing.outcome == Outcome::Touchdown;
    enc.swing(&SwingMsg {
        swing: k,
        alpha_tgt_deg: swing.initial.alpha_tgt_rad.to_degrees(),
        hip_velocity_rad_s: swing.initial.hip_velocity_rad_s,
        knee_velocity_rad_s: swing.initial.knee_velocity_rad_s,
        controller: entry.controller.to_string(),
        outcome: swing.outcome,
        alpha_end_deg: swing
            .alpha_end_rad
            .filter(|_| touchdown)
            .map(f64::to_degrees),
        error_deg: swing.error_deg().filter(|_| touchdown),
        duration_s: swing.t_end_s,
    })
}

/// Writes swings to an MCAP file (atomically; an existing file is replaced only if `force`),
/// one contiguous time span per swing, with metadata records `(name, entries)`. The swings
/// are encoded in parallel, a batch at a time, and written in order by a [`BackgroundLog`]
/// while the next batch is encoded.
pub fn write_swings(
    path: &Path,
    sc: &Scenario,
    swings: &[SwingLog<'_>],
    metadata: &[(&str, BTreeMap<String, String>)],
    force: bool,
) -> Result<(), LogError> {
    let log = create_log(path, sc, metadata, force)?;
    let clock = log.clock();
    let mut log = BackgroundLog::spawn(log, ENCODE_BATCH)?;
    for (b, batch) in swings.chunks(ENCODE_BATCH).enumerate() {
        let encoded: Vec<Result<SwingEncoder, LogError>> = batch
            .par_iter()
            .enumerate()
            .map(|(i, entry)| {
                let mut enc = SwingEncoder::new(clock);
                let k = (b * ENCODE_BATCH + i) as u32;
                encode_swing(&mut enc, sc, k, entry, LogMode::Full).map(|()| enc)
            })
            .collect();
        for enc in encoded {
            log.write(enc?)?;
        }
    }
    log.finish()
}

fn create_log(
    path: &Path,
    sc: &Scenario,
    metadata: &[(&str, BTreeMap<String, String>)],
    force: bool,
) -> Result<LogWriter, LogError> {
    let mut log = LogWriter::create_with_clock(path, SwingClock::new(sc.t_max_s())?)?;
    log.replace_existing(force);
    for (name, entries) in metadata {
        log.metadata(name, entries.clone())?;
    }
    Ok(log)
}

/// The metadata records of a run's logs: the resolved config and the model hashes.
pub fn run_metadata(
    config_toml: &str,
    models: Option<&ModelPair>,
) -> Vec<(&'static str, BTreeMap<String, String>)> {
    let mut out = vec![(
        "config",
        BTreeMap::from([("toml".to_string(), config_toml.to_string())]),
    )];
    if let Some(m) = models {
        out.push((
            "model",
            BTreeMap::from([
                ("content_hash".to_string(), m.content_hash()),
                ("hip_hash".to_string(), m.hip.content_hash()),
                ("knee_hash".to_string(), m.knee.content_hash()),
                ("hip_layers".to_string(), m.hip.layers().to_string()),
                ("knee_layers".to_string(), m.knee.layers().to_string()),
            ]),
        ));
    }
    out
}

/// `train.mcap`: the demonstration swings with each layer's values as learned at the end of
/// training (evaluated along the demonstrations) and their reference responsibilities.
pub fn write_demonstrations(
    path: &Path,
    run: &ValidRun,
    models: &ModelPair,
    demos: &Demonstrations,
) -> Result<(), LogError> {
    let policies: Vec<Vec<PolicyStep>> = demos
        .swings
        .iter()
        .map(|s| policy_along(models, s))
        .collect::<Result<_, _>>()
        .map_err(|e| LogError::Time {
            channel: "/grp",
            problem: format!("evaluating the trained models along the demonstrations: {e}"),
        })?;
    let entries: Vec<SwingLog<'_>> = demos
        .swings
        .iter()
        .zip(&policies)
        .map(|(swing, p)| SwingLog {
            swing,
            controller: "target",
            policy: Some(p),
            models: Some(models),
        })
        .collect();
    write_swings(
        path,
        &run.scenario,
        &entries,
        &run_metadata(&run.config.to_toml(), Some(models)),
        false,
    )
}

/// `eval.mcap` written while the evaluation runs ([`crate::jobs::evaluate_streaming`]): for
/// each test initial condition, the target controller's swing (even index) then the learned
/// controller's (odd index), with the layers' values in closed loop in [`LogMode::Full`].
/// Its [`EvalEncoder`] encodes swings on any thread; [`EvalLog::write`] takes them in order
/// and hands them to a [`BackgroundLog`], which compresses and writes them on a thread of its
/// own while the next swings are simulated and encoded.
pub struct EvalLog<'a> {
    log: BackgroundLog,
    encoder: EvalEncoder<'a>,
    bytes: u64,
}

/// Encoded pairs an [`EvalLog`] lets wait for its writer thread: one chunk of
/// [`crate::jobs::evaluate_streaming`], so that writing a chunk overlaps with simulating the next.
pub const EVAL_QUEUE: usize = crate::jobs::EVAL_CHUNK;

/// Encodes evaluation swings for an [`EvalLog`] (`Sync`: use it from any thread).
#[derive(Clone, Debug)]
pub struct EvalEncoder<'a> {
    clock: SwingClock,
    sc: &'a Scenario,
    models: &'a ModelPair,
    learned: String,
    mode: LogMode,
}

impl<'a> EvalLog<'a> {
    /// Creates the log (the temporary file; see [`LogWriter`]) with the run's metadata. An
    /// existing file is replaced at [`finish`](Self::finish) only if `force`. With
    /// [`LogMode::None`] write no log at all instead; given here it logs like `Summary`.
    pub fn create(
        path: &Path,
        sc: &'a Scenario,
        models: &'a ModelPair,
        mode: LogMode,
        force: bool,
    ) -> Result<Self, LogError> {
        let config = toml::to_string_pretty(&models.scenario).unwrap_or_default();
        let log = create_log(path, sc, &run_metadata(&config, Some(models)), force)?;
        let encoder = EvalEncoder {
            clock: log.clock(),
            sc,
            models,
            learned: format!("learned:{}", models.content_hash()),
            mode,
        };
        Ok(EvalLog {
            log: BackgroundLog::spawn(log, EVAL_QUEUE)?,
            encoder,
            bytes: 0,
        })
    }

    /// The encoder of this log's swings.
    pub fn encoder(&self) -> EvalEncoder<'a> {
        self.encoder.clone()
    }

    /// Queues an encoded pair for writing (in the order of the swings); blocks while
    /// [`EVAL_QUEUE`] pairs wait. Returns the writer's error if it has stopped.
    pub fn write(&mut self, enc: SwingEncoder) -> Result<(), LogError> {
        self.bytes += enc.bytes() as u64;
        self.log.write(enc)
    }

    /// Message bytes queued so far.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// Writes what is queued, completes the file and moves it into place.
    pub fn finish(self) -> Result<(), LogError> {
        self.log.finish()
    }
}

impl EvalEncoder<'_> {
    /// Encodes evaluation swing `i` (log swings `2i` and `2i + 1`).
    pub fn encode(&self, i: usize, s: &EvalSwing) -> Result<SwingEncoder, LogError> {
        let mut enc = SwingEncoder::new(self.clock);
        let k = u32::try_from(2 * i + 1).map_err(|_| LogError::Invalid {
            channel: "(all)",
            problem: format!("swing {i}: too many swings for one log"),
        })? - 1;
        let target = SwingLog {
            swing: &s.target,
            controller: "target",
            policy: None,
            models: None,
        };
        encode_swing(&mut enc, self.sc, k, &target, self.mode)?;
        let learned = SwingLog {
            swing: &s.learned,
            controller: &self.learned,
            policy: (!s.policy.is_empty()).then_some(s.policy.as_slice()),
            models: Some(self.models),
        };
        encode_swing(&mut enc, self.sc, k + 1, &learned, self.mode)?;
        Ok(enc)
    }
}

/// `eval.mcap`: for each test initial condition, the target controller's swing (even index)
/// then the learned controller's (odd index), with the layers' values in closed loop. An
/// existing file is replaced only if `force`.
pub fn write_evaluation(
    path: &Path,
    sc: &Scenario,
    models: &ModelPair,
    evaluation: &Evaluation,
    force: bool,
) -> Result<(), LogError> {
    let learned = format!("learned:{}", models.content_hash());
    let mut entries = Vec::with_capacity(evaluation.swings.len() * 2);
    for s in &evaluation.swings {
        entries.push(SwingLog {
            swing: &s.target,
            controller: "target",
            policy: None,
            models: None,
        });
        entries.push(SwingLog {
            swing: &s.learned,
            controller: &learned,
            policy: Some(&s.policy),
            models: Some(models),
        });
    }
    let config = toml::to_string_pretty(&models.scenario).unwrap_or_default();
    write_swings(
        path,
        sc,
        &entries,
        &run_metadata(&config, Some(models)),
        force,
    )
}
