//! Writing, reading back and damaging MCAP logs.
//!
//! A sample log with two swings over every channel (the second disturbed) is written, read back both by [`inspect`]
//! and independently with the mcap crate's `MessageStream` (chunk CRCs on), and every message
//! reads into its channel's type and writes back to the same bytes (`tests/schemas.rs`: the
//! schema files against the structs, and each kind of bad field). Then the file is truncated, flipped, emptied and
//! replaced by random bytes: each must give a `Damaged` error, never a panic. The writer's
//! atomicity (nothing left behind when dropped unfinished), its refusal of non-finite numbers
//! and of out-of-order times are pinned too, and the `/tf` geometry is checked by composing
//! the transforms back into the foot's position.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use super::*;

mod damage;
mod disturbance;
mod schemas;

const STEPS: u32 = 50;

fn sample(dir: &Path, swings: u32) -> PathBuf {
    let path = dir.join("sample.mcap");
    write_sample(&path, swings, STEPS).unwrap();
    path
}

fn state(swing: u32, t_s: f64) -> StateMsg {
    StateMsg {
        swing,
        t_s,
        hip_angle_rad: 0.1,
        knee_angle_rad: 0.2,
        hip_velocity_rad_s: 0.3,
        knee_velocity_rad_s: 0.4,
        leg_angle_rad: 0.5,
        leg_length_m: 0.9,
        foot_x_m: 0.1,
        foot_y_m: 0.1,
        phase: 0.0,
        hip_torque_nm: 1.0,
        knee_torque_nm: -1.0,
    }
}

/// A log written with the raw mcap writer: one channel on `topic` with `schema`, its messages
/// given as JSON values with their log times.
fn raw(
    encoding: &str,
    schema: SchemaDef,
    topic: &str,
    messages: &[(u64, Value)],
    opts: mcap::WriteOptions,
) -> Vec<u8> {
    let mut w = opts.create(std::io::Cursor::new(Vec::new())).unwrap();
    let sid = w
        .add_schema(schema.name, "jsonschema", schema.json.as_bytes())
        .unwrap();
    let cid = w
        .add_channel(sid, topic, encoding, &BTreeMap::new())
        .unwrap();
    for (i, (t, v)) in messages.iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: i as u32,
            log_time: *t,
            publish_time: *t,
        };
        w.write_to_known_channel(&header, &serde_json::to_vec(v).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn dir_is_empty(dir: &Path) -> bool {
    std::fs::read_dir(dir).unwrap().next().is_none()
}

#[test]
fn two_swings_read_back_with_counts_times_and_swings() {
    let dir = tempfile::tempdir().unwrap();
    let path = sample(dir.path(), 2);
    let r = inspect(&path).unwrap();
    let n = u64::from(STEPS) * 2;
    let expected = [
        (TOPIC_STATE, n),
        (TOPIC_TARGET, n),
        (TOPIC_DISTURBANCE, u64::from(STEPS)),
        (TOPIC_GRP_HIP, n),
        (TOPIC_GRP_KNEE, n),
        (TOPIC_TF, 2 * n),
        (TOPIC_SCENE, n),
        (TOPIC_SWING, 2),
    ];
    for (topic, count) in expected {
        let t = r.topic(topic).unwrap_or_else(|| panic!("{topic} missing"));
        assert_eq!(t.message_count, count, "{topic}");
    }
    assert_eq!(r.topics.len(), expected.len());
    assert_eq!(r.message_count, expected.iter().map(|e| e.1).sum::<u64>());
    assert_eq!(
        r.topic(TOPIC_SCENE).unwrap().schema_name,
        "foxglove.SceneUpdate"
    );

    // Swing k starts at 1 s + k·1.1 s; the swing message is at its duration.
    let clock = SwingClock::default();
    let state = r.topic(TOPIC_STATE).unwrap();
    assert_eq!(state.first_log_time_ns, Some(1_000_000_000));
    let last_step = (f64::from(STEPS - 1) * SAMPLE_DT_S * 1e9).round() as u64;
    assert_eq!(state.last_log_time_ns, Some(2_100_000_000 + last_step));
    let end = 2_100_000_000 + (f64::from(STEPS) * SAMPLE_DT_S * 1e9).round() as u64;
    assert_eq!(r.time_range_ns, Some((1_000_000_000, end)));
    assert_eq!(r.swing_spans.len(), 2);
    assert_eq!(r.swing_spans[1].start_ns, clock.swing_start_ns(1).unwrap());
    assert!(r.swing_spans[0].end_ns < r.swing_spans[1].start_ns);

    assert_eq!(r.swings.len(), 2);
    assert_eq!(r.swings[0].outcome, Outcome::Touchdown);
    assert_eq!(r.swings[0].error_deg, Some(0.5));
    assert_eq!(r.swings[1].outcome, Outcome::Timeout);
    assert_eq!(r.swings[1].error_deg, None);
    assert_eq!(r.metadata("model").unwrap()["sha256"].len(), 64);
    assert!(r.metadata("config").unwrap()["toml"].contains("seed = 7"));

    let text = r.to_string();
    for needle in [
        "/swingleg/state",
        "foxglove.FrameTransform",
        "touchdown",
        "timeout",
        "swings: 2",
    ] {
        assert!(text.contains(needle), "report lacks {needle}:\n{text}");
    }
}

/// A longer log spans several chunks; each chunk's message indexes and its chunk index are
/// checked against the messages.
#[test]
fn a_log_of_many_chunks_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.mcap");
    write_sample(&path, 20, 100).unwrap();
    let r = inspect(&path).unwrap();
    assert!(r.chunk_count >= 3, "{} chunks", r.chunk_count);
    assert_eq!(r.topic(TOPIC_TF).unwrap().message_count, 2 * 20 * 100);
    assert_eq!(r.swing_spans.len(), 20);
    let clock = SwingClock::default();
    for s in &r.swing_spans {
        assert_eq!(s.start_ns, clock.swing_start_ns(s.swing).unwrap());
        assert_eq!(s.end_ns, clock.log_time_ns(s.swing, 1.0).unwrap());
    }
}

