//! Each figure kind is written into a temporary directory; the tests check that exactly the
//! SVG and the PNG appear (no temporary file left over), that the PNG is a PNG of the size the
//! SVG declares, and that the SVG carries the title and labels as text. Bad input must fail
//! before anything is written.

use std::path::Path;

use super::{LineFigure, Panel, PlotError, Series, grouped_bars, heatmap, line_figure};

/// Width and height from a PNG's signature and IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert!(
        bytes.len() > 24,
        "{} is too short for a PNG",
        path.display()
    );
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} lacks the PNG signature",
        path.display()
    );
    assert_eq!(
        &bytes[12..16],
        b"IHDR",
        "{}: first chunk is not IHDR",
        path.display()
    );
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// Width and height from the SVG root element's attributes.
fn svg_size(svg: &str) -> (u32, u32) {
    let attr = |name: &str| -> u32 {
        let start = svg.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        let end = start + svg[start..].find('"').unwrap();
        svg[start..end].parse().unwrap()
    };
    (attr("width"), attr("height"))
}

/// Names of the files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Checks the two written files and returns the SVG text and the PNG size.
fn check_written(written: &[std::path::PathBuf], dir: &Path, stem: &str) -> (String, (u32, u32)) {
    assert_eq!(
        written,
        [
            dir.join(format!("{stem}.svg")),
            dir.join(format!("{stem}.png"))
        ]
    );
    assert_eq!(listing(dir), [format!("{stem}.png"), format!("{stem}.svg")]);
    let svg = std::fs::read_to_string(&written[0]).unwrap();
    let png = png_size(&written[1]);
    assert_eq!(png, svg_size(&svg), "PNG and SVG sizes differ");
    (svg, png)
}

fn torque_figure() -> LineFigure {
    let t: Vec<f64> = (0..200).map(|i| f64::from(i) * 0.002).collect();
    let target: Vec<f64> = t.iter().map(|s| 40.0 * (12.0 * s).sin()).collect();
    let mut learned: Vec<f64> = t.iter().map(|s| 36.0 * (12.0 * s).sin() + 2.0).collect();
    learned[50] = f64::NAN;
    learned[120] = f64::INFINITY;
    let pi = |k: f64| -> Vec<f64> {
        t.iter()
            .map(|s| 1.0 / (1.0 + (-(s - 0.1 * k) * 60.0).exp()))
            .collect()
    };
    LineFigure {
        title: "Knee torque, test swing 3".into(),
        x_label: "time (s)".into(),
        panels: vec![
            Panel {
                title: "knee, 3 layers: torque".into(),
                y_label: "torque (N·m)".into(),
                series: vec![
                    Series::new("target", t.clone(), target),
                    Series::new("learned", t.clone(), learned).dashed(),
                    Series::new("empty", Vec::new(), Vec::new()),
                ],
                y_range: None,
            },
            Panel {
                title: "knee, 3 layers: responsibilities".into(),
                y_label: "π^k".into(),
                series: (1..=3)
                    .map(|k| Series::new(format!("π^{k}"), t.clone(), pi(f64::from(k))))
                    .collect(),
                y_range: Some((-0.05, 1.05)),
            },
        ],
    }
}

#[test]
fn line_figure_writes_svg_and_png_with_its_text() {
    let dir = tempfile::tempdir().unwrap();
    let written = line_figure(&torque_figure(), &dir.path().join("fig4.knee")).unwrap();
    let (svg, png) = check_written(&written, dir.path(), "fig4.knee");
    assert_eq!(png, (1000, 46 + 2 * 250 + 26));
    for s in [
        "Knee torque, test swing 3",
        "time (s)",
        "knee, 3 layers: torque",
        "torque (N·m)",
        "target",
        "learned",
        "π^3",
    ] {
        assert!(svg.contains(s), "SVG lacks {s:?}");
    }
}

#[test]
fn line_figure_without_data_does_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let empty = LineFigure {
        title: "nothing".into(),
        x_label: "t (s)".into(),
        panels: vec![],
    };
    let written = line_figure(&empty, &dir.path().join("a")).unwrap();
    let (svg, _) = check_written(&written, dir.path(), "a");
    assert!(svg.contains("no data"));

    let dir = tempfile::tempdir().unwrap();
    let blank = LineFigure {
        title: "blank".into(),
        x_label: "t (s)".into(),
        panels: vec![Panel {
            title: "p".into(),
            y_label: "y".into(),
            series: vec![
                Series::new("none", vec![], vec![]),
                Series::new("nan", vec![0.0, 1.0], vec![f64::NAN, f64::NAN]),
                Series::new("one point", vec![2.0], vec![3.0]),
            ],
            y_range: None,
        }],
    };
    let written = line_figure(&blank, &dir.path().join("b")).unwrap();
    check_written(&written, dir.path(), "b");
}

