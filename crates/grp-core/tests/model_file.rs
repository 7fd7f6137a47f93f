//! Pins the model file: save → load gives a model equal bit for bit, with identical outputs and
//! per-layer values, and the same hash; each kind of corruption — truncated JSON, wrong shapes,
//! a NaN weight (which JSON can only write as `null`), an unknown format version, an edited
//! weight under the old hash, an unknown field, an invalid config — is refused with its own
//! distinct, explanatory error rather than a wrong model.

mod common;

use grp_core::{
    Grp, GrpConfig, GrpError, InputNormalisation, LayerValues, ResponsibilityRule, Trainer,
};
use serde_json::Value;

fn trained() -> Grp {
    let cfg = common::cfg(GrpConfig {
        layers: 3,
        mu: 1e-3,
        input_normalisation: InputNormalisation::MaxAbs,
        responsibility: ResponsibilityRule::NormalisedSigmoid,
        ..GrpConfig::per_step()
    });
    let data = common::random_sequences(3, 30, 8, 4);
    let mut tr = Trainer::new(&cfg, &data, 2).unwrap();
    for _ in 0..3 {
        tr.run_episode().unwrap();
    }
    tr.into_model()
}

/// The file with one edit applied to its JSON value.
fn edited(m: &Grp, f: impl FnOnce(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(&m.to_json()).unwrap();
    f(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

#[test]
fn save_load_round_trip_is_exact() {
    let m = trained();
    let s = m.to_json();
    let v: Value = serde_json::from_str(&s).unwrap();
    assert_eq!(v["format"], "grp-model");
    assert_eq!(v["format_version"], 1);
    assert_eq!(v["content_hash"].as_str().unwrap(), m.content_hash());
    assert_eq!(v["content_hash"].as_str().unwrap().len(), 64);
    let back = Grp::from_json(&s).unwrap();
    assert_eq!(common::weight_bits(&back), common::weight_bits(&m));
    assert_eq!(back.input_scale(), m.input_scale());
    assert_eq!(back.gamma().to_bits(), m.gamma().to_bits());
    assert_eq!(back, m);
    assert_eq!(back.to_json(), s);
    let data = common::random_sequences(1, 50, 8, 99);
    let (mut a, mut b) = (LayerValues::new(3), LayerValues::new(3));
    for x in data[0].inputs.chunks(8) {
        m.forward(x, &mut a).unwrap();
        back.forward(x, &mut b).unwrap();
        assert_eq!(a.total.to_bits(), b.total.to_bits());
        assert_eq!(a, b);
    }
    // serde embedding goes through the same checks.
    let via_serde: Grp = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
    assert_eq!(via_serde, m);
}

#[test]
fn truncated_file_is_a_json_error() {
    let s = trained().to_json();
    let e = Grp::from_json(&s[..s.len() / 2]).unwrap_err();
    assert!(
        matches!(&e, GrpError::ModelFile { reason } if reason.contains("truncated")),
        "{e}"
    );
}

#[test]
fn wrong_shapes_are_shape_errors() {
    let m = trained();
    let s = edited(&m, |v| {
        v["layers"][1]["rp"].as_array_mut().unwrap().pop();
    });
    let e = Grp::from_json(&s).unwrap_err();
    assert!(
        matches!(&e, GrpError::ShapeMismatch { what, expected: 64, found: 63 } if what.contains("layers[1].rp")),
        "{e}"
    );
    let s = edited(&m, |v| {
        v["layers"].as_array_mut().unwrap().pop();
    });
    let e = Grp::from_json(&s).unwrap_err();
    assert!(
        matches!(
            e,
            GrpError::ShapeMismatch {
                expected: 3,
                found: 2,
                ..
            }
        ),
        "{e}"
    );
    let s = edited(&m, |v| {
        v["normalisation"]["input_scale"]
            .as_array_mut()
            .unwrap()
            .push(1.0.into());
    });
    assert!(matches!(
        Grp::from_json(&s).unwrap_err(),
        GrpError::ShapeMismatch {
            expected: 8,
            found: 9,
            ..
        }
    ));
}

#[test]
fn nan_weight_is_a_non_finite_error() {
    let m = trained();
    // A NaN weight is what serde_json writes as `null`.
    let s = edited(&m, |v| v["layers"][2]["generator"][10] = Value::Null);
    let e = Grp::from_json(&s).unwrap_err();
    assert!(
        matches!(&e, GrpError::NonFinite { what, .. } if what.contains("layers[2].generator[10]")),
        "{e}"
    );
}

#[test]
fn unknown_version_is_refused() {
    let m = trained();
    for bad in [
        Value::from(3),
        Value::from(0),
        Value::from("1"),
        Value::Null,
    ] {
        let s = edited(&m, |v| v["format_version"] = bad.clone());
        let e = Grp::from_json(&s).unwrap_err();
        assert!(
            matches!(e, GrpError::UnsupportedVersion { supported: 2, .. }),
            "{e}"
        );
    }
    let s = edited(&m, |v| {
        v.as_object_mut().unwrap().remove("format_version");
    });
    assert!(matches!(
        Grp::from_json(&s).unwrap_err(),
        GrpError::UnsupportedVersion { .. }
    ));
    let s = edited(&m, |v| v["format"] = "something-else".into());
    assert!(matches!(
        Grp::from_json(&s).unwrap_err(),
        GrpError::ModelFile { .. }
    ));
}

#[test]
fn edited_content_is_a_hash_mismatch() {
    let m = trained();
    let s = edited(&m, |v| {
        let w = v["layers"][0]["generator"][0].as_f64().unwrap();
        v["layers"][0]["generator"][0] = (w + 1e-12).into();
    });
    let e = Grp::from_json(&s).unwrap_err();
    assert!(
        matches!(&e, GrpError::HashMismatch { stored, computed } if stored != computed),
        "{e}"
    );
    let s = edited(&m, |v| v["content_hash"] = "0".repeat(64).into());
    assert!(matches!(
        Grp::from_json(&s).unwrap_err(),
        GrpError::HashMismatch { .. }
    ));
}

#[test]
fn unknown_fields_and_bad_configs_are_refused() {
    let m = trained();
    let s = edited(&m, |v| v["surprise"] = 1.into());
    assert!(matches!(
        Grp::from_json(&s).unwrap_err(),
        GrpError::ModelFile { .. }
    ));
    let s = edited(&m, |v| v["config"]["beta"] = 0.5.into());
    assert!(matches!(
        Grp::from_json(&s).unwrap_err(),
        GrpError::InvalidConfig { field: "beta", .. }
    ));
    let s = edited(&m, |v| v["normalisation"]["target_scale"] = 3.0.into());
    assert!(matches!(
        Grp::from_json(&s).unwrap_err(),
        GrpError::ModelFile { .. }
    ));
}

/// A value of the wrong type anywhere in the file is refused with its dotted path.
#[test]
fn a_wrong_type_deep_in_the_file_names_its_path() {
    let m = trained();
    let reason = |f: fn(&mut Value)| match Grp::from_json(&edited(&m, f)).unwrap_err() {
        GrpError::ModelFile { reason } => reason,
        e => panic!("{e}"),
    };
    let r = reason(|v| v["config"]["layers"] = "three".into());
    assert!(
        r.starts_with("field `config.layers`: invalid type: string"),
        "{r}"
    );
    let r = reason(|v| v["config"]["layers"] = (-5).into());
    assert!(
        r.starts_with("field `config.layers`: invalid value: integer `-5`"),
        "{r}"
    );
    let r = reason(|v| v["layers"][1]["generator"][3] = "x".into());
    assert!(r.starts_with("field `layers[1].generator[3]`: "), "{r}");
    let r = reason(|v| v["config"]["gradient"] = "approx".into());
    assert!(
        r.starts_with("field `config.gradient`: unknown variant `approx`"),
        "{r}"
    );
}

/// Regression (found by crafting what the fuzz target hinted at, docs/reliability.md): a file
/// of a few megabytes that claims `inputs = 300000` (with as many input scales) used to reserve
/// m·n² weights before checking the layers' lengths, and aborted the process on an allocation of
/// 720 GB. It must be a shape error.
#[test]
fn a_huge_claimed_input_width_is_a_shape_error_not_an_allocation() {
    let m = trained();
    let n = 300_000;
    let text = edited(&m, |v| {
        v["config"]["inputs"] = n.into();
        v["normalisation"]["input_scale"] = Value::Array(vec![1.0.into(); n]);
    });
    match Grp::from_json(&text) {
        Err(GrpError::ShapeMismatch { what, .. }) => assert!(what.contains("layers[0]"), "{what}"),
        other => panic!("expected a shape mismatch, got {other:?}"),
    }
}

/// `calibrate_switches` is written only when false: a default model's file has exactly the
/// keys a grp 0.2 file had (so such files keep loading with their hash, the key read as true),
/// and a model that turned calibration off says so and round-trips.
#[test]
fn calibrate_switches_is_written_only_when_false() {
    let data = common::random_sequences(3, 30, 8, 4);
    for on in [true, false] {
        let cfg = common::cfg(GrpConfig {
            layers: 2,
            episodes: 2,
            calibrate_switches: on,
            ..GrpConfig::default()
        });
        let m = grp_core::train(&cfg, &data, 1, &mut |_| std::ops::ControlFlow::Continue(()))
            .unwrap()
            .model;
        let v: Value = serde_json::from_str(&m.to_json()).unwrap();
        assert_eq!(v["config"].get("calibrate_switches").is_some(), !on, "{on}");
        let back = Grp::from_json(&m.to_json()).unwrap();
        assert_eq!(back.config().calibrate_switches, on);
        assert_eq!(back.content_hash(), m.content_hash());
    }
}

/// `merge_tolerance` and `split_tolerance` are written only when not 0, and a file without one
/// (written before merging or splitting existed) loads as 0, not as today's default.
#[test]
fn merge_and_split_tolerances_are_written_only_when_not_zero_and_absent_means_zero() {
    let data = common::random_sequences(3, 30, 8, 4);
    for (key, tol) in [
        ("merge_tolerance", 0.01),
        ("merge_tolerance", 0.0),
        ("split_tolerance", 0.02),
        ("split_tolerance", 0.0),
    ] {
        let mut c = GrpConfig {
            layers: 2,
            episodes: 2,
            merge_tolerance: 0.0,
            split_tolerance: 0.0,
            ..GrpConfig::default()
        };
        *(if key == "merge_tolerance" {
            &mut c.merge_tolerance
        } else {
            &mut c.split_tolerance
        }) = tol;
        let cfg = common::cfg(c);
        let m = grp_core::train(&cfg, &data, 1, &mut |_| std::ops::ControlFlow::Continue(()))
            .unwrap()
            .model;
        let v: Value = serde_json::from_str(&m.to_json()).unwrap();
        assert_eq!(v["config"].get(key).is_some(), tol != 0.0, "{key} {tol}");
        let back = Grp::from_json(&m.to_json()).unwrap();
        let c = back.config();
        let got = if key == "merge_tolerance" {
            c.merge_tolerance
        } else {
            c.split_tolerance
        };
        assert_eq!(got, tol, "{key}");
        assert_eq!(back.content_hash(), m.content_hash());
    }
}

/// `split_refit_episodes` is written only when not 200, a file without it (written before it
/// was a setting, or at 200) loads as 200, and 0 is refused naming the key.
#[test]
fn split_refit_episodes_is_written_only_when_not_200_and_absent_means_200() {
    let data = common::random_sequences(3, 30, 8, 4);
    for refit in [800, grp_core::SPLIT_REFIT_EPISODES] {
        let cfg = common::cfg(GrpConfig {
            layers: 2,
            episodes: 2,
            split_refit_episodes: refit,
            ..GrpConfig::default()
        });
        let m = grp_core::train(&cfg, &data, 1, &mut |_| std::ops::ControlFlow::Continue(()))
            .unwrap()
            .model;
        let mut v: Value = serde_json::from_str(&m.to_json()).unwrap();
        let written = v["config"].get("split_refit_episodes").is_some();
        assert_eq!(written, refit != 200, "{refit}");
        let back = Grp::from_json(&m.to_json()).unwrap();
        assert_eq!(back.config().split_refit_episodes, refit);
        assert_eq!(back.content_hash(), m.content_hash());
        v["config"]["split_refit_episodes"] = Value::from(0);
        let err = Grp::from_json(&v.to_string()).unwrap_err().to_string();
        assert!(err.contains("split_refit_episodes"), "{err}");
    }
}

/// `target_min` / `target_max` are written only when set, round-trip with the content hash,
/// make the file version 2 even under per-step references, and a bad pair is refused naming
/// the key.
#[test]
fn target_bounds_are_written_only_when_set_and_round_trip() {
    let data = common::random_sequences(3, 30, 8, 4);
    for bounds in [(None, None), (Some(-20.0), Some(30.0)), (None, Some(30.0))] {
        let cfg = common::cfg(GrpConfig {
            layers: 2,
            episodes: 2,
            target_min: bounds.0,
            target_max: bounds.1,
            ..GrpConfig::per_step()
        });
        let m = grp_core::train(&cfg, &data, 1, &mut |_| std::ops::ControlFlow::Continue(()))
            .unwrap()
            .model;
        let mut v: Value = serde_json::from_str(&m.to_json()).unwrap();
        assert_eq!(v["config"].get("target_min").is_some(), bounds.0.is_some());
        assert_eq!(v["config"].get("target_max").is_some(), bounds.1.is_some());
        let version = if bounds == (None, None) { 1 } else { 2 };
        assert_eq!(v["format_version"], Value::from(version), "{bounds:?}");
        let back = Grp::from_json(&m.to_json()).unwrap();
        assert_eq!((back.config().target_min, back.config().target_max), bounds);
        assert_eq!(back.content_hash(), m.content_hash());
        if version == 2 {
            v["config"]["target_min"] = Value::from(40.0);
            let err = Grp::from_json(&v.to_string()).unwrap_err().to_string();
            assert!(
                err.contains("target_min") && err.contains("target_max"),
                "{err}"
            );
        }
    }
}