/// A log spanning minutes (issue 14: `grp eval --swings 200` was refused by `grp inspect`):
/// the Statistics record's end time is past 2³² ns, whose high bytes a mis-sized fixed part
/// read as the length of the channel counts.
#[test]
fn a_log_spanning_minutes_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("minutes.mcap");
    write_sample(&path, 500, 2).unwrap();
    let r = inspect(&path).unwrap();
    assert_eq!(r.swing_spans.len(), 500);
}

/// Reads the file with the mcap crate alone: every channel has its schema record, and every
/// message reads into its channel's type (unknown fields refused) and is exactly the bytes
/// that type writes back, so the types (and the schemas generated from them) describe all that
/// the writer emits.
#[test]
fn every_message_is_its_type_read_independently() {
    fn same<T: serde::Serialize + serde::de::DeserializeOwned>(topic: &str, data: &[u8]) {
        let msg: T = serde_json::from_slice(data)
            .unwrap_or_else(|e| panic!("{topic}: {e}: {}", String::from_utf8_lossy(data)));
        assert_eq!(serde_json::to_vec(&msg).unwrap(), data, "{topic}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = sample(dir.path(), 2);
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    let stream = mcap::MessageStream::new_with_options(
        &bytes,
        mcap::read::Options::ValidateChunkCrcs.into(),
    )
    .unwrap();
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut last = 0;
    for m in stream {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(m.channel.message_encoding, "json");
        let def = CHANNELS
            .iter()
            .find(|(t, _)| *t == m.channel.topic)
            .unwrap()
            .1;
        assert_eq!(schema.name, def.name);
        assert_eq!(&*schema.data, def.json.as_bytes());
        let topic = m.channel.topic.as_str();
        match topic {
            TOPIC_STATE => same::<StateMsg>(topic, &m.data),
            TOPIC_TARGET => same::<TargetMsg>(topic, &m.data),
            TOPIC_DISTURBANCE => same::<DisturbanceMsg>(topic, &m.data),
            TOPIC_GRP_HIP | TOPIC_GRP_KNEE => same::<GrpMsg>(topic, &m.data),
            TOPIC_SWING => same::<SwingMsg>(topic, &m.data),
            TOPIC_TF => same::<FrameTransform>(topic, &m.data),
            TOPIC_SCENE => same::<SceneUpdate>(topic, &m.data),
            other => panic!("unexpected topic {other}"),
        }
        assert!(m.log_time >= last && m.log_time == m.publish_time);
        last = m.log_time;
        let value: Value = serde_json::from_slice(&m.data).unwrap();
        if let Some(ts) = value.get("timestamp") {
            let ns = ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap();
            assert_eq!(ns, m.log_time);
        }
        *counts.entry(m.channel.topic.clone()).or_default() += 1;
    }
    assert_eq!(counts[TOPIC_TF], 4 * u64::from(STEPS));
    assert_eq!(counts.len(), CHANNELS.len());
}

/// Composing world→thigh→shank and going 1 shank length down the shank's −z gives the foot.
#[test]
fn transforms_put_the_foot_where_the_pose_says() {
    fn rotate(q: &Quaternion, v: [f64; 3]) -> [f64; 3] {
        // v' = v + 2w(u×v) + 2u×(u×v), u = (x, y, z)
        let u = [q.x, q.y, q.z];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let t = cross(u, v);
        let t2 = cross(u, t);
        [0, 1, 2].map(|i| v[i] + 2.0 * q.w * t[i] + 2.0 * t2[i])
    }
    let dir = tempfile::tempdir().unwrap();
    let path = sample(dir.path(), 1);
    let bytes = std::fs::read(&path).unwrap();
    let mut tfs = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == TOPIC_TF {
            tfs.push(serde_json::from_slice::<FrameTransform>(&m.data).unwrap());
        }
    }
    assert_eq!(tfs.len(), 2 * STEPS as usize);
    for (i, pair) in tfs.chunks(2).enumerate() {
        let pose = sample_pose(i as f64 * SAMPLE_DT_S);
        let (wt, ts) = (&pair[0], &pair[1]);
        assert_eq!(
            (wt.parent_frame_id.as_str(), wt.child_frame_id.as_str()),
            ("world", "thigh")
        );
        assert_eq!(
            (ts.parent_frame_id.as_str(), ts.child_frame_id.as_str()),
            ("thigh", "shank")
        );
        let shank_len = (pose.foot.x - pose.knee.x).hypot(pose.foot.y - pose.knee.y);
        let in_thigh = rotate(&ts.rotation, [0.0, 0.0, -shank_len]);
        let in_thigh = [0, 1, 2]
            .map(|k| in_thigh[k] + [ts.translation.x, ts.translation.y, ts.translation.z][k]);
        let w = rotate(&wt.rotation, in_thigh);
        let foot = [
            w[0] + wt.translation.x,
            w[1] + wt.translation.y,
            w[2] + wt.translation.z,
        ];
        let knee = rotate(
            &wt.rotation,
            [ts.translation.x, ts.translation.y, ts.translation.z],
        );
        for (got, want) in [
            (foot, [pose.foot.x, 0.0, pose.foot.y]),
            (
                [
                    knee[0] + wt.translation.x,
                    knee[1],
                    knee[2] + wt.translation.z,
                ],
                [pose.knee.x, 0.0, pose.knee.y],
            ),
        ] {
            for k in 0..3 {
                assert!(
                    (got[k] - want[k]).abs() < 1e-12,
                    "step {i}: {got:?} vs {want:?}"
                );
            }
        }
    }
}

#[test]
fn the_checker_hands_every_message_over_in_file_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = sample(dir.path(), 2);
    let bytes = std::fs::read(&path).unwrap();
    let mut got: Vec<(String, u64, Value)> = Vec::new();
    let report = inspect_bytes_with(&path, &bytes, &mut |topic, t, v| {
        got.push((topic.to_owned(), t, v))
    })
    .unwrap();
    assert_eq!(got.len() as u64, report.message_count);
    // The same messages, bodies and times as the mcap crate's own reader, in the same order.
    let stream: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    assert_eq!(stream.len(), got.len());
    for (m, (topic, t, v)) in stream.iter().zip(&got) {
        assert_eq!(&m.channel.topic, topic);
        assert_eq!(m.log_time, *t);
        assert_eq!(&serde_json::from_slice::<Value>(&m.data).unwrap(), v);
    }
    // A damaged file is still an error (what the sink got before it is to be discarded).
    let cut = &bytes[..bytes.len() / 2];
    let e = inspect_bytes_with(&path, cut, &mut |_, _, _| {}).unwrap_err();
    assert_eq!(e.damage(), Some(Damage::Truncated), "{e}");
}

