//! The project's schema files are the schemars output of the message structs (a drift test
//! that can regenerate them), they list exactly the fields the writer writes, and `inspect`
//! reads every message into its struct: an unknown field, a missing one and a wrong type are
//! each refused naming the field's path.

use super::*;

/// The project's schemas as the structs generate them: draft 2020-12, every subschema inline
/// (no `$ref`, which not every reader of the schema records follows), each description's
/// lines joined as the doc comment's paragraphs, pretty-printed with a final newline, as
/// checked in.
fn generated() -> [(SchemaDef, String); 5] {
    fn unwrap_lines(schema: &mut schemars::Schema) {
        if let Some(Value::String(d)) = schema.get_mut("description") {
            let paragraphs: Vec<String> = d.split("\n\n").map(|p| p.replace('\n', " ")).collect();
            *d = paragraphs.join("\n\n");
        }
    }
    fn one<T: schemars::JsonSchema>() -> String {
        let schema = schemars::generate::SchemaSettings::draft2020_12()
            .with(|s| s.inline_subschemas = true)
            .with_transform(schemars::transform::RecursiveTransform(unwrap_lines))
            .into_generator()
            .into_root_schema_for::<T>();
        serde_json::to_string_pretty(&schema).unwrap() + "\n"
    }
    [
        (SCHEMA_STATE, one::<StateMsg>()),
        (SCHEMA_TARGET, one::<TargetMsg>()),
        (SCHEMA_DISTURBANCE, one::<DisturbanceMsg>()),
        (SCHEMA_GRP, one::<GrpMsg>()),
        (SCHEMA_SWING, one::<SwingMsg>()),
    ]
}

/// `crates/grp-jobs/schemas/*.json` (the schema records every log carries) are what the
/// message structs generate; `GRP_BLESS=1` rewrites them.
#[test]
fn checked_in_schemas_are_generated_from_the_structs() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas");
    let bless = std::env::var_os("GRP_BLESS").is_some_and(|v| v == "1");
    for (def, json) in generated() {
        let path = dir.join(format!("{}.json", def.name));
        if bless {
            std::fs::write(&path, &json).unwrap();
            continue;
        }
        assert!(
            def.json == json,
            "{} differs from the schema its struct generates: after changing a message struct \
             or its doc comments, regenerate the files with `GRP_BLESS=1 cargo test -p \
             grp-jobs checked_in_schemas` and commit them. Generated:\n{json}",
            path.display()
        );
    }
    for (topic, def) in CHANNELS {
        let schema: Value = serde_json::from_str(def.json).unwrap();
        assert_eq!(schema["title"], def.name, "{topic}");
    }
}

fn keys(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
    k.sort();
    k
}

fn strings(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_owned())
        .collect();
    k.sort();
    k
}

fn layer(reference: Option<f64>) -> LayerMsg {
    LayerMsg {
        generator_nm: 1.0,
        responsibility: 0.5,
        reference_responsibility: reference,
    }
}

fn grp(target: Option<f64>) -> GrpMsg {
    GrpMsg {
        swing: 0,
        t_s: 0.0,
        layers: vec![layer(target), layer(target)],
        total_nm: 2.0,
        target_nm: target,
    }
}

fn swing(touchdown: bool) -> SwingMsg {
    SwingMsg {
        swing: 0,
        alpha_tgt_deg: 20.0,
        hip_velocity_rad_s: 1.0,
        knee_velocity_rad_s: 0.0,
        controller: "target".into(),
        outcome: if touchdown {
            Outcome::Touchdown
        } else {
            Outcome::Timeout
        },
        alpha_end_deg: touchdown.then_some(20.5),
        error_deg: touchdown.then_some(0.5),
        duration_s: 0.5,
    }
}

fn json<T: serde::Serialize>(m: &T) -> Value {
    serde_json::to_value(m).unwrap()
}

fn target() -> TargetMsg {
    TargetMsg {
        swing: 0,
        t_s: 0.0,
        terms: TargetTerms {
            phase: Phase::Stop,
            knee_flex_nm: 0.0,
            knee_hold_nm: -2.0,
            knee_stop_nm: -0.25,
            knee_ext_nm: 0.0,
            hip_pd_nm: 2.0,
            hip_comp_nm: -0.5,
            hip_nm: 1.5,
            knee_nm: -2.25,
        },
    }
}

fn disturbance() -> DisturbanceMsg {
    DisturbanceMsg {
        swing: 0,
        t_s: 0.0,
        push_hip_nm: 0.0,
        push_knee_nm: 5.0,
        observed_hip_angle_rad: 0.1,
        observed_knee_angle_rad: 0.2,
        observed_hip_velocity_rad_s: 0.3,
        observed_knee_velocity_rad_s: 0.4,
    }
}

