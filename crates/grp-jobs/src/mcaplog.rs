//! MCAP logs of swings that open in Foxglove, and the checker behind `grp inspect`.
//!
//! # Content
//!
//! Every channel has message encoding `json` and a schema of encoding `jsonschema`:
//!
//! | topic | schema | one per |
//! | --- | --- | --- |
//! | `/swingleg/state` | `swingleg.State` ([`StateMsg`]) | step |
//! | `/swingleg/target` | `swingleg.Target` ([`TargetMsg`]) | step, when the target controller runs or is the reference |
//! | `/swingleg/disturbance` | `swingleg.Disturbance` ([`DisturbanceMsg`]) | step, when the swing is disturbed (push, sensor noise, plant) |
//! | `/grp/hip`, `/grp/knee` | `grp.Joint` ([`GrpMsg`]) | step, with a learned controller |
//! | `/swingleg/swing` | `swingleg.Swing` ([`SwingMsg`]) | swing, at its end |
//! | `/tf` | `foxglove.FrameTransform` | step: world→thigh, thigh→shank |
//! | `/swingleg/scene` | `foxglove.SceneUpdate` | step: the leg, its two masses, the ground |
//!
//! The project's schemas are in `crates/grp-jobs/schemas/`, generated from the message structs
//! by schemars (each lists every field in `required`, except the few documented optional ones,
//! and forbids unknown fields; a test fails when a checked-in file differs from what the
//! structs generate, and `GRP_BLESS=1` on it rewrites them); the Foxglove ones are the official
//! schemas, copied unchanged. [`inspect`] checks a message by reading it into the struct of its
//! schema's name. File metadata records hold e.g. the resolved config (`config`) and the model's
//! hash (`model`).
//!
//! # Time
//!
//! `log_time = publish_time` in ns, `= 1 s + k·span + t_s`, for swing `k` and time `t_s`
//! since the swing began, where `span = t_max + 0.1 s` ([`SwingClock`]). So each swing is a
//! contiguous span of its own and swings never overlap; the 1 s base avoids a zero start time.
//! Messages must be written in time order (the writer refuses to go back), and the `timestamp`
//! of each Foxglove message equals its log time.
//!
//! # Geometry
//!
//! The sim's sagittal plane (x forward, y up) is drawn in Foxglove's x–z plane with z up:
//! sim `(x, y)` ↦ Foxglove `(x, 0, y)`. Frame `thigh` has its origin at the hip and its −z
//! axis along the thigh (hip→knee); frame `shank` has its origin at the knee and its −z axis
//! along the shank (knee→foot). Both rotate about Foxglove's y axis, the plane's normal.
//!
//! # Reliability
//!
//! [`LogWriter`] writes `<path>.tmp-<pid>` in the same directory and moves it onto `path`
//! only in [`LogWriter::finish`], after fsync, never replacing an existing file unless told to
//! ([`LogWriter::replace_existing`]); dropped unfinished, it removes the temporary file. Non-finite numbers are refused ([`LogError::NonFinite`]) since JSON has none.
//! [`inspect`] reads a file as a stream (memory does not grow with its size) and reports any
//! damage as a [`LogError::Damaged`] that says what is wrong and where; it never panics,
//! whatever the bytes.
//!
//! ```no_run
//! use grp_jobs::mcaplog::{LogWriter, StateMsg};
//! # fn main() -> Result<(), grp_jobs::mcaplog::LogError> {
//! let mut log = LogWriter::create(std::path::Path::new("out.mcap"))?;
//! # let state: StateMsg = todo!();
//! log.state(&state)?;
//! log.finish()?;
//! let report = grp_jobs::mcaplog::inspect(std::path::Path::new("out.mcap"))?;
//! println!("{report}");
//! # Ok(())
//! # }
//! ```

use std::path::PathBuf;

mod bounds;
mod inspect;
mod messages;
mod sample;
mod writer;

#[cfg(test)]
mod tests;

pub use inspect::{
    InspectReport, MAGIC, MAX_RECORD_BYTES, MessageSink, SHORT_HASH_DIGITS, SwingSpan, TopicStats,
    inspect, inspect_bytes, inspect_bytes_with, inspect_with, short_controller,
};
pub use messages::*;
pub use sample::{SAMPLE_DT_S, sample_pose, write_sample};
pub use writer::{BackgroundLog, LogWriter, SwingClock, SwingEncoder, ZSTD_LEVEL};

/// Topic of [`StateMsg`].
pub const TOPIC_STATE: &str = "/swingleg/state";
/// Topic of [`TargetMsg`].
pub const TOPIC_TARGET: &str = "/swingleg/target";
/// Topic of [`DisturbanceMsg`].
pub const TOPIC_DISTURBANCE: &str = "/swingleg/disturbance";
/// Topic of [`GrpMsg`] for the hip.
pub const TOPIC_GRP_HIP: &str = "/grp/hip";
/// Topic of [`GrpMsg`] for the knee.
pub const TOPIC_GRP_KNEE: &str = "/grp/knee";
/// Topic of [`SwingMsg`].
pub const TOPIC_SWING: &str = "/swingleg/swing";
/// Topic of the `foxglove.FrameTransform` messages.
pub const TOPIC_TF: &str = "/tf";
/// Topic of the `foxglove.SceneUpdate` messages.
pub const TOPIC_SCENE: &str = "/swingleg/scene";

