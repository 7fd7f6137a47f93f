//! Damaged logs and refused writes: truncated, flipped, random and convention-breaking files
//! are each named as damage, never a panic; an unfinished writer leaves nothing; non-finite
//! values and out-of-order times are refused.

use super::*;

fn damaged(bytes: &[u8]) -> LogError {
    inspect_bytes(Path::new("x.mcap"), bytes).expect_err("damage not detected")
}

#[test]
fn truncated_empty_and_foreign_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(sample(dir.path(), 2)).unwrap();
    for cut in [bytes.len() / 2, bytes.len() - 1, 9, 3] {
        let e = damaged(&bytes[..cut]);
        assert_eq!(e.damage(), Some(Damage::Truncated), "{e}");
        assert!(e.to_string().contains("truncated"), "{e}");
        assert!(e.to_string().contains("re-run the command"), "{e}");
    }
    let e = damaged(&[]);
    assert_eq!(e.damage(), Some(Damage::Empty));
    assert!(e.to_string().contains("empty file"), "{e}");
    let e = damaged(b"[scenario]\nswings = 3\n");
    assert_eq!(e.damage(), Some(Damage::NotMcap));
    assert!(e.to_string().contains("not an MCAP file"), "{e}");
    let e = inspect(&dir.path().join("missing.mcap")).unwrap_err();
    assert!(
        matches!(e, LogError::Input(crate::input::InputError::Io { .. }))
            && e.to_string().contains("No such file"),
        "{e}"
    );
}

#[test]
fn a_flipped_byte_in_a_chunk_names_the_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(sample(dir.path(), 2)).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let ci = &summary.chunk_indexes[0];
    let data_start = ci.compressed_data_offset().unwrap() as usize;
    for frac in [0.1, 0.5, 0.9] {
        let mut b = bytes.clone();
        let at = data_start + (ci.compressed_size as f64 * frac) as usize;
        b[at] ^= 0x5a;
        let e = damaged(&b);
        let msg = e.to_string();
        assert!(
            matches!(e.damage(), Some(Damage::Crc | Damage::Corrupt)),
            "{msg}"
        );
        assert!(
            msg.contains(&format!("chunk at offset {}", ci.chunk_start_offset))
                || msg.contains(&format!(
                    "chunk CRC mismatch at offset {}",
                    ci.chunk_start_offset
                )),
            "{msg}"
        );
    }
    // A byte outside the chunks (the header's library string) breaks the data section CRC.
    let mut b = bytes.clone();
    b[30] ^= 1;
    let e = damaged(&b);
    assert_eq!(e.damage(), Some(Damage::Crc), "{e}");
    // And one in the summary breaks its CRC.
    let mut b = bytes.clone();
    let at = bytes.len() - 40;
    b[at] ^= 1;
    let e = damaged(&b);
    assert!(
        matches!(
            e.damage(),
            Some(Damage::Crc | Damage::Index | Damage::Corrupt)
        ),
        "{e}"
    );
}

/// Tiny deterministic PRNG (xorshift64*), so the fuzz-like test needs no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Thousands of random and corrupted byte strings: `inspect_bytes` returns every time, and
/// every single-byte change of a valid file is detected.
#[test]
fn arbitrary_bytes_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("small.mcap");
    write_sample(&path, 2, 5).unwrap();
    let valid = std::fs::read(&path).unwrap();
    assert!(inspect_bytes(&path, &valid).is_ok());
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut detected = 0;
    for i in 0..3000 {
        let bytes: Vec<u8> = match i % 6 {
            0 => (0..rng.below(300)).map(|_| rng.next() as u8).collect(),
            1 => {
                // Magic at both ends around random records.
                let mut b = mcap::MAGIC.to_vec();
                b.extend((0..rng.below(400)).map(|_| rng.next() as u8));
                b.extend_from_slice(mcap::MAGIC);
                b
            }
            2 | 3 => {
                let mut b = valid.clone();
                let at = rng.below(b.len());
                b[at] ^= 1 + rng.below(255) as u8;
                let flipped = b != valid;
                let res = inspect_bytes(&path, &b);
                assert!(!flipped || res.is_err(), "flip at {at} not detected");
                detected += usize::from(res.is_err());
                continue;
            }
            4 => valid[..rng.below(valid.len())].to_vec(),
            _ => {
                // Several bytes overwritten, or a slice duplicated.
                let mut b = valid.clone();
                for _ in 0..1 + rng.below(8) {
                    let at = rng.below(b.len());
                    b[at] = rng.next() as u8;
                }
                if rng.below(2) == 0 {
                    let a = rng.below(b.len());
                    let len = rng.below(64).min(b.len() - a);
                    let piece = b[a..a + len].to_vec();
                    let at = rng.below(b.len());
                    b.splice(at..at, piece);
                }
                b
            }
        };
        let _ = inspect_bytes(&path, &bytes);
    }
    assert!(detected >= 900);

    // The same messages rewritten without CRCs, so that damage reaches the record, index and
    // summary checks instead of stopping at a CRC.
    let mut w = mcap::WriteOptions::new()
        .compression_threads(0)
        .chunk_size(Some(2048))
        .calculate_chunk_crcs(false)
        .calculate_data_section_crc(false)
        .calculate_summary_section_crc(false)
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    for m in mcap::MessageStream::new(&valid).unwrap() {
        w.write(&m.unwrap()).unwrap();
    }
    w.write_metadata(&mcap::records::Metadata {
        name: "config".into(),
        metadata: BTreeMap::from([("k".into(), "v".into())]),
    })
    .unwrap();
    w.finish().unwrap();
    let no_crc = w.into_inner().into_inner();
    let r = inspect_bytes(&path, &no_crc).unwrap();
    assert!(r.chunk_count > 1);
    let mut kinds = std::collections::HashSet::new();
    for _ in 0..1500 {
        let mut b = no_crc.clone();
        for _ in 0..1 + rng.below(3) {
            let at = rng.below(b.len());
            b[at] ^= 1 + rng.below(255) as u8;
        }
        if let Err(e) = inspect_bytes(&path, &b) {
            kinds.insert(format!("{:?}", e.damage()));
        }
    }
    for kind in ["Some(Index)", "Some(Corrupt)", "Some(Content)"] {
        assert!(kinds.contains(kind), "no {kind} among {kinds:?}");
    }
}

