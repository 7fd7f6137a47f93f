//! Every format round-trips: a small file written with the format's own writer reads back as
//! the episodes written, bit for bit; and every bad file gives its error, naming the file, the
//! row and the column.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, Float32Array, Float64Array, Int64Array, RecordBatch, StringArray};
use npyz::WriterBuilder;
use serde_json::json;

use super::*;

/// Three episodes of 3, 4 and 5 rows; 2 observation columns, 1 action; labels 0/1. The values
/// have full mantissas (thirds), so that a lossy float formatter would show.
fn sample() -> Vec<Episode> {
    [3usize, 4, 5]
        .iter()
        .enumerate()
        .map(|(e, &rows)| {
            let x = |t: usize, k: usize| (t as f64 + 1.0) / 3.0 - e as f64 * 0.7 + k as f64 / 7.0;
            Episode {
                observations: (0..rows).flat_map(|t| [x(t, 0), -x(t, 1)]).collect(),
                actions: (0..rows).map(|t| x(t, 2) * 1e-3).collect(),
                labels: Some((0..rows).map(|t| (t >= rows / 2) as i64).collect()),
            }
        })
        .collect()
}

/// The sample's rows, flat: (episode, obs row, action, label).
fn rows() -> Vec<(usize, [f64; 2], f64, i64)> {
    let mut out = Vec::new();
    for (e, ep) in sample().iter().enumerate() {
        for t in 0..ep.actions.len() {
            let o = [ep.observations[2 * t], ep.observations[2 * t + 1]];
            out.push((e, o, ep.actions[t], ep.labels.as_ref().unwrap()[t]));
        }
    }
    out
}

fn cols(episode: Option<&str>, labels: Option<&str>) -> Columns {
    Columns {
        obs: vec!["x".into(), "v".into()],
        act: vec!["u".into()],
        episode: episode.map(Into::into),
        labels: labels.map(Into::into),
        topic: None,
    }
}

fn assert_sample(d: &Demos) {
    assert_eq!(d.episodes(), &sample()[..]);
    assert_eq!(d.observation_names(), ["x", "v"]);
    assert_eq!(d.action_names(), ["u"]);
}

fn write_csv(path: &Path, rows: &[(usize, [f64; 2], f64, i64)]) {
    let mut w = ::csv::Writer::from_path(path).unwrap();
    w.write_record(["run", "x", "v", "u", "phase"]).unwrap();
    for (e, o, a, l) in rows {
        // The `csv` crate writes floats with Rust's shortest round-trip formatting.
        w.serialize((format!("ep{e}"), o[0], o[1], a, l)).unwrap();
    }
    w.flush().unwrap();
}

fn tmp(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    (dir, p)
}

#[test]
fn csv_round_trips() {
    let (_d, p) = tmp("demos.csv");
    write_csv(&p, &rows());
    let d = read_demos(&p, &cols(Some("run"), Some("phase"))).unwrap();
    assert_sample(&d);
    // Without an episode column the file is one episode; a glob picks columns by prefix.
    let mut c = cols(None, None);
    c.obs = vec!["x".into(), "v*".into()];
    let one = read_demos(&p, &c).unwrap();
    assert_eq!(one.episodes().len(), 1);
    assert_eq!(one.rows(0), 12);
}