/// Each schema's properties are the fields of the message with every optional field given,
/// its `required` those of the message without them, and it refuses other fields.
#[test]
fn each_schema_lists_exactly_the_fields_the_writer_writes() {
    let cases: [(SchemaDef, Value, Value); 5] = [
        (SCHEMA_STATE, json(&state(0, 0.0)), json(&state(0, 0.0))),
        (SCHEMA_TARGET, json(&target()), json(&target())),
        (
            SCHEMA_DISTURBANCE,
            json(&disturbance()),
            json(&disturbance()),
        ),
        (SCHEMA_GRP, json(&grp(Some(1.0))), json(&grp(None))),
        (SCHEMA_SWING, json(&swing(true)), json(&swing(false))),
    ];
    for (def, full, bare) in cases {
        let schema: Value = serde_json::from_str(def.json).unwrap();
        assert_eq!(keys(&schema["properties"]), keys(&full), "{}", def.name);
        assert_eq!(strings(&schema["required"]), keys(&bare), "{}", def.name);
        assert_eq!(schema["additionalProperties"], false, "{}", def.name);
    }
    let schema: Value = serde_json::from_str(SCHEMA_GRP.json).unwrap();
    let items = &schema["properties"]["layers"]["items"];
    assert_eq!(
        keys(&items["properties"]),
        keys(&serde_json::to_value(layer(Some(0.5))).unwrap())
    );
    assert_eq!(
        strings(&items["required"]),
        keys(&serde_json::to_value(layer(None)).unwrap())
    );
    assert_eq!(items["additionalProperties"], false);
    // The phase is one of the four numbers the writer writes; the outcome one of its names.
    let schema: Value = serde_json::from_str(SCHEMA_TARGET.json).unwrap();
    assert_eq!(
        schema["properties"]["phase"]["enum"],
        serde_json::json!([1.0, 2.0, 3.0, 4.0])
    );
    let schema: Value = serde_json::from_str(SCHEMA_SWING.json).unwrap();
    let outcome = schema["properties"]["outcome"].to_string();
    for o in [Outcome::Touchdown, Outcome::Timeout, Outcome::Diverged] {
        assert!(
            outcome.contains(&format!("\"{}\"", o.as_str())),
            "{outcome}"
        );
    }
}

/// The first message on `topic` of a sample log, with its log time.
fn first(topic: &str) -> (u64, Value) {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(sample(dir.path(), 1)).unwrap();
    let m = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == topic)
        .unwrap();
    (m.log_time, serde_json::from_slice(&m.data).unwrap())
}

fn check(schema: SchemaDef, topic: &str, t: u64, v: Value) -> Result<(), String> {
    let opts = mcap::WriteOptions::new().compression_threads(0);
    let b = raw("json", schema, topic, &[(t, v)], opts);
    match inspect_bytes(Path::new("x.mcap"), &b) {
        Ok(_) => Ok(()),
        Err(e) => {
            assert_eq!(e.damage(), Some(Damage::Content), "{e}");
            Err(e.to_string())
        }
    }
}

/// Asserts the message is refused with a message naming its topic, schema and each of
/// `needles`.
fn refused(schema: SchemaDef, topic: &str, t: u64, v: Value, needles: &[&str]) {
    let e = check(schema, topic, t, v).expect_err("accepted");
    for n in [topic, schema.name].iter().chain(needles) {
        assert!(e.contains(n), "no {n:?} in: {e}");
    }
}

#[test]
fn project_messages_with_unknown_missing_or_mistyped_fields_are_refused() {
    let (t, good) = first(TOPIC_GRP_KNEE);
    let bad = |v: Value, needles: &[&str]| refused(SCHEMA_GRP, TOPIC_GRP_KNEE, t, v, needles);
    check(SCHEMA_GRP, TOPIC_GRP_KNEE, t, good.clone()).unwrap();
    let mut v = good.clone();
    v["extra"] = 1.into();
    bad(v, &["`extra`: unknown field `extra`"]);
    let mut v = good.clone();
    v["layers"][1]["spare"] = 1.into();
    bad(v, &["`layers[1].spare`: unknown field `spare`"]);
    let mut v = good.clone();
    v["layers"][1]
        .as_object_mut()
        .unwrap()
        .remove("responsibility");
    bad(v, &["`layers[1]`", "missing field `responsibility`"]);
    let mut v = good.clone();
    v["layers"][0]["generator_nm"] = "1.5".into();
    bad(v, &["`layers[0].generator_nm`", "invalid type: string"]);
    let mut v = good.clone();
    v["target_nm"] = Value::Null;
    bad(v, &["`target_nm`", "invalid type: null"]);
    let mut v = good;
    v["swing"] = 1.5.into();
    bad(v, &["`swing`", "invalid type: floating point"]);

    let mut v = serde_json::to_value(state(0, 0.0)).unwrap();
    v["t_s"] = (-0.5).into();
    refused(
        SCHEMA_STATE,
        TOPIC_STATE,
        1_000_000_000,
        v,
        &["`t_s`: -0.5 is below the minimum 0"],
    );
}