#[test]
fn a_writer_dropped_unfinished_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    {
        let mut log = LogWriter::create(&path).unwrap();
        for i in 0..100 {
            log.state(&state(0, f64::from(i) * 0.001)).unwrap();
        }
        assert!(!path.exists(), "final path exists before finish");
        assert!(!dir_is_empty(dir.path()), "no temporary file");
    }
    assert!(!path.exists());
    assert!(dir_is_empty(dir.path()), "temporary file left behind");

    // A finished writer never replaces a file that appeared meanwhile: it keeps the log
    // beside it and says where.
    std::fs::write(&path, b"old").unwrap();
    let mut log = LogWriter::create(&path).unwrap();
    log.state(&state(0, 0.0)).unwrap();
    let e = log.finish().unwrap_err();
    let LogError::Output(crate::output::OutputError::Appeared { kept, .. }) = &e else {
        panic!("{e}")
    };
    assert_eq!(std::fs::read(&path).unwrap(), b"old");
    assert_eq!(inspect(kept).unwrap().message_count, 1);
    std::fs::remove_file(kept).unwrap();

    // Told to, it replaces the file, and leaves no temporary file.
    let mut log = LogWriter::create(&path).unwrap();
    log.replace_existing(true);
    log.state(&state(0, 0.0)).unwrap();
    log.finish().unwrap();
    assert_eq!(inspect(&path).unwrap().message_count, 1);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn non_finite_values_are_refused_with_channel_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.mcap");
    let mut log = LogWriter::create(&path).unwrap();
    let mut s = state(0, 0.0);
    s.knee_torque_nm = f64::NAN;
    match log.state(&s) {
        Err(LogError::NonFinite { channel, field }) => {
            assert_eq!((channel, field.as_str()), (TOPIC_STATE, "knee_torque_nm"));
        }
        other => panic!("{other:?}"),
    }
    let grp = GrpMsg {
        swing: 0,
        t_s: 0.0,
        layers: vec![
            LayerMsg {
                generator_nm: 1.0,
                responsibility: 0.5,
                reference_responsibility: None,
            },
            LayerMsg {
                generator_nm: 1.0,
                responsibility: f64::INFINITY,
                reference_responsibility: None,
            },
        ],
        total_nm: 1.0,
        target_nm: None,
    };
    let e = log.grp(Joint::Knee, &grp).unwrap_err();
    assert!(
        e.to_string()
            .contains("/grp/knee: field `layers[1].responsibility`"),
        "{e}"
    );
    let mut pose = sample_pose(0.0);
    pose.knee.y = f64::NEG_INFINITY;
    let e = log.leg(0, 0.0, &pose).unwrap_err();
    assert!(e.to_string().contains("pose.knee.y"), "{e}");
    let e = log.state(&state(0, f64::NAN)).unwrap_err();
    assert!(matches!(e, LogError::NonFinite { .. }), "{e}");
    // The refused messages left the writer usable.
    log.state(&state(0, 0.0)).unwrap();
    log.finish().unwrap();
    assert_eq!(inspect(&path).unwrap().message_count, 1);
}