/// Id of the one scene entity, reused every tick so that each update replaces the last.
pub const SCENE_ENTITY_ID: &str = "leg";
/// Root frame of `/tf` and of the scene.
pub const FRAME_WORLD: &str = "world";
/// Frame attached to the thigh, origin at the hip.
pub const FRAME_THIGH: &str = "thigh";
/// Frame attached to the shank, origin at the knee.
pub const FRAME_SHANK: &str = "shank";

/// A channel's schema: its name and JSON Schema text.
#[derive(Debug, Clone, Copy)]
pub struct SchemaDef {
    /// Schema name, e.g. `swingleg.State` or `foxglove.FrameTransform`.
    pub name: &'static str,
    /// The JSON Schema document.
    pub json: &'static str,
}

/// Schema of `/swingleg/state`.
pub const SCHEMA_STATE: SchemaDef = SchemaDef {
    name: "swingleg.State",
    json: include_str!("../schemas/swingleg.State.json"),
};
/// Schema of `/swingleg/target`.
pub const SCHEMA_TARGET: SchemaDef = SchemaDef {
    name: "swingleg.Target",
    json: include_str!("../schemas/swingleg.Target.json"),
};
/// Schema of `/swingleg/disturbance`.
pub const SCHEMA_DISTURBANCE: SchemaDef = SchemaDef {
    name: "swingleg.Disturbance",
    json: include_str!("../schemas/swingleg.Disturbance.json"),
};
/// Schema of `/grp/hip` and `/grp/knee`.
pub const SCHEMA_GRP: SchemaDef = SchemaDef {
    name: "grp.Joint",
    json: include_str!("../schemas/grp.Joint.json"),
};
/// Schema of `/swingleg/swing`.
pub const SCHEMA_SWING: SchemaDef = SchemaDef {
    name: "swingleg.Swing",
    json: include_str!("../schemas/swingleg.Swing.json"),
};
/// Official Foxglove schema of `/tf`.
pub const SCHEMA_FRAME_TRANSFORM: SchemaDef = SchemaDef {
    name: "foxglove.FrameTransform",
    json: include_str!("../schemas/foxglove/FrameTransform.json"),
};
/// Official Foxglove schema of `/swingleg/scene`.
pub const SCHEMA_SCENE_UPDATE: SchemaDef = SchemaDef {
    name: "foxglove.SceneUpdate",
    json: include_str!("../schemas/foxglove/SceneUpdate.json"),
};

/// Every topic the writer produces with its schema, in a fixed order.
pub const CHANNELS: [(&str, SchemaDef); 8] = [
    (TOPIC_STATE, SCHEMA_STATE),
    (TOPIC_TARGET, SCHEMA_TARGET),
    (TOPIC_DISTURBANCE, SCHEMA_DISTURBANCE),
    (TOPIC_GRP_HIP, SCHEMA_GRP),
    (TOPIC_GRP_KNEE, SCHEMA_GRP),
    (TOPIC_SWING, SCHEMA_SWING),
    (TOPIC_TF, SCHEMA_FRAME_TRANSFORM),
    (TOPIC_SCENE, SCHEMA_SCENE_UPDATE),
];

/// What kind of damage [`inspect`] found; lets the CLI choose an exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Damage {
    /// The file has no bytes.
    Empty,
    /// The file does not start with the MCAP magic: it is not an MCAP file.
    NotMcap,
    /// The file ends early (no footer or end magic, or a record runs past the end).
    Truncated,
    /// A CRC (data section, chunk or summary) does not match the bytes.
    Crc,
    /// A record cannot be parsed, is out of place, or cannot be decompressed.
    Corrupt,
    /// The summary, statistics or an index disagrees with the data.
    Index,
    /// A channel, schema or message breaks the project's conventions (encodings, JSON,
    /// schema, time order, swing spans).
    Content,
}

/// Errors of writing and inspecting logs. Each message names the file, channel or field and
/// says what to do.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// A file system operation failed.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What was being done, e.g. "create".
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file to inspect could not be read, or is past its size cap.
    #[error(transparent)]
    Input(#[from] crate::input::InputError),
    /// The complete log could not be moved onto its final path.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// The MCAP writer failed.
    #[error("writing MCAP {}: {source}", path.display())]
    Mcap {
        /// The file being written (its final path).
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: mcap::McapError,
    },
    /// A value to be logged is NaN or infinite; JSON cannot hold it.
    #[error(
        "{channel}: field `{field}` is NaN or infinite; refusing to log it (JSON has no such \
         numbers): stop the swing as diverged before logging"
    )]
    NonFinite {
        /// The topic.
        channel: &'static str,
        /// The field (a path such as `layers[1].responsibility`).
        field: String,
    },
    /// A message's time is outside its swing's span or before the previous message.
    #[error("{channel}: {problem}")]
    Time {
        /// The topic.
        channel: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// A message is inconsistent in itself (e.g. a swing summary with `error_deg` but no
    /// touchdown).
    #[error("{channel}: {problem}")]
    Invalid {
        /// The topic.
        channel: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// A file given to [`inspect`] is damaged or breaks the conventions.
    #[error("{}: {problem}", path.display())]
    Damaged {
        /// The file.
        path: PathBuf,
        /// The kind of damage.
        kind: Damage,
        /// What is wrong and where, and what to do.
        problem: String,
    },
}

impl LogError {
    /// The kind of damage, for a [`LogError::Damaged`].
    pub fn damage(&self) -> Option<Damage> {
        match self {
            LogError::Damaged { kind, .. } => Some(*kind),
            _ => None,
        }
    }
}
