//! `/swingleg/disturbance` as [`crate::logs`] writes it from simulated swings: one message per
//! step of a disturbed swing, the push exactly over its steps, the observed state the
//! controller saw; no such channel at all for undisturbed swings; and `inspect` reads the
//! messages into [`DisturbanceMsg`].

use swingleg_sim::{
    Noise, Push, Scenario, Swing, SwingDisturbance, TargetController, Torque, rollout_disturbed,
};

use super::*;
use crate::logs::{SwingLog, write_swings};

/// A push well inside a default swing (hundreds of 1 ms steps).
const PUSH: Push = Push {
    start_step: 40,
    steps: 25,
    torque: Torque {
        hip_nm: 3.0,
        knee_nm: -2.0,
    },
};

fn pushed() -> SwingDisturbance {
    SwingDisturbance {
        push: Some(PUSH),
        ..SwingDisturbance::default()
    }
}

fn noisy() -> SwingDisturbance {
    SwingDisturbance {
        noise: Some(Noise {
            sigma: [0.01, 0.01, 0.1, 0.1],
            seed: 5,
        }),
        ..SwingDisturbance::default()
    }
}

/// The target controller's swing from the first training condition under `dist`.
fn swing_under(sc: &Scenario, dist: &SwingDisturbance) -> Swing {
    let ic = sc.training_set()[0];
    rollout_disturbed(sc, &ic, &mut TargetController::new(sc), dist).unwrap()
}

/// A log of `swings` (swing k at index k) as `grp` writes it, in full.
fn log_of(dir: &Path, sc: &Scenario, swings: &[Swing]) -> PathBuf {
    let path = dir.join("swings.mcap");
    let entries: Vec<SwingLog<'_>> = swings
        .iter()
        .map(|swing| SwingLog {
            swing,
            controller: "target",
            policy: None,
            models: None,
        })
        .collect();
    write_swings(&path, sc, &entries, &[], false).unwrap();
    path
}

/// The messages on `topic`, in order, read into `T`.
fn messages<T: serde::de::DeserializeOwned>(path: &Path, topic: &str) -> Vec<T> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect()
}

#[test]
fn a_pushed_swing_logs_its_push_at_every_step() {
    let sc = Scenario::default();
    let swing = swing_under(&sc, &pushed());
    assert!(
        swing.len() > PUSH.start_step + PUSH.steps + 10,
        "{} steps",
        swing.len()
    );
    assert!(swing.observed.is_empty());
    let dir = tempfile::tempdir().unwrap();
    let path = log_of(dir.path(), &sc, std::slice::from_ref(&swing));

    let msgs: Vec<DisturbanceMsg> = messages(&path, TOPIC_DISTURBANCE);
    assert_eq!(msgs.len(), swing.len());
    let push_steps = PUSH.start_step..PUSH.start_step + PUSH.steps;
    for (i, m) in msgs.iter().enumerate() {
        assert_eq!((m.swing, m.t_s), (0, swing.t_s[i]), "step {i}");
        let (hip, knee) = (m.push_hip_nm, m.push_knee_nm);
        if push_steps.contains(&i) {
            assert_eq!(
                (hip, knee),
                (PUSH.torque.hip_nm, PUSH.torque.knee_nm),
                "step {i}"
            );
        } else {
            assert_eq!((hip, knee), (0.0, 0.0), "step {i}");
        }
        // Without sensor noise the controller saw the true state.
        let x = &swing.states[i];
        assert_eq!(
            [
                m.observed_hip_angle_rad,
                m.observed_knee_angle_rad,
                m.observed_hip_velocity_rad_s,
                m.observed_knee_velocity_rad_s
            ],
            [
                x.hip_angle_rad,
                x.knee_angle_rad,
                x.hip_velocity_rad_s,
                x.knee_velocity_rad_s
            ],
            "step {i}"
        );
    }
    // `/swingleg/state` keeps the commanded torque; the push is on its own topic only.
    let states: Vec<StateMsg> = messages(&path, TOPIC_STATE);
    for (s, tau) in states.iter().zip(&swing.torques) {
        assert_eq!(
            (s.hip_torque_nm, s.knee_torque_nm),
            (tau.hip_nm, tau.knee_nm)
        );
    }

    // `grp inspect` reads every message into its type.
    let r = inspect(&path).unwrap();
    let t = r.topic(TOPIC_DISTURBANCE).unwrap();
    assert_eq!(t.schema_name, SCHEMA_DISTURBANCE.name);
    assert_eq!(t.message_count, swing.len() as u64);
    assert_eq!(
        t.first_log_time_ns,
        r.topic(TOPIC_STATE).unwrap().first_log_time_ns
    );
    assert!(r.to_string().contains(TOPIC_DISTURBANCE));
}