#[test]
fn line_figure_rejects_bad_input_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut fig = torque_figure();
    fig.panels[0].series[0].y.pop();
    let err = line_figure(&fig, &dir.path().join("bad")).unwrap_err();
    assert!(matches!(err, PlotError::InvalidData { .. }), "{err}");
    assert!(
        err.to_string().contains("bad"),
        "error does not name the file: {err}"
    );

    let mut fig = torque_figure();
    fig.panels[1].y_range = Some((1.0, 1.0));
    assert!(matches!(
        line_figure(&fig, &dir.path().join("bad")),
        Err(PlotError::InvalidData { .. })
    ));
    assert!(listing(dir.path()).is_empty());
}

#[test]
fn writing_into_a_missing_directory_is_an_io_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("missing").join("fig");
    let err = line_figure(&torque_figure(), &stem).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }), "{err}");
    assert!(err.to_string().contains("fig.svg"), "{err}");
}

const INPUTS: [&str; 8] = [
    "alpha_hip",
    "alpha_knee",
    "dalpha_hip",
    "dalpha_knee",
    "tgt_hip",
    "tgt_knee",
    "phase",
    "bias",
];

fn weights() -> Vec<f64> {
    (0..64)
        .map(|k| (f64::from(k) * 0.37).sin() * 2.5 - 0.3)
        .collect()
}

#[test]
fn heatmap_writes_svg_and_png_with_labels_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let written = heatmap(
        "Knee generator 1 weights",
        &INPUTS,
        &INPUTS,
        &weights(),
        &dir.path().join("fig6"),
    )
    .unwrap();
    let (svg, (w, h)) = check_written(&written, dir.path(), "fig6");
    assert!(
        w >= 8 * 28 && h >= 8 * 28,
        "heatmap {w}×{h} is too small for 8×8 cells"
    );
    for s in [
        "Knee generator 1 weights",
        "alpha_hip",
        "dalpha_knee",
        "bias",
    ] {
        assert!(svg.contains(s), "SVG lacks {s:?}");
    }
    // The largest magnitude labels the colour-bar ends; the first cell is annotated.
    let m = weights().iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(
        svg.contains(&super::common::value_label(m, m)),
        "colour bar lacks +{m}"
    );
    assert!(
        svg.contains(&super::common::value_label(weights()[0], m)),
        "first cell unannotated"
    );
}

#[test]
fn heatmap_rejects_non_finite_values_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut v = weights();
    v[9] = f64::NAN;
    let err = heatmap("w", &INPUTS, &INPUTS, &v, &dir.path().join("fig6")).unwrap_err();
    assert!(matches!(err, PlotError::InvalidData { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("fig6") && msg.contains("alpha_knee") && msg.contains("NaN"),
        "{msg}"
    );

    let err = heatmap(
        "w",
        &INPUTS,
        &INPUTS[..7],
        &weights(),
        &dir.path().join("fig6"),
    )
    .unwrap_err();
    assert!(matches!(err, PlotError::InvalidData { .. }), "{err}");
    assert!(matches!(
        heatmap("w", &[], &[], &[], &dir.path().join("e")),
        Err(PlotError::InvalidData { .. })
    ));
    assert!(
        listing(dir.path()).is_empty(),
        "left behind: {:?}",
        listing(dir.path())
    );
}

#[test]
fn heatmap_of_zeros_and_of_a_single_cell_draws() {
    let dir = tempfile::tempdir().unwrap();
    let written = heatmap(
        "zeros",
        &["a", "b"],
        &["c"],
        &[0.0, 0.0],
        &dir.path().join("z"),
    )
    .unwrap();
    check_written(&written, dir.path(), "z");
    let dir = tempfile::tempdir().unwrap();
    let written = heatmap("one", &["r"], &["c"], &[-3.0], &dir.path().join("o")).unwrap();
    check_written(&written, dir.path(), "o");
}

fn swings(n: usize) -> Vec<String> {
    (1..=n).map(|i| i.to_string()).collect()
}

#[test]
fn grouped_bars_write_svg_and_png_with_legend_and_refs() {
    let dir = tempfile::tempdir().unwrap();
    let target: Vec<f64> = (0..20).map(|i| 2.0 + f64::from(i % 7)).collect();
    let mut learned: Vec<f64> = (0..20).map(|i| 2.5 + f64::from((i * 3) % 8)).collect();
    learned[4] = f64::NAN;
    let groups = [
        ("target controller".to_string(), target),
        ("learned hip-1 + knee-3".to_string(), learned),
    ];
    let refs = [
        ("paper: mean 4.8°".to_string(), 4.8),
        ("paper: max 9.4°".to_string(), 9.4),
    ];
    let written = grouped_bars(
        "Landing error per test swing",
        "landing error (°)",
        &swings(20),
        &groups,
        &refs,
        &dir.path().join("landing"),
    )
    .unwrap();
    let (svg, (w, _)) = check_written(&written, dir.path(), "landing");
    assert_eq!(w, 1000);
    for s in [
        "Landing error per test swing",
        "landing error (°)",
        "target controller",
        "paper: max 9.4°",
        "\n20\n",
    ] {
        assert!(svg.contains(s), "SVG lacks {s:?}");
    }
}

#[test]
fn grouped_bars_handle_many_empty_and_mismatched_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let many: Vec<f64> = (0..200).map(|i| f64::from(i % 13) - 3.0).collect();
    let groups = [("a".to_string(), many.clone()), ("b".to_string(), many)];
    let written = grouped_bars(
        "200 swings",
        "e (°)",
        &swings(200),
        &groups,
        &[],
        &dir.path().join("m"),
    )
    .unwrap();
    let (_, (w, _)) = check_written(&written, dir.path(), "m");
    assert!(w > 1000, "200 × 2 bars should widen the canvas, got {w}");

    let dir = tempfile::tempdir().unwrap();
    let written = grouped_bars("none", "e (°)", &[], &[], &[], &dir.path().join("n")).unwrap();
    check_written(&written, dir.path(), "n");

    let dir = tempfile::tempdir().unwrap();
    let bad = [("a".to_string(), vec![1.0])];
    let err = grouped_bars("x", "y", &swings(2), &bad, &[], &dir.path().join("x")).unwrap_err();
    assert!(matches!(err, PlotError::InvalidData { .. }), "{err}");
    assert!(listing(dir.path()).is_empty());
}