#[test]
fn times_out_of_order_or_span_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut log =
        LogWriter::create_with_clock(&dir.path().join("t.mcap"), SwingClock::new(0.5).unwrap())
            .unwrap();
    log.state(&state(1, 0.0)).unwrap();
    let e = log.state(&state(0, 0.2)).unwrap_err();
    assert!(
        e.to_string().contains("comes before the previous message"),
        "{e}"
    );
    let e = log.state(&state(1, 0.6)).unwrap_err();
    assert!(
        e.to_string().contains("outside [0, t_max_s = 0.5 s]"),
        "{e}"
    );
    let e = log.state(&state(1, -0.1)).unwrap_err();
    assert!(matches!(e, LogError::Time { .. }), "{e}");
    assert!(SwingClock::new(0.0).is_err() && SwingClock::new(f64::NAN).is_err());
    let e = log
        .swing(&SwingMsg {
            swing: 1,
            alpha_tgt_deg: 20.0,
            hip_velocity_rad_s: 0.0,
            knee_velocity_rad_s: 0.0,
            controller: "target".into(),
            outcome: Outcome::Timeout,
            alpha_end_deg: Some(1.0),
            error_deg: Some(1.0),
            duration_s: 0.5,
        })
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("exactly when the outcome is touchdown"),
        "{e}"
    );
    let c = SwingClock::new(1.0).unwrap();
    assert_eq!(
        c.log_time_ns(2, 0.25),
        Some(1_000_000_000 + 2 * 1_100_000_000 + 250_000_000)
    );
    assert_eq!(c.log_time_ns(u32::MAX, 1.0).map(|t| t > 0), Some(true));
}

/// Files written with the raw mcap writer that break the project's conventions.
#[test]
fn content_that_breaks_the_conventions_is_named() {
    let good = serde_json::to_value(state(0, 0.0)).unwrap();
    let opts = || mcap::WriteOptions::new().compression_threads(0);
    let ok = raw(
        "json",
        SCHEMA_STATE,
        TOPIC_STATE,
        &[(1_000, good.clone())],
        opts(),
    );
    assert!(inspect_bytes(Path::new("ok.mcap"), &ok).is_ok());

    let mut missing = good.clone();
    missing.as_object_mut().unwrap().remove("phase");
    let b = raw(
        "json",
        SCHEMA_STATE,
        TOPIC_STATE,
        &[(1_000, missing)],
        opts(),
    );
    let e = damaged(&b);
    assert_eq!(e.damage(), Some(Damage::Content));
    assert!(
        e.to_string().contains("/swingleg/state") && e.to_string().contains("`phase`"),
        "{e}"
    );

    let b = raw(
        "cdr",
        SCHEMA_STATE,
        TOPIC_STATE,
        &[(1_000, good.clone())],
        opts(),
    );
    assert!(damaged(&b).to_string().contains("message encoding \"cdr\""));

    let b = raw(
        "json",
        SCHEMA_STATE,
        TOPIC_STATE,
        &[(2_000, good.clone()), (1_000, good.clone())],
        opts(),
    );
    assert!(damaged(&b).to_string().contains("log time goes back"));

    let mut later = good.clone();
    later["swing"] = 1.into();
    let b = raw(
        "json",
        SCHEMA_STATE,
        TOPIC_STATE,
        &[(1_000, good.clone()), (2_000, later), (3_000, good.clone())],
        opts(),
    );
    assert!(damaged(&b).to_string().contains("overlap"));

    let tf = serde_json::json!({"timestamp": {"sec": 1, "nsec": 5}, "parent_frame_id": "world",
        "child_frame_id": "thigh", "translation": {"x": 0, "y": 0, "z": 0},
        "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}});
    let b = raw(
        "json",
        SCHEMA_FRAME_TRANSFORM,
        TOPIC_TF,
        &[(1_000_000_005, tf.clone())],
        opts(),
    );
    assert!(inspect_bytes(Path::new("tf.mcap"), &b).is_ok());
    let b = raw(
        "json",
        SCHEMA_FRAME_TRANSFORM,
        TOPIC_TF,
        &[(1_000_000_006, tf)],
        opts(),
    );
    assert!(damaged(&b).to_string().contains("is not its log time"));

    let b = raw(
        "json",
        SCHEMA_STATE,
        TOPIC_STATE,
        &[(1_000, good.clone())],
        opts().emit_statistics(false),
    );
    let e = damaged(&b);
    assert_eq!(e.damage(), Some(Damage::Index), "{e}");
    // A valid MCAP, only not grp's: not "re-run the command that produced it" (issue 14).
    let msg = e.to_string();
    assert!(
        msg.contains("not written by grp") && !msg.contains("re-run"),
        "{msg}"
    );

    let b = raw(
        "json",
        SCHEMA_STATE,
        TOPIC_STATE,
        &[(1_000, good)],
        opts().emit_message_indexes(false),
    );
    assert_eq!(damaged(&b).damage(), Some(Damage::Index));
}
