//! Message bodies: the project's channels and the few Foxglove well-known types it uses.
//!
//! The project's schemas (`crates/grp-jobs/schemas/swingleg.*.json`, `grp.Joint.json`) are
//! generated from these structs by schemars, their doc comments becoming the descriptions (a
//! test fails when a checked-in file differs from what the structs generate). The Foxglove
//! structs are the subset of the official schemas that grp writes. Every message struct, and
//! each struct inside one, refuses unknown fields when read, as `grp inspect` reads each
//! message; optional fields are omitted, never `null`, and a `null` is refused.

use schemars::JsonSchema;
use serde::{Deserialize, Deserializer, Serialize};

/// Swing-leg state at the start of one integration step, and the torques the controller
/// commanded for it (a push added to them is on `/swingleg/disturbance`), on
/// `/swingleg/state`. Angles in rad, velocities in rad/s, positions in m (sim frame: x
/// forward, y up), torques in N·m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "swingleg.State")]
pub struct StateMsg {
    /// Index of the swing in this file; each swing occupies its own contiguous span of log
    /// time.
    pub swing: u32,
    /// Time since the swing began (s).
    #[schemars(range(min = 0))]
    pub t_s: f64,
    /// Hip (thigh) angle (rad).
    pub hip_angle_rad: f64,
    /// Knee angle (rad).
    pub knee_angle_rad: f64,
    /// Hip angular velocity (rad/s).
    pub hip_velocity_rad_s: f64,
    /// Knee angular velocity (rad/s).
    pub knee_velocity_rad_s: f64,
    /// Leg angle: direction of the hip→foot line (rad).
    pub leg_angle_rad: f64,
    /// Hip→foot distance (m).
    pub leg_length_m: f64,
    /// Foot x, forward (m).
    pub foot_x_m: f64,
    /// Foot y, up (m).
    pub foot_y_m: f64,
    /// Controller phase variable; 0 when the controller has none.
    pub phase: f64,
    /// Hip torque the controller commanded (N·m); a push added to it during the step is on
    /// `/swingleg/disturbance`.
    pub hip_torque_nm: f64,
    /// Knee torque the controller commanded (N·m); a push added to it during the step is on
    /// `/swingleg/disturbance`.
    pub knee_torque_nm: f64,
}

/// What disturbed one step of a disturbed swing, on `/swingleg/disturbance` (one per step,
/// only for swings with a push, sensor noise or a changed plant): the push torque added to
/// the commanded torque during the step, and the state the controller saw at its start (with
/// the sensor noise; without noise, the true state, as on `/swingleg/state`). Angles in rad,
/// velocities in rad/s, torques in N·m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "swingleg.Disturbance")]
pub struct DisturbanceMsg {
    /// Index of the swing in this file; each swing occupies its own contiguous span of log
    /// time.
    pub swing: u32,
    /// Time since the swing began (s).
    #[schemars(range(min = 0))]
    pub t_s: f64,
    /// Push torque added to the commanded hip torque during this step (N·m); 0 outside the
    /// push.
    pub push_hip_nm: f64,
    /// Push torque added to the commanded knee torque during this step (N·m); 0 outside the
    /// push.
    pub push_knee_nm: f64,
    /// Hip (thigh) angle the controller saw (rad).
    pub observed_hip_angle_rad: f64,
    /// Knee angle the controller saw (rad).
    pub observed_knee_angle_rad: f64,
    /// Hip angular velocity the controller saw (rad/s).
    pub observed_hip_velocity_rad_s: f64,
    /// Knee angular velocity the controller saw (rad/s).
    pub observed_knee_velocity_rad_s: f64,
}

/// The target (brain) controller's torques and each of their terms (N·m), and its phase, on
/// `/swingleg/target` when the target controller runs or is the reference: the simulator's
/// own `TargetTerms`, written after the swing and time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "swingleg.Target")]
pub struct TargetMsg {
    /// Index of the swing in this file; each swing occupies its own contiguous span of log
    /// time.
    pub swing: u32,
    /// Time since the swing began (s).
    #[schemars(range(min = 0))]
    pub t_s: f64,
    /// The controller's torques and each of their terms (N·m), and its phase.
    #[serde(flatten, with = "TargetTermsDef")]
    pub terms: TargetTerms,
}

pub use swingleg_sim::{Phase, TargetTerms};