#[test]
fn rewriting_a_figure_replaces_it() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("fig");
    heatmap("first", &["r"], &["c"], &[1.0], &stem).unwrap();
    let written = heatmap("second", &["r"], &["c"], &[2.0], &stem).unwrap();
    let (svg, _) = check_written(&written, dir.path(), "fig");
    assert!(svg.contains("second") && !svg.contains("first"));
}

/// Writes one of each figure to `$GRP_PLOT_DEMO_DIR` for looking at (ignored by default; run
/// without the variable, it fails instead of passing with nothing written).
#[test]
#[ignore = "writes figures for a human to inspect: GRP_PLOT_DEMO_DIR=dir cargo test -- --ignored"]
fn demo_figures() {
    let Some(dir) = std::env::var_os("GRP_PLOT_DEMO_DIR") else {
        panic!("set GRP_PLOT_DEMO_DIR to the directory the figures should go to");
    };
    let dir = Path::new(&dir);
    line_figure(&torque_figure(), &dir.join("lines")).unwrap();
    heatmap(
        "Knee generator 1 weights",
        &INPUTS,
        &INPUTS,
        &weights(),
        &dir.join("heatmap"),
    )
    .unwrap();
    let target: Vec<f64> = (0..20).map(|i| 2.0 + f64::from(i % 7)).collect();
    let learned: Vec<f64> = (0..20).map(|i| 2.5 + f64::from((i * 3) % 8)).collect();
    let groups = [
        ("target controller".to_string(), target),
        ("learned hip-1 + knee-3".to_string(), learned),
    ];
    let refs = [
        ("paper: mean 4.8°".to_string(), 4.8),
        ("paper: max 9.4°".to_string(), 9.4),
    ];
    grouped_bars(
        "Landing error per test swing",
        "landing error (°)",
        &swings(20),
        &groups,
        &refs,
        &dir.join("bars"),
    )
    .unwrap();
    let many: Vec<f64> = (0..200).map(|i| f64::from(i % 13) - 3.0).collect();
    let groups = [("a".to_string(), many.clone()), ("b".to_string(), many)];
    grouped_bars(
        "200 swings",
        "e (°)",
        &swings(200),
        &groups,
        &[],
        &dir.join("bars200"),
    )
    .unwrap();
    let long: Vec<String> = INPUTS.iter().map(|s| format!("{s} (rad)")).collect();
    let groups = [("w".to_string(), weights()[..8].to_vec())];
    grouped_bars(
        "long labels",
        "w (1)",
        &long,
        &groups,
        &[],
        &dir.join("barslong"),
    )
    .unwrap();
    let t: Vec<f64> = (0..300).map(|i| f64::from(i) * 0.001).collect();
    let layers = (1..=7)
        .map(|k| {
            let y = t
                .iter()
                .map(|s| 1.2 / (1.0 + (-(s - 0.04 * f64::from(k)) * 90.0).exp()) - 0.1)
                .collect();
            Series::new(format!("layer {k}: π^{k} (predicted)"), t.clone(), y)
        })
        .collect();
    let fig = LineFigure {
        title: "Knee, 7 layers".into(),
        x_label: "time (s)".into(),
        panels: vec![Panel {
            title: "responsibilities, clipped to [0, 1]".into(),
            y_label: "π^k (1)".into(),
            series: layers,
            y_range: Some((0.0, 1.0)),
        }],
    };
    line_figure(&fig, &dir.join("lines7")).unwrap();
}