#[test]
fn sensor_noise_logs_the_state_the_controller_saw() {
    let sc = Scenario::default();
    let swing = swing_under(&sc, &noisy());
    assert_eq!(swing.observed.len(), swing.len());
    let dir = tempfile::tempdir().unwrap();
    let path = log_of(dir.path(), &sc, std::slice::from_ref(&swing));
    let msgs: Vec<DisturbanceMsg> = messages(&path, TOPIC_DISTURBANCE);
    assert_eq!(msgs.len(), swing.len());
    for (i, (m, o)) in msgs.iter().zip(&swing.observed).enumerate() {
        assert_eq!((m.push_hip_nm, m.push_knee_nm), (0.0, 0.0), "step {i}");
        assert_eq!(
            [
                m.observed_hip_angle_rad,
                m.observed_knee_angle_rad,
                m.observed_hip_velocity_rad_s,
                m.observed_knee_velocity_rad_s
            ],
            [
                o.hip_angle_rad,
                o.knee_angle_rad,
                o.hip_velocity_rad_s,
                o.knee_velocity_rad_s
            ],
            "step {i}"
        );
    }
    assert!(
        msgs.iter()
            .zip(&swing.states)
            .any(|(m, x)| m.observed_hip_angle_rad != x.hip_angle_rad),
        "the noise changed nothing"
    );
    inspect(&path).unwrap();
}

/// An undisturbed swing's log has exactly the channels it had before disturbances existed;
/// beside a disturbed swing, only that swing has disturbance messages.
#[test]
fn an_undisturbed_swing_logs_no_disturbance_channel() {
    let sc = Scenario::default();
    let calm = swing_under(&sc, &SwingDisturbance::default());
    assert!(calm.disturbance.is_none());
    let dir = tempfile::tempdir().unwrap();
    let path = log_of(dir.path(), &sc, std::slice::from_ref(&calm));
    let r = inspect(&path).unwrap();
    assert!(r.topic(TOPIC_DISTURBANCE).is_none());
    let mut topics: Vec<&str> = r.topics.iter().map(|t| t.topic.as_str()).collect();
    topics.sort_unstable();
    assert_eq!(
        topics,
        [
            TOPIC_SCENE,
            TOPIC_STATE,
            TOPIC_SWING,
            TOPIC_TARGET,
            TOPIC_TF
        ]
    );
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(
        summary
            .schemas
            .values()
            .all(|s| s.name != SCHEMA_DISTURBANCE.name)
    );
    assert_eq!(r.message_count, 5 * calm.len() as u64 + 1);

    let push = swing_under(&sc, &pushed());
    let dir = tempfile::tempdir().unwrap();
    let path = log_of(dir.path(), &sc, &[calm, push.clone()]);
    let msgs: Vec<DisturbanceMsg> = messages(&path, TOPIC_DISTURBANCE);
    assert_eq!(msgs.len(), push.len());
    assert!(msgs.iter().all(|m| m.swing == 1));
    inspect(&path).unwrap();
}

/// `inspect` reads a disturbance message into [`DisturbanceMsg`]: a good one passes, a bad
/// field is refused by name.
#[test]
fn inspect_checks_disturbance_messages_field_by_field() {
    let good = serde_json::to_value(DisturbanceMsg {
        swing: 0,
        t_s: 0.001,
        push_hip_nm: 0.0,
        push_knee_nm: 4.0,
        observed_hip_angle_rad: 0.1,
        observed_knee_angle_rad: 0.2,
        observed_hip_velocity_rad_s: 0.3,
        observed_knee_velocity_rad_s: 0.4,
    })
    .unwrap();
    let t = 1_001_000_000;
    let run = |v: Value| {
        let opts = mcap::WriteOptions::new().compression_threads(0);
        let b = raw(
            "json",
            SCHEMA_DISTURBANCE,
            TOPIC_DISTURBANCE,
            &[(t, v)],
            opts,
        );
        inspect_bytes(Path::new("x.mcap"), &b)
    };
    let r = run(good.clone()).unwrap();
    assert_eq!(r.topic(TOPIC_DISTURBANCE).unwrap().message_count, 1);
    for (field, value, needle) in [
        (
            "push_knee_nm",
            Value::from("4"),
            "`push_knee_nm`: invalid type: string",
        ),
        ("t_s", Value::from(-1.0), "`t_s`: -1 is below the minimum 0"),
        (
            "push_torque_nm",
            Value::from(1.0),
            "unknown field `push_torque_nm`",
        ),
    ] {
        let mut v = good.clone();
        v[field] = value;
        let e = run(v).unwrap_err();
        assert_eq!(e.damage(), Some(Damage::Content), "{e}");
        let e = e.to_string();
        assert!(
            e.contains(needle) && e.contains(SCHEMA_DISTURBANCE.name),
            "{e}"
        );
    }
}
