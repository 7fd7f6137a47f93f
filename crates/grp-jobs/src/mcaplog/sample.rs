//! A synthetic log that exercises every channel, for tests, the `mcap_sample` example and the
//! Python checker. The motion is made up (a two-link leg swinging forward), not simulated.

use std::collections::BTreeMap;
use std::path::Path;

use super::messages::*;
use super::{LogError, LogWriter};

/// Time step of the sample (s).
pub const SAMPLE_DT_S: f64 = 0.01;

/// The made-up pose of the sample leg at time `t_s`: thigh and shank 0.5 m, hip 1 m up.
pub fn sample_pose(t_s: f64) -> LegPose {
    let hip = Point2::new(0.0, 1.0);
    let thigh_angle = -0.4 + 0.9 * t_s; // from the downward vertical, forward positive
    let shank_angle = thigh_angle - 0.8 * (std::f64::consts::PI * t_s).sin();
    let knee = Point2::new(
        hip.x + 0.5 * thigh_angle.sin(),
        hip.y - 0.5 * thigh_angle.cos(),
    );
    let foot = Point2::new(
        knee.x + 0.5 * shank_angle.sin(),
        knee.y - 0.5 * shank_angle.cos(),
    );
    let mid = |a: Point2, b: Point2| Point2::new(0.5 * (a.x + b.x), 0.5 * (a.y + b.y));
    LegPose {
        hip,
        knee,
        foot,
        thigh_mass: mid(hip, knee),
        shank_mass: mid(knee, foot),
        ground_y: 0.0,
    }
}

/// Writes a sample log to `path`: `swings` swings of `steps` steps each, every channel, and
/// `config` and `model` metadata. Even swings end in touchdown, odd ones in timeout; odd
/// swings are disturbed (`/swingleg/disturbance`: a knee push over the second quarter of the
/// steps, and a slightly off observed state).
pub fn write_sample(path: &Path, swings: u32, steps: u32) -> Result<(), LogError> {
    let mut log = LogWriter::create(path)?;
    log.metadata(
        "config",
        BTreeMap::from([(
            "toml".to_owned(),
            "[scenario]\nswings = 2\nseed = 7\n".to_owned(),
        )]),
    )?;
    log.metadata(
        "model",
        BTreeMap::from([("sha256".to_owned(), "0".repeat(64))]),
    )?;
    for k in 0..swings {
        for i in 0..steps {
            let t_s = f64::from(i) * SAMPLE_DT_S;
            let pose = sample_pose(t_s);
            let d = pose.foot;
            let hip_torque = 2.0 * (1.0 - t_s);
            let knee_torque = -1.0 + t_s;
            log.state(&StateMsg {
                swing: k,
                t_s,
                hip_angle_rad: -0.4 + 0.9 * t_s,
                knee_angle_rad: 0.8 * (std::f64::consts::PI * t_s).sin(),
                hip_velocity_rad_s: 0.9,
                knee_velocity_rad_s: 0.8
                    * std::f64::consts::PI
                    * (std::f64::consts::PI * t_s).cos(),
                leg_angle_rad: (d.x - pose.hip.x).atan2(pose.hip.y - d.y),
                leg_length_m: (d.x - pose.hip.x).hypot(d.y - pose.hip.y),
                foot_x_m: d.x,
                foot_y_m: d.y,
                phase: t_s,
                hip_torque_nm: hip_torque,
                knee_torque_nm: knee_torque,
            })?;
            if k % 2 == 1 {
                let pushed = (steps / 4..steps / 2).contains(&i);
                log.disturbance(&DisturbanceMsg {
                    swing: k,
                    t_s,
                    push_hip_nm: 0.0,
                    push_knee_nm: if pushed { 5.0 } else { 0.0 },
                    observed_hip_angle_rad: -0.4 + 0.9 * t_s + 0.01,
                    observed_knee_angle_rad: 0.8 * (std::f64::consts::PI * t_s).sin() - 0.01,
                    observed_hip_velocity_rad_s: 0.9 + 0.05,
                    observed_knee_velocity_rad_s: 0.8
                        * std::f64::consts::PI
                        * (std::f64::consts::PI * t_s).cos()
                        - 0.05,
                })?;
            }
            log.target(&TargetMsg {
                swing: k,
                t_s,
                terms: TargetTerms {
                    phase: if t_s < 0.5 {
                        Phase::Flex
                    } else {
                        Phase::Extend
                    },
                    hip_nm: hip_torque,
                    knee_nm: knee_torque,
                    knee_flex_nm: -1.0,
                    knee_hold_nm: 0.0,
                    knee_stop_nm: 0.0,
                    knee_ext_nm: t_s,
                    hip_pd_nm: 1.5 * (1.0 - t_s),
                    hip_comp_nm: 0.5 * (1.0 - t_s),
                },
            })?;
            log.grp(
                Joint::Hip,
                &GrpMsg {
                    swing: k,
                    t_s,
                    layers: vec![LayerMsg {
                        generator_nm: hip_torque,
                        responsibility: 1.0,
                        reference_responsibility: Some(1.0),
                    }],
                    total_nm: hip_torque,
                    target_nm: Some(hip_torque),
                },
            )?;
            let pis = [0.6 - 0.4 * t_s, 0.3, 0.1 + 0.4 * t_s];
            log.grp(
                Joint::Knee,
                &GrpMsg {
                    swing: k,
                    t_s,
                    layers: pis
                        .iter()
                        .map(|&p| LayerMsg {
                            generator_nm: knee_torque,
                            responsibility: p,
                            reference_responsibility: None,
                        })
                        .collect(),
                    total_nm: knee_torque,
                    target_nm: None,
                },
            )?;
            log.leg(k, t_s, &pose)?;
        }
        let touchdown = k % 2 == 0;
        log.swing(&SwingMsg {
            swing: k,
            alpha_tgt_deg: 20.0,
            hip_velocity_rad_s: 0.9,
            knee_velocity_rad_s: 0.0,
            controller: "target".into(),
            outcome: if touchdown {
                Outcome::Touchdown
            } else {
                Outcome::Timeout
            },
            alpha_end_deg: touchdown.then_some(20.5),
            error_deg: touchdown.then_some(0.5),
            duration_s: f64::from(steps) * SAMPLE_DT_S,
        })?;
    }
    log.finish()
}