/// `/swingleg/target` flattens the simulator's terms into the message: errors inside them
/// are named all the same.
#[test]
fn target_messages_name_the_field_inside_the_terms() {
    let (t, good) = first(TOPIC_TARGET);
    check(SCHEMA_TARGET, TOPIC_TARGET, t, good.clone()).unwrap();
    let cases: [(&str, Value, &[&str]); 5] = [
        ("phase", "hold".into(), &["`phase`", "invalid type: string"]),
        ("phase", 2.5.into(), &["`phase`", "phase 2.5 is not one of"]),
        ("knee_ext_nm", Value::Null, &["`knee_ext_nm`", "null"]),
        ("t_s", "0".into(), &["`t_s`", "invalid type: string"]),
        (
            "surplus",
            0.into(),
            &["`surplus`", "unknown field `surplus`"],
        ),
    ];
    for (field, value, needles) in cases {
        let mut v = good.clone();
        v[field] = value;
        refused(SCHEMA_TARGET, TOPIC_TARGET, t, v, needles);
    }
    let mut v = good;
    v.as_object_mut().unwrap().remove("hip_comp_nm");
    refused(
        SCHEMA_TARGET,
        TOPIC_TARGET,
        t,
        v,
        &["missing field `hip_comp_nm`"],
    );
}

#[test]
fn swing_summaries_keep_the_touchdown_rule() {
    let (t, good) = first(TOPIC_SWING);
    assert_eq!(good["outcome"], "touchdown");
    check(SCHEMA_SWING, TOPIC_SWING, t, good.clone()).unwrap();
    let mut v = good.clone();
    v.as_object_mut().unwrap().remove("error_deg");
    refused(
        SCHEMA_SWING,
        TOPIC_SWING,
        t,
        v,
        &["`error_deg` is present exactly when the outcome is touchdown"],
    );
    let mut v = good.clone();
    v["outcome"] = "timeout".into();
    refused(SCHEMA_SWING, TOPIC_SWING, t, v, &["`alpha_end_deg`"]);
    let mut v = good;
    v["outcome"] = "landed".into();
    refused(
        SCHEMA_SWING,
        TOPIC_SWING,
        t,
        v,
        &["`outcome`", "unknown variant `landed`"],
    );
}

/// Foxglove messages are the subset grp writes, within the official schemas' ranges.
#[test]
fn foxglove_messages_are_the_subset_grp_writes() {
    let (t, good) = first(TOPIC_SCENE);
    let scene = |v: Value| check(SCHEMA_SCENE_UPDATE, TOPIC_SCENE, t, v);
    scene(good.clone()).unwrap();
    let mut v = good.clone();
    v["entities"][0]["cubes"] = serde_json::json!([{"size": {"x": 1, "y": 1, "z": 1}}]);
    let e = scene(v).unwrap_err();
    assert!(
        e.contains("`entities[0].cubes[0]`") && e.contains("grp writes this list empty"),
        "{e}"
    );
    let mut v = good.clone();
    v["entities"][0]["lines"][0]["type"] = 7.into();
    let e = scene(v).unwrap_err();
    assert!(
        e.contains("`entities[0].lines[0].type`") && e.contains("line type 7"),
        "{e}"
    );
    let mut v = good;
    v["entities"][0]["spheres"][1]["color"]
        .as_object_mut()
        .unwrap()
        .remove("a");
    let e = scene(v).unwrap_err();
    assert!(
        e.contains("`entities[0].spheres[1].color`") && e.contains("missing field `a`"),
        "{e}"
    );

    let (t, good) = first(TOPIC_TF);
    let tf = |t: u64, v: Value| check(SCHEMA_FRAME_TRANSFORM, TOPIC_TF, t, v);
    tf(t, good.clone()).unwrap();
    let mut v = good.clone();
    v["translation"]["w"] = 0.into();
    let e = tf(t, v).unwrap_err();
    assert!(e.contains("`translation.w`: unknown field `w`"), "{e}");
    // A stamp whose nanoseconds overflow into seconds is out of the official range.
    let mut v = good;
    v["timestamp"] = serde_json::json!({"sec": 0, "nsec": t});
    let e = tf(t, v).unwrap_err();
    assert!(
        e.contains("`timestamp.nsec`") && e.contains("nsec ="),
        "{e}"
    );
}

/// A schema record must be a JSON Schema document; a schema grp does not write (another
/// program's log) is not checked further, its messages need only be JSON.
#[test]
fn schema_records_and_foreign_schemas() {
    let state = serde_json::to_value(state(0, 0.0)).unwrap();
    for (json, needle) in [
        ("{\"type\": ", "is not valid JSON"),
        (
            "[1, 2]",
            "is not a JSON Schema: one is an object or a boolean, this is an array",
        ),
    ] {
        let def = SchemaDef {
            name: "swingleg.State",
            json,
        };
        let e = check(def, TOPIC_STATE, 1_000_000_000, state.clone()).unwrap_err();
        assert!(
            e.contains("schema `swingleg.State`") && e.contains(needle),
            "{e}"
        );
    }
    let other = SchemaDef {
        name: "other.Thing",
        json: "{\"type\": \"object\"}",
    };
    check(
        other,
        "/other",
        1,
        serde_json::json!({"a": [1, {"b": "c"}]}),
    )
    .unwrap();
}