#[test]
fn parquet_round_trips() {
    let (_d, p) = tmp("demos.parquet");
    let r = rows();
    let batch = RecordBatch::try_from_iter([
        (
            "run",
            Arc::new(Int64Array::from_iter_values(r.iter().map(|x| x.0 as i64))) as ArrayRef,
        ),
        (
            "x",
            Arc::new(Float64Array::from_iter_values(r.iter().map(|x| x.1[0]))),
        ),
        (
            "v",
            Arc::new(Float64Array::from_iter_values(r.iter().map(|x| x.1[1]))),
        ),
        (
            "u",
            Arc::new(Float64Array::from_iter_values(r.iter().map(|x| x.2))),
        ),
        (
            "phase",
            Arc::new(Int64Array::from_iter_values(r.iter().map(|x| x.3))),
        ),
        // float32 and text columns are accepted where they fit.
        (
            "x32",
            Arc::new(Float32Array::from_iter_values(
                r.iter().map(|x| x.1[0] as f32),
            )),
        ),
        (
            "name",
            Arc::new(StringArray::from_iter_values(
                r.iter().map(|x| format!("e{}", x.0)),
            )),
        ),
    ])
    .unwrap();
    let file = std::fs::File::create(&p).unwrap();
    let mut w = ::parquet::arrow::ArrowWriter::try_new(file, batch.schema(), None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
    assert_sample(&read_demos(&p, &cols(Some("run"), Some("phase"))).unwrap());
    let mut c = cols(Some("name"), None);
    c.obs = vec!["x32".into()];
    let d = read_demos(&p, &c).unwrap();
    assert_eq!(d.episodes().len(), 3);
    assert_eq!(d.episodes()[0].observations[0], r[0].1[0] as f32 as f64);
}

/// An `.npz` as numpy writes it: one `.npy` member per array (stored, or deflated when
/// `compressed`, as `savez_compressed` does).
fn write_npz(path: &Path, arrays: &[(&str, Vec<u64>, Vec<f64>)], compressed: bool) {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let method = if compressed {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let opts = zip::write::SimpleFileOptions::default().compression_method(method);
    for (name, shape, values) in arrays {
        let mut bytes = Vec::new();
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut bytes)
            .begin_nd()
            .unwrap();
        w.extend(values.iter().copied()).unwrap();
        w.finish().unwrap();
        zip.start_file(format!("{name}.npy"), opts).unwrap();
        std::io::Write::write_all(&mut zip, &bytes).unwrap();
    }
    zip.finish().unwrap();
}

#[test]
fn npz_round_trips_with_each_episode_convention() {
    let r = rows();
    let n = r.len() as u64;
    let obs: Vec<f64> = r.iter().flat_map(|x| x.1).collect();
    let act: Vec<f64> = r.iter().map(|x| x.2).collect();
    let labels: Vec<f64> = r.iter().map(|x| x.3 as f64).collect();
    let episode: Vec<f64> = r.iter().map(|x| x.0 as f64).collect();
    let base = || {
        vec![
            ("observations", vec![n, 2], obs.clone()),
            ("actions", vec![n, 1], act.clone()),
            ("phase", vec![n], labels.clone()),
        ]
    };
    let extra: [(&str, Vec<u64>, Vec<f64>); 3] = [
        ("episode", vec![n], episode.clone()),
        ("episode_starts", vec![3], vec![0.0, 3.0, 7.0]),
        ("lengths", vec![3], vec![3.0, 4.0, 5.0]),
    ];
    let c = Columns {
        labels: Some("phase".into()),
        ..Columns::default()
    };
    for (k, e) in extra.into_iter().enumerate() {
        let (_d, p) = tmp("demos.npz");
        let mut arrays = base();
        arrays.push(e);
        write_npz(&p, &arrays, k == 1);
        let d = read_demos(&p, &c).unwrap();
        assert_eq!(d.episodes(), &sample()[..], "{}", arrays[3].0);
        assert_eq!(
            d.observation_names(),
            ["observations[0]", "observations[1]"]
        );
        assert_eq!(d.action_names(), ["actions[0]"]);
    }
    // 1-D arrays named one by one are columns of those names.
    let (_d, p) = tmp("cols.npz");
    let x: Vec<f64> = r.iter().map(|x| x.1[0]).collect();
    let v: Vec<f64> = r.iter().map(|x| x.1[1]).collect();
    let arrays = [
        ("x", vec![n], x),
        ("v", vec![n], v),
        ("u", vec![n], act.clone()),
        ("run", vec![n], episode),
    ];
    write_npz(&p, &arrays, false);
    let mut d = read_demos(&p, &cols(Some("run"), None)).unwrap();
    let mut want = sample();
    want.iter_mut().for_each(|e| e.labels = None);
    assert_eq!(d.episodes(), &want[..]);
    d = read_demos(&p, &cols(None, None)).unwrap();
    assert_eq!(d.episodes().len(), 1);
}

/// An MCAP of JSON messages: `/demo/state` with x and v (v inside an object, an array of
/// two), `/demo/cmd` with u at the same log times, episodes by `run`.
fn write_mcap(path: &Path, messages: &[(&str, u64, serde_json::Value)]) {
    let file = std::fs::File::create(path).unwrap();
    let mut w = ::mcap::WriteOptions::new().create(file).unwrap();
    let mut channels = BTreeMap::new();
    for (topic, t, v) in messages {
        let id = *channels
            .entry(*topic)
            .or_insert_with(|| w.add_channel(0, topic, "json", &BTreeMap::new()).unwrap());
        let header = ::mcap::records::MessageHeader {
            channel_id: id,
            sequence: 0,
            log_time: *t,
            publish_time: *t,
        };
        w.write_to_known_channel(&header, &serde_json::to_vec(v).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
}

fn mcap_messages() -> Vec<(&'static str, u64, serde_json::Value)> {
    let mut m = Vec::new();
    for (i, (e, o, a, l)) in rows().into_iter().enumerate() {
        let t = 1_000 + i as u64;
        m.push((
            "/demo/state",
            t,
            json!({"run": e, "pos": {"x": o[0]}, "v": [o[1], 0.0], "phase": l}),
        ));
        m.push(("/demo/cmd", t, json!({"u": a})));
    }
    m
}

#[test]
fn mcap_round_trips_with_fields_of_two_topics() {
    let (_d, p) = tmp("demos.mcap");
    write_mcap(&p, &mcap_messages());
    let c = Columns {
        obs: vec!["pos.x".into(), "v[0]".into()],
        act: vec!["/demo/cmd.u".into()],
        episode: Some("run".into()),
        labels: Some("phase".into()),
        topic: Some("/demo/state".into()),
    };
    let d = read_demos(&p, &c).unwrap();
    assert_eq!(d.episodes(), &sample()[..]);
    assert_eq!(d.action_names(), ["/demo/cmd.u"]);
    // The topic from the first field; an array field is its elements.
    let c = Columns {
        obs: vec!["/demo/state.v".into()],
        act: vec!["/demo/cmd.u".into()],
        ..Columns::default()
    };
    let d = read_demos(&p, &c).unwrap();
    assert_eq!(
        d.observation_names(),
        ["/demo/state.v[0]", "/demo/state.v[1]"]
    );
    assert_eq!(d.rows(0), 12);
    assert_eq!(mcap_topics(&p).unwrap(), ["/demo/state", "/demo/cmd"]);
}

fn err(p: &Path, c: &Columns) -> String {
    let e = read_demos(p, c).unwrap_err();
    let s = e.to_string();
    assert!(s.contains(&p.display().to_string()), "file not named: {s}");
    s
}

#[test]
fn bad_csv_files_name_line_and_column() {
    let (_d, p) = tmp("bad.csv");
    let r = rows();
    write_csv(&p, &r);
    let mut c = cols(Some("run"), None);
    c.obs.push("speed".into());
    let e = err(&p, &c);
    assert!(
        e.contains("no column \"speed\" (given to --obs); the file has: run, x, v, u, phase"),
        "{e}"
    );
    // NaN at the 3rd data row: line 4.
    let mut bad = r.clone();
    bad[2].1[1] = f64::NAN;
    write_csv(&p, &bad);
    let e = err(&p, &cols(None, None));
    assert!(e.contains("line 4, column \"v\": NaN is not finite"), "{e}");
    // An episode of one row, and an episode that comes back.
    let mut bad = r.clone();
    bad[0].0 = 9;
    write_csv(&p, &bad);
    let e = err(&p, &cols(Some("run"), None));
    assert!(e.contains("line 2: episode ep9 has 1 row"), "{e}");
    let mut bad = r.clone();
    bad[11].0 = 0;
    write_csv(&p, &bad);
    let e = err(&p, &cols(Some("run"), None));
    assert!(
        e.contains("line 13: episode ep0 (column \"run\") comes back"),
        "{e}"
    );
    // Ragged rows, a word for a number, a file cut in a quoted field, an unknown type.
    std::fs::write(&p, "x,v,u\n1,2,3\n4,5\n").unwrap();
    assert!(err(&p, &cols(None, None)).contains("line 3 has 2 field(s), the header 3"));
    std::fs::write(&p, "x,v,u\n1,2,3\n4,fast,6\n").unwrap();
    assert!(err(&p, &cols(None, None)).contains("line 3, column \"v\": \"fast\" is not a number"));
    std::fs::write(&p, "x,v,u\n1,2,3\n").unwrap();
    assert!(err(&p, &cols(None, None)).contains("line 2: episode 0 has 1 row"));
    let q = p.with_extension("xlsx");
    std::fs::write(&q, "").unwrap();
    assert!(err(&q, &cols(None, None)).contains(".csv, .parquet, .npz or .mcap"));
}

#[test]
fn bad_binary_files_are_refused_without_panic() {
    let dir = tempfile::tempdir().unwrap();
    // Parquet: a missing column, then the file cut in half and junk.
    let p = dir.path().join("d.parquet");
    let batch = RecordBatch::try_from_iter([
        (
            "x",
            Arc::new(Float64Array::from(vec![1.0, f64::NAN, 3.0])) as ArrayRef,
        ),
        ("v", Arc::new(Float64Array::from(vec![1.0, 2.0, 3.0]))),
        ("u", Arc::new(Float64Array::from(vec![1.0, 2.0, 3.0]))),
        ("s", Arc::new(StringArray::from(vec!["a", "b", "c"]))),
    ])
    .unwrap();
    let mut w = ::parquet::arrow::ArrowWriter::try_new(
        std::fs::File::create(&p).unwrap(),
        batch.schema(),
        None,
    )
    .unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
    let e = err(&p, &cols(None, None));
    assert!(e.contains("row 1, column \"x\": NaN is not finite"), "{e}");
    let mut c = cols(None, None);
    c.act = vec!["s".into()];
    assert!(err(&p, &c).contains("column \"s\" (--act) is Utf8"));
    c.act = vec!["w".into()];
    assert!(err(&p, &c).contains("no column \"w\" (given to --act); the file has: x, v, u, s"));
    let bytes = std::fs::read(&p).unwrap();
    for cut in [bytes.len() / 2, bytes.len() - 3, 5] {
        std::fs::write(&p, &bytes[..cut]).unwrap();
        assert!(err(&p, &cols(None, None)).contains("not a readable Parquet file"));
    }
    // NPZ: ragged arrays, an array too short for its header, not a zip at all.
    let p = dir.path().join("d.npz");
    write_npz(
        &p,
        &[
            ("observations", vec![4, 2], vec![0.5; 8]),
            ("actions", vec![3], vec![1.0; 3]),
        ],
        false,
    );
    let e = err(&p, &Columns::default());
    assert!(
        e.contains("array \"actions\" has 3 rows, \"observations\" has 4"),
        "{e}"
    );
    write_npz(&p, &[("observations", vec![4, 2], vec![0.5; 8])], false);
    assert!(
        err(&p, &Columns::default())
            .contains("no column \"actions\" (given to --act); the file has: observations")
    );
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    assert!(err(&p, &Columns::default()).contains("not a readable NPZ file"));
    // MCAP: a missing field (the fields there are listed), a message that is not JSON's
    // object, a truncated file.
    let p = dir.path().join("d.mcap");
    write_mcap(&p, &mcap_messages());
    let c = Columns {
        obs: vec!["pos.y".into()],
        act: vec!["/demo/cmd.u".into()],
        topic: Some("/demo/state".into()),
        ..Columns::default()
    };
    let e = err(&p, &c);
    assert!(e.contains("no column \"pos.y (message 0 on /demo/state (log time 1000 ns))\" (given to --obs); the file has: pos.x"), "{e}");
    let c = Columns {
        obs: vec!["v".into()],
        act: vec!["u".into()],
        topic: Some("/demo/nothing".into()),
        ..Columns::default()
    };
    assert!(
        err(&p, &c).contains("no topic \"/demo/nothing\"; the file has: /demo/state, /demo/cmd")
    );
    let mut m = mcap_messages();
    m[4].2["v"] = json!([1.0]);
    write_mcap(&p, &m);
    let c = Columns {
        obs: vec!["/demo/state.v".into()],
        act: vec!["/demo/cmd.u".into()],
        ..Columns::default()
    };
    assert!(
        err(&p, &c).contains("field \"/demo/state.v\" has 1 value(s) in message 2 on /demo/state")
    );
    write_mcap(&p, &mcap_messages());
    let bytes = std::fs::read(&p).unwrap();
    for cut in [bytes.len() - 10, bytes.len() / 2, 9] {
        std::fs::write(&p, &bytes[..cut]).unwrap();
        assert!(
            err(&p, &c).contains("not a readable MCAP file"),
            "cut at {cut}"
        );
    }
}