/// How [`TargetTerms`] is written on `/swingleg/target`: its fields under the schema's names
/// and in its order, the phase as its number (1.0–4.0). A `serde(remote)` definition: the
/// compiler checks it field for field against the simulator's type, so the two cannot drift.
#[derive(Serialize, Deserialize, JsonSchema)]
#[serde(remote = "TargetTerms")]
pub struct TargetTermsDef {
    /// Controller phase: 1 flex, 2 hold, 3 stop, 4 extend.
    #[serde(serialize_with = "phase_number", deserialize_with = "phase_of_number")]
    #[schemars(schema_with = "phase_schema")]
    pub phase: Phase,
    /// Total hip torque (N·m).
    #[serde(rename = "hip_torque_nm")]
    pub hip_nm: f64,
    /// Total knee torque (N·m).
    #[serde(rename = "knee_torque_nm")]
    pub knee_nm: f64,
    /// Knee flexion term (N·m).
    pub knee_flex_nm: f64,
    /// Knee hold term (N·m).
    pub knee_hold_nm: f64,
    /// Knee stop term (N·m).
    pub knee_stop_nm: f64,
    /// Knee extension term (N·m).
    pub knee_ext_nm: f64,
    /// Hip PD term (N·m).
    pub hip_pd_nm: f64,
    /// Hip compensation term (N·m).
    pub hip_comp_nm: f64,
}

fn phase_number<S: serde::Serializer>(p: &Phase, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(f64::from(p.as_u8()))
}

/// Every phase, in order.
const PHASES: [Phase; 4] = [Phase::Flex, Phase::Hold, Phase::Stop, Phase::Extend];

fn phase_of_number<'de, D: Deserializer<'de>>(d: D) -> Result<Phase, D::Error> {
    let v = f64::deserialize(d)?;
    PHASES
        .into_iter()
        .find(|p| f64::from(p.as_u8()) == v)
        .ok_or_else(|| serde::de::Error::custom(format!("phase {v} is not one of 1, 2, 3, 4")))
}

fn phase_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
    let numbers: Vec<f64> = PHASES.iter().map(|p| f64::from(p.as_u8())).collect();
    schemars::json_schema!({ "type": "number", "enum": numbers })
}

/// An optional number: absent is `None`, `null` is refused (the writer never writes one: it
/// leaves the field out).
fn some_number<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    f64::deserialize(d).map(Some)
}

/// One GRP layer k.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "grp.Layer")]
pub struct LayerMsg {
    /// Generator output G^k (N·m).
    pub generator_nm: f64,
    /// Responsibility π^k.
    pub responsibility: f64,
    /// Reference responsibility r_RP^k; omitted when no reference exists.
    #[serde(
        default,
        deserialize_with = "some_number",
        skip_serializing_if = "Option::is_none"
    )]
    #[schemars(with = "f64")]
    pub reference_responsibility: Option<f64>,
}

/// One joint's GRP output per step, on `/grp/hip` and `/grp/knee`: each layer's generator
/// G^k, responsibility π^k (and r_RP^k when a reference exists), and the total torque (N·m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "grp.Joint")]
pub struct GrpMsg {
    /// Index of the swing in this file; each swing occupies its own contiguous span of log
    /// time.
    pub swing: u32,
    /// Time since the swing began (s).
    #[schemars(range(min = 0))]
    pub t_s: f64,
    /// Layers k = 1..M, in order.
    pub layers: Vec<LayerMsg>,
    /// Total torque of this joint (N·m).
    pub total_nm: f64,
    /// Target controller's torque for this joint (N·m); omitted when no reference exists.
    #[serde(
        default,
        deserialize_with = "some_number",
        skip_serializing_if = "Option::is_none"
    )]
    #[schemars(with = "f64")]
    pub target_nm: Option<f64>,
}

/// Which joint a [`GrpMsg`] belongs to: the jobs' own [`crate::jobs::Joint`], one type for
/// the models and the logs.
pub use crate::jobs::Joint;

impl Joint {
    /// The joint's topic: `/grp/hip` or `/grp/knee`.
    pub fn topic(self) -> &'static str {
        match self {
            Joint::Hip => super::TOPIC_GRP_HIP,
            Joint::Knee => super::TOPIC_GRP_KNEE,
        }
    }
}

/// How a swing ended: the simulator's own type, written as `touchdown`, `timeout` or
/// `diverged`.
pub use swingleg_sim::Outcome;

