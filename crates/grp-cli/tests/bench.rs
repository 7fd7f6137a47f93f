//! `grp bench --json` prints one JSON object with every documented key, and every number in it
//! is positive and finite. Timings are not checked against thresholds (machines differ); this
//! only pins the interface that `benches/compare.py` and users rely on.

use std::process::Command;

fn positive_finite(what: &str, v: &serde_json::Value) {
    let x = v
        .as_f64()
        .unwrap_or_else(|| panic!("{what} is not a number: {v}"));
    assert!(x.is_finite() && x > 0.0, "{what} = {x}");
}

#[test]
fn bench_json_has_every_key_with_positive_finite_values() {
    let out = Command::new(env!("CARGO_BIN_EXE_grp"))
        .args(["bench", "--json", "--quick", "--threads", "2"])
        .output()
        .expect("run grp bench");
    assert!(
        out.status.success(),
        "grp bench failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let v: serde_json::Value = serde_json::from_str(text.trim()).expect("one JSON object");
    positive_finite("rk4_step_ns", &v["rk4_step_ns"]);
    for m in ["1", "3", "5", "7"] {
        positive_finite(&format!("update_ns.{m}"), &v["update_ns"][m]);
    }
    assert_eq!(v["update_ns"].as_object().map(|o| o.len()), Some(4));
    positive_finite("train_samples_per_s", &v["train_samples_per_s"]);
    for key in ["eval_swings_per_s", "multi_train_samples_per_s"] {
        for t in ["1", "N"] {
            positive_finite(&format!("{key}.{t}"), &v[key][t]);
        }
    }
    assert_eq!(v["threads"].as_u64(), Some(2));
}

#[test]
fn bench_rejects_zero_threads() {
    let out = Command::new(env!("CARGO_BIN_EXE_grp"))
        .args(["bench", "--quick", "--threads", "0"])
        .output()
        .expect("run grp bench");
    assert_eq!(out.status.code(), Some(2));
}
