//! [`SwingEncoder`]: one swing's messages encoded in memory, so that swings can be encoded in
//! parallel and written in order by one [`LogWriter`](super::LogWriter).

use super::*;

/// Messages serialised ahead of writing, by any thread (serialising is most of the cost of a
/// log; [`crate::logs`] encodes swings in parallel and writes them in order). The message
/// methods check what [`LogWriter`]'s do except the order, which
/// [`LogWriter::write_encoded`] checks.
#[derive(Debug, Clone)]
pub struct SwingEncoder {
    clock: SwingClock,
    pub(super) data: Vec<u8>,
    /// (topic, log time, end of its bytes in `data`), in order.
    pub(super) messages: Vec<(&'static str, u64, usize)>,
}

impl SwingEncoder {
    /// An empty encoder placing messages with `clock`.
    pub fn new(clock: SwingClock) -> Self {
        SwingEncoder {
            clock,
            data: Vec::new(),
            messages: Vec::new(),
        }
    }

    /// Bytes of message data encoded so far.
    pub fn bytes(&self) -> usize {
        self.data.len()
    }

    /// Messages encoded so far.
    pub fn len(&self) -> usize {
        self.messages.len()
    }

    /// Whether no message was encoded.
    pub fn is_empty(&self) -> bool {
        self.messages.is_empty()
    }

    /// The log time of (`swing`, `t_s`) on `channel`, refusing times outside the swing's span
    /// (the order of messages is checked when they are written).
    fn stamp(&self, channel: &'static str, swing: u32, t_s: f64) -> Result<u64, LogError> {
        if !t_s.is_finite() {
            return Err(LogError::NonFinite {
                channel,
                field: "t_s".into(),
            });
        }
        let t = self
            .clock
            .log_time_ns(swing, t_s)
            .ok_or_else(|| LogError::Time {
                channel,
                problem: format!(
                    "swing {swing}: t_s = {t_s} s is outside [0, t_max_s = {} s]; create the \
                     writer with a SwingClock whose t_max_s covers the longest swing",
                    self.clock.t_max_s()
                ),
            })?;
        Ok(t)
    }

    fn write_msg<T: Serialize>(
        &mut self,
        topic: &'static str,
        swing: u32,
        t_s: f64,
        msg: &T,
    ) -> Result<(), LogError> {
        let t = self.stamp(topic, swing, t_s)?;
        self.push(topic, t, msg)
    }

    fn push<T: Serialize>(
        &mut self,
        topic: &'static str,
        log_time: u64,
        msg: &T,
    ) -> Result<(), LogError> {
        append_json(topic, msg, &mut self.data)?;
        self.messages.push((topic, log_time, self.data.len()));
        Ok(())
    }

    /// Logs one step's state on `/swingleg/state`.
    pub fn state(&mut self, msg: &StateMsg) -> Result<(), LogError> {
        self.write_msg(TOPIC_STATE, msg.swing, msg.t_s, msg)
    }

    /// Logs one step of the target controller on `/swingleg/target`.
    pub fn target(&mut self, msg: &TargetMsg) -> Result<(), LogError> {
        self.write_msg(TOPIC_TARGET, msg.swing, msg.t_s, msg)
    }

    /// Logs what disturbed one step on `/swingleg/disturbance`.
    pub fn disturbance(&mut self, msg: &DisturbanceMsg) -> Result<(), LogError> {
        self.write_msg(TOPIC_DISTURBANCE, msg.swing, msg.t_s, msg)
    }

    /// Logs one step of a joint's GRP output on `/grp/hip` or `/grp/knee`.
    pub fn grp(&mut self, joint: Joint, msg: &GrpMsg) -> Result<(), LogError> {
        self.write_msg(joint.topic(), msg.swing, msg.t_s, msg)
    }

    /// Logs a swing's summary on `/swingleg/swing`, at `t_s = duration_s` of that swing.
    /// `alpha_end_deg` and `error_deg` must be given exactly when the outcome is touchdown.
    pub fn swing(&mut self, msg: &SwingMsg) -> Result<(), LogError> {
        if let Some(field) = msg.misplaced_touchdown_field() {
            return Err(LogError::Invalid {
                channel: TOPIC_SWING,
                problem: format!(
                    "swing {}: `{field}` must be given exactly when the outcome is touchdown \
                     (outcome: {})",
                    msg.swing, msg.outcome
                ),
            });
        }
        self.write_msg(TOPIC_SWING, msg.swing, msg.duration_s, msg)
    }