/// One message per swing on `/swingleg/swing`, at its end: initial conditions, controller and
/// outcome. `alpha_end_deg` and `error_deg` are present exactly when the outcome is touchdown.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(
    title = "swingleg.Swing",
    extend("oneOf" = [
        {
            "properties": { "outcome": { "const": "touchdown" } },
            "required": ["alpha_end_deg", "error_deg"]
        },
        {
            "properties": {
                "outcome": { "enum": ["timeout", "diverged"] },
                "alpha_end_deg": false,
                "error_deg": false
            }
        }
    ])
)]
pub struct SwingMsg {
    /// Index of the swing in this file; each swing occupies its own contiguous span of log
    /// time.
    pub swing: u32,
    /// Target leg angle at touchdown (deg).
    pub alpha_tgt_deg: f64,
    /// Initial hip angular velocity (rad/s).
    pub hip_velocity_rad_s: f64,
    /// Initial knee angular velocity (rad/s).
    pub knee_velocity_rad_s: f64,
    /// Controller that ran: "target" or the learned model's name.
    pub controller: String,
    /// How the swing ended.
    pub outcome: Outcome,
    /// Leg angle at touchdown (deg); only with outcome touchdown.
    #[serde(
        default,
        deserialize_with = "some_number",
        skip_serializing_if = "Option::is_none"
    )]
    #[schemars(with = "f64")]
    pub alpha_end_deg: Option<f64>,
    /// alpha_end_deg − alpha_tgt_deg (deg); only with outcome touchdown.
    #[serde(
        default,
        deserialize_with = "some_number",
        skip_serializing_if = "Option::is_none"
    )]
    #[schemars(with = "f64")]
    pub error_deg: Option<f64>,
    /// Swing duration (s); the message is logged at this time of the swing.
    #[schemars(range(min = 0))]
    pub duration_s: f64,
}

impl SwingMsg {
    /// `alpha_end_deg` or `error_deg` when it is given without a touchdown or missing with
    /// one (both are present exactly when the outcome is touchdown); `None` when both are
    /// where they belong.
    pub fn misplaced_touchdown_field(&self) -> Option<&'static str> {
        let touchdown = self.outcome == Outcome::Touchdown;
        [
            ("alpha_end_deg", self.alpha_end_deg),
            ("error_deg", self.error_deg),
        ]
        .into_iter()
        .find(|(_, v)| v.is_some() != touchdown)
        .map(|(field, _)| field)
    }
}

/// A point in the sim's sagittal plane (m): x forward, y up.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point2 {
    /// Forward (m).
    pub x: f64,
    /// Up (m).
    pub y: f64,
}

impl Point2 {
    /// A point from its coordinates (m).
    pub fn new(x: f64, y: f64) -> Self {
        Point2 { x, y }
    }
}

/// The leg's geometry at one instant, in the sim frame (x forward, y up, m), for `/tf` and
/// `/swingleg/scene`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegPose {
    /// Hip joint.
    pub hip: Point2,
    /// Knee joint.
    pub knee: Point2,
    /// Foot (end of the shank).
    pub foot: Point2,
    /// Thigh's point mass (drawn as a sphere).
    pub thigh_mass: Point2,
    /// Shank's point mass (drawn as a sphere).
    pub shank_mass: Point2,
    /// Height of the ground line (m).
    pub ground_y: f64,
}

// ---- Foxglove well-known types: the subset of the official schemas grp writes ----
//
// Read with unknown fields refused, and with the official schemas' ranges (nanoseconds below
// 10⁹, the three line types): `grp inspect` checks a `/tf` or `/swingleg/scene` message by
// reading it into these structs.

/// Nanoseconds of a Foxglove time or duration: 0..=999 999 999, as the official schemas say.
fn nanos<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let n = u32::deserialize(d)?;
    if n > 999_999_999 {
        return Err(serde::de::Error::custom(format!(
            "nsec = {n} is not below 1 000 000 000"
        )));
    }
    Ok(n)
}

/// Foxglove `time`: seconds and nanoseconds since the epoch (here: since the log's origin).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoxgloveTime {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds, 0..=999 999 999.
    #[serde(deserialize_with = "nanos")]
    pub nsec: u32,
}