/// A [`BackgroundLog`] writes the file a [`LogWriter`] fed the same encoders writes, byte for
/// byte; an encoder out of time order stops it with the writer's own error, and the temporary
/// file is gone.
#[test]
fn the_background_writer_writes_the_same_bytes_and_reports_its_errors() {
    let dir = tempfile::tempdir().unwrap();
    let encoders: Vec<SwingEncoder> = (0..5)
        .map(|k| {
            let mut enc = SwingEncoder::new(SwingClock::default());
            for i in 0..STEPS {
                enc.state(&state(k, f64::from(i) * 1e-3)).unwrap();
            }
            enc
        })
        .collect();
    let (direct, queued) = (
        dir.path().join("direct.mcap"),
        dir.path().join("queued.mcap"),
    );
    let mut log = LogWriter::create(&direct).unwrap();
    for enc in &encoders {
        log.write_encoded(enc).unwrap();
    }
    log.finish().unwrap();
    let mut bg = BackgroundLog::spawn(LogWriter::create(&queued).unwrap(), 2).unwrap();
    for enc in &encoders {
        bg.write(enc.clone()).unwrap();
    }
    bg.finish().unwrap();
    assert_eq!(
        std::fs::read(&direct).unwrap(),
        std::fs::read(&queued).unwrap()
    );

    let bad = dir.path().join("bad.mcap");
    let mut bg = BackgroundLog::spawn(LogWriter::create(&bad).unwrap(), 1).unwrap();
    let mut result = Ok(());
    for enc in encoders.iter().rev() {
        result = bg.write(enc.clone());
        if result.is_err() {
            break;
        }
    }
    let e = result.and_then(|()| bg.finish()).unwrap_err();
    assert!(matches!(e, LogError::Time { .. }), "{e}");
    assert!(!bad.exists());
    assert!(!crate::output::visible_temp_path(&bad).exists());
}