    /// Logs the leg's pose: two `foxglove.FrameTransform`s on `/tf` (world→thigh at the hip,
    /// thigh→shank at the knee) and a `foxglove.SceneUpdate` on `/swingleg/scene` (entity
    /// [`SCENE_ENTITY_ID`] in frame `world`: the leg as a line strip hip→knee→foot, spheres at
    /// the two masses, the ground line at `ground_y`).
    pub fn leg(&mut self, swing: u32, t_s: f64, pose: &LegPose) -> Result<(), LogError> {
        let points = [
            ("hip", pose.hip),
            ("knee", pose.knee),
            ("foot", pose.foot),
            ("thigh_mass", pose.thigh_mass),
            ("shank_mass", pose.shank_mass),
        ];
        for (name, p) in points {
            for (axis, v) in [("x", p.x), ("y", p.y)] {
                if !v.is_finite() {
                    return Err(LogError::NonFinite {
                        channel: TOPIC_TF,
                        field: format!("pose.{name}.{axis}"),
                    });
                }
            }
        }
        if !pose.ground_y.is_finite() {
            return Err(LogError::NonFinite {
                channel: TOPIC_SCENE,
                field: "pose.ground_y".into(),
            });
        }
        let t = self.stamp(TOPIC_TF, swing, t_s)?;
        let timestamp = FoxgloveTime::from_ns(t);

        let thigh = Point2::new(pose.knee.x - pose.hip.x, pose.knee.y - pose.hip.y);
        let shank = Point2::new(pose.foot.x - pose.knee.x, pose.foot.y - pose.knee.y);
        let thigh_pitch = pitch_of(thigh);
        let shank_pitch = pitch_of(shank);
        let world_thigh = FrameTransform {
            timestamp,
            parent_frame_id: FRAME_WORLD.into(),
            child_frame_id: FRAME_THIGH.into(),
            translation: to_foxglove(pose.hip),
            rotation: Quaternion::about_y(thigh_pitch),
        };
        let thigh_shank = FrameTransform {
            timestamp,
            parent_frame_id: FRAME_THIGH.into(),
            child_frame_id: FRAME_SHANK.into(),
            translation: Vector3 {
                x: 0.0,
                y: 0.0,
                z: -thigh.x.hypot(thigh.y),
            },
            rotation: Quaternion::about_y(wrap_angle(shank_pitch - thigh_pitch)),
        };

        let sphere = |p: Point2| SpherePrimitive {
            pose: Pose {
                position: to_foxglove(p),
                orientation: Quaternion::IDENTITY,
            },
            size: Vector3 {
                x: MASS_DIAMETER_M,
                y: MASS_DIAMETER_M,
                z: MASS_DIAMETER_M,
            },
            color: MASS_COLOR,
        };
        let line = |line_type, thickness, points: Vec<Vector3>, color| LinePrimitive {
            line_type,
            pose: Pose::IDENTITY,
            thickness,
            scale_invariant: false,
            points,
            color,
            colors: Vec::new(),
            indices: Vec::new(),
        };
        let ground = |x: f64| {
            to_foxglove(Point2::new(
                pose.hip.x + x * GROUND_HALF_WIDTH_M,
                pose.ground_y,
            ))
        };
        let scene = SceneUpdate {
            deletions: Vec::new(),
            entities: vec![SceneEntity {
                timestamp,
                frame_id: FRAME_WORLD.into(),
                id: SCENE_ENTITY_ID.into(),
                lifetime: FoxgloveDuration::default(),
                frame_locked: false,
                metadata: vec![KeyValuePair {
                    key: "swing".into(),
                    value: swing.to_string(),
                }],
                arrows: Vec::new(),
                cubes: Vec::new(),
                spheres: vec![sphere(pose.thigh_mass), sphere(pose.shank_mass)],
                cylinders: Vec::new(),
                lines: vec![
                    line(
                        line_type::LINE_STRIP,
                        LEG_THICKNESS_M,
                        vec![
                            to_foxglove(pose.hip),
                            to_foxglove(pose.knee),
                            to_foxglove(pose.foot),
                        ],
                        LEG_COLOR,
                    ),
                    line(
                        line_type::LINE_LIST,
                        GROUND_THICKNESS_M,
                        vec![ground(-1.0), ground(1.0)],
                        GROUND_COLOR,
                    ),
                ],
                triangles: Vec::new(),
                texts: Vec::new(),
                models: Vec::new(),
            }],
        };
        let undo = (self.data.len(), self.messages.len());
        let pushed = self
            .push(TOPIC_TF, t, &world_thigh)
            .and_then(|()| self.push(TOPIC_TF, t, &thigh_shank))
            .and_then(|()| self.push(TOPIC_SCENE, t, &scene));
        if pushed.is_err() {
            self.data.truncate(undo.0);
            self.messages.truncate(undo.1);
        }
        pushed
    }
}