impl FoxgloveTime {
    /// Splits a nanosecond log time.
    pub fn from_ns(ns: u64) -> Self {
        FoxgloveTime {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// Foxglove `duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoxgloveDuration {
    /// Whole seconds.
    pub sec: i64,
    /// Nanoseconds, 0..=999 999 999.
    #[serde(deserialize_with = "nanos")]
    pub nsec: u32,
}

/// `foxglove.Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quaternion {
    /// x value.
    pub x: f64,
    /// y value.
    pub y: f64,
    /// z value.
    pub z: f64,
    /// w value.
    pub w: f64,
}

impl Quaternion {
    /// The identity rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// A rotation by `angle_rad` about Foxglove's +y axis, the normal of the x–z plane in
    /// which the leg is drawn.
    pub fn about_y(angle_rad: f64) -> Self {
        let half = 0.5 * angle_rad;
        Quaternion {
            x: 0.0,
            y: half.sin(),
            z: 0.0,
            w: half.cos(),
        }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose {
        position: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        orientation: Quaternion::IDENTITY,
    };
}

/// `foxglove.Color`, components in 0..=1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (opacity).
    pub a: f64,
}

/// `foxglove.FrameTransform` (on `/tf`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameTransform {
    /// Equal to the message's log time.
    pub timestamp: FoxgloveTime,
    /// Parent frame.
    pub parent_frame_id: String,
    /// Child frame.
    pub child_frame_id: String,
    /// The child origin in the parent frame (m).
    pub translation: Vector3,
    /// The child orientation in the parent frame.
    pub rotation: Quaternion,
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.SpherePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameters along each axis (m).
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.LineType` values.
pub mod line_type {
    /// Connected segments 0-1, 1-2, …
    pub const LINE_STRIP: u8 = 0;
    /// Closed polygon.
    pub const LINE_LOOP: u8 = 1;
    /// Separate segments 0-1, 2-3, …
    pub const LINE_LIST: u8 = 2;
}

fn known_line_type<'de, D: Deserializer<'de>>(d: D) -> Result<u8, D::Error> {
    let t = u8::deserialize(d)?;
    if t > line_type::LINE_LIST {
        return Err(serde::de::Error::custom(format!(
            "line type {t} is not one of 0 (LINE_STRIP), 1 (LINE_LOOP), 2 (LINE_LIST)"
        )));
    }
    Ok(t)
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinePrimitive {
    /// One of [`line_type`].
    #[serde(rename = "type", deserialize_with = "known_line_type")]
    pub line_type: u8,
    /// Origin of the points.
    pub pose: Pose,
    /// Line thickness (m, or pixels when `scale_invariant`).
    pub thickness: f64,
    /// Whether `thickness` is in screen pixels.
    pub scale_invariant: bool,
    /// Vertices.
    pub points: Vec<Vector3>,
    /// Colour of the whole line (when `colors` is empty).
    pub color: Color,
    /// Per-vertex colours (empty: use `color`).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: no indexing).
    pub indices: Vec<u32>,
}

/// An element of a list grp always writes empty (the primitive kinds it does not draw, scene
/// deletions): there is none, and reading one is an error saying so.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Undrawn {}

impl Serialize for Undrawn {
    fn serialize<S: serde::Serializer>(&self, _: S) -> Result<S::Ok, S::Error> {
        match *self {}
    }
}

impl<'de> Deserialize<'de> for Undrawn {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        serde::de::IgnoredAny::deserialize(d)?;
        Err(serde::de::Error::custom(
            "grp writes this list empty (it draws no such primitive and deletes no entity)",
        ))
    }
}

/// `foxglove.SceneEntity`. Primitive kinds this project does not draw are kept as always-empty
/// arrays (the official schema requires them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneEntity {
    /// Equal to the message's log time.
    pub timestamp: FoxgloveTime,
    /// Frame of reference.
    pub frame_id: String,
    /// Identifier; an entity replaces the previous one with the same id.
    pub id: String,
    /// Zero: visible until replaced.
    pub lifetime: FoxgloveDuration,
    /// Whether the entity follows `frame_id` as it moves.
    pub frame_locked: bool,
    /// User metadata.
    pub metadata: Vec<KeyValuePair>,
    /// Arrows (unused, empty).
    pub arrows: Vec<Undrawn>,
    /// Cubes (unused, empty).
    pub cubes: Vec<Undrawn>,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinders (unused, empty).
    pub cylinders: Vec<Undrawn>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Triangles (unused, empty).
    pub triangles: Vec<Undrawn>,
    /// Texts (unused, empty).
    pub texts: Vec<Undrawn>,
    /// Models (unused, empty).
    pub models: Vec<Undrawn>,
}

/// `foxglove.SceneUpdate` (on `/swingleg/scene`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneUpdate {
    /// Deletions (unused, empty).
    pub deletions: Vec<Undrawn>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}