/// `/swingleg/target` written from the simulator's `TargetTerms` has the bytes the
/// field-by-field copy it replaced wrote (same names, order and number formats), and reads back.
#[test]
fn a_target_message_keeps_its_bytes() {
    let msg = TargetMsg {
        swing: 3,
        t_s: 0.25,
        terms: TargetTerms {
            phase: Phase::Hold,
            knee_flex_nm: 0.0,
            knee_hold_nm: -2.0,
            knee_stop_nm: -0.25,
            knee_ext_nm: 0.0,
            hip_pd_nm: 2.0,
            hip_comp_nm: -0.5,
            hip_nm: 1.5,
            knee_nm: -2.25,
        },
    };
    let json = serde_json::to_string(&msg).unwrap();
    assert_eq!(
        json,
        "{\"swing\":3,\"t_s\":0.25,\"phase\":2.0,\"hip_torque_nm\":1.5,\
         \"knee_torque_nm\":-2.25,\"knee_flex_nm\":0.0,\"knee_hold_nm\":-2.0,\
         \"knee_stop_nm\":-0.25,\"knee_ext_nm\":0.0,\"hip_pd_nm\":2.0,\"hip_comp_nm\":-0.5}"
    );
    assert_eq!(serde_json::from_str::<TargetMsg>(&json).unwrap(), msg);
    let bad = json.replace("\"phase\":2.0", "\"phase\":2.5");
    assert!(serde_json::from_str::<TargetMsg>(&bad).is_err());
}
