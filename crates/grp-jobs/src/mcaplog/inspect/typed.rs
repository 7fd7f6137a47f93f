//! Each message read into the type grp writes under its schema's name (`swingleg.State` into
//! [`StateMsg`], `foxglove.SceneUpdate` into [`SceneUpdate`], …): a field unknown to the type,
//! a missing field or a value of the wrong type is refused, naming the field's path
//! (`layers[1].responsibility`). The project's schema files, which grp writes as the schema
//! records, are generated from the same types, so the check and the schemas cannot drift apart;
//! the few constraints a type does not carry (times at or above 0, the touchdown fields) are
//! checked here, as the schemas state them. The schema record in the file is not compared with
//! grp's (a log of an earlier grp, whose schema text differs, is read the same); messages whose
//! schema grp does not write (another program's log) are only required to be JSON.

use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::mcaplog::{
    DisturbanceMsg, FoxgloveTime, FrameTransform, GrpMsg, SCHEMA_DISTURBANCE,
    SCHEMA_FRAME_TRANSFORM, SCHEMA_GRP, SCHEMA_SCENE_UPDATE, SCHEMA_STATE, SCHEMA_SWING,
    SCHEMA_TARGET, SceneUpdate, StateMsg, SwingMsg, TargetMsg, TargetTermsDef,
};

/// What the check of one message hands on to the checks that follow it.
pub(super) enum Typed {
    /// A swing summary, for the report.
    Swing(SwingMsg),
    /// The message's Foxglove timestamps, each of which must equal its log time.
    Stamps(Vec<FoxgloveTime>),
    /// Nothing further: a project message other than a swing summary, or a schema grp does
    /// not write.
    Done,
}

/// Reads `value`, a message whose channel has the schema `schema`, into grp's type of that
/// name; on failure, what is wrong and at which field.
pub(super) fn check(schema: &str, value: &Value) -> Result<Typed, String> {
    match schema {
        s if s == SCHEMA_STATE.name => {
            let m: StateMsg = read(value)?;
            at_least_zero("t_s", m.t_s)?;
        }
        s if s == SCHEMA_TARGET.name => {
            target_terms(value)?;
            let m: TargetMsg = read(value)?;
            at_least_zero("t_s", m.t_s)?;
        }
        s if s == SCHEMA_DISTURBANCE.name => {
            let m: DisturbanceMsg = read(value)?;
            at_least_zero("t_s", m.t_s)?;
        }
        s if s == SCHEMA_GRP.name => {
            let m: GrpMsg = read(value)?;
            at_least_zero("t_s", m.t_s)?;
        }
        s if s == SCHEMA_SWING.name => {
            let m: SwingMsg = read(value)?;
            at_least_zero("duration_s", m.duration_s)?;
            if let Some(field) = m.misplaced_touchdown_field() {
                return Err(format!(
                    "`{field}` is present exactly when the outcome is touchdown (outcome: {})",
                    m.outcome
                ));
            }
            return Ok(Typed::Swing(m));
        }
        s if s == SCHEMA_FRAME_TRANSFORM.name => {
            let m: FrameTransform = read(value)?;
            return Ok(Typed::Stamps(vec![m.timestamp]));
        }
        s if s == SCHEMA_SCENE_UPDATE.name => {
            let m: SceneUpdate = read(value)?;
            return Ok(Typed::Stamps(
                m.entities.iter().map(|e| e.timestamp).collect(),
            ));
        }
        _ => {}
    }
    Ok(Typed::Done)
}

/// `value` as a `T`, or the path of the offending field and what is wrong with it.
fn read<T: DeserializeOwned>(value: &Value) -> Result<T, String> {
    serde_path_to_error::deserialize(value).map_err(|e| located(&e.path().to_string(), e.inner()))
}

fn located(path: &str, e: &serde_json::Error) -> String {
    if path == "." {
        format!("(top level): {e}")
    } else {
        format!("`{path}`: {e}")
    }
}

/// The target controller's terms, which [`TargetMsg`] flattens into the message, read on
/// their own: serde reads flattened fields from a buffer, which loses the path of an error
/// inside them, so a wrong `phase` would not be named. Unknown fields are left to the read of
/// the whole message.
fn target_terms(value: &Value) -> Result<(), String> {
    let Value::Object(map) = value else {
        // Not an object: the read of the whole message says so.
        return Ok(());
    };
    let mut terms = map.clone();
    terms.remove("swing");
    terms.remove("t_s");
    let terms = Value::Object(terms);
    let mut track = serde_path_to_error::Track::new();
    TargetTermsDef::deserialize(serde_path_to_error::Deserializer::new(&terms, &mut track))
        .map(drop)
        .map_err(|e| located(&track.path().to_string(), &e))
}

/// The schemas' `minimum: 0` of a time.
fn at_least_zero(field: &str, v: f64) -> Result<(), String> {
    if v < 0.0 {
        return Err(format!("`{field}`: {v} is below the minimum 0"));
    }
    Ok(())
}
