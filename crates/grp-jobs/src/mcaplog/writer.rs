//! [`LogWriter`]: atomic, chunked, zstd-compressed MCAP files of swings.

use std::collections::{BTreeMap, HashMap};
use std::fs::{File, OpenOptions};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};
use serde::Serialize;
use serde_json::Value;

use super::messages::*;
use super::*;
use crate::output::StagedFile;

mod background;
mod encoder;
pub use background::BackgroundLog;
pub use encoder::*;

/// zstd level of the chunks. On this project's JSON messages level 1 compresses both better
/// and about twice as fast as zstd's default (3): 9.6× at ~500 MB/s against 8.4× at ~260 MB/s,
/// measured on 40 MB of `grp eval` chunks (2-core VM, 2026-12-18).
pub const ZSTD_LEVEL: u32 = 1;

/// Maps (swing index, time in the swing) to MCAP log times so that swings never overlap.
///
/// `log_time_ns(k, t_s) = BASE_NS + k·span_ns + round(t_s·10⁹)`, with
/// `span_ns = round((t_max_s + GAP_S)·10⁹)`; `t_s` must lie in `[0, t_max_s]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingClock {
    t_max_s: f64,
    span_ns: u64,
}

impl SwingClock {
    /// Log time of swing 0 at `t_s = 0` (ns): one second, since a zero start time is ambiguous
    /// in MCAP chunk indexes.
    pub const BASE_NS: u64 = 1_000_000_000;
    /// Gap between the end of one swing's span and the start of the next (s).
    pub const GAP_S: f64 = 0.1;
    /// Longest swing duration accepted (s); keeps the nanosecond arithmetic far from overflow.
    pub const MAX_T_MAX_S: f64 = 1.0e6;

    /// A clock for swings that last at most `t_max_s` seconds (`0 < t_max_s ≤ 10⁶`).
    pub fn new(t_max_s: f64) -> Result<SwingClock, LogError> {
        if !(t_max_s.is_finite() && t_max_s > 0.0 && t_max_s <= Self::MAX_T_MAX_S) {
            return Err(LogError::Time {
                channel: "(all)",
                problem: format!(
                    "t_max_s = {t_max_s} is not a valid swing duration: give a finite number of \
                     seconds in (0, {}]",
                    Self::MAX_T_MAX_S
                ),
            });
        }
        Ok(SwingClock {
            t_max_s,
            span_ns: ((t_max_s + Self::GAP_S) * 1e9).round() as u64,
        })
    }

    /// The longest swing this clock accepts (s).
    pub fn t_max_s(&self) -> f64 {
        self.t_max_s
    }

    /// Distance between the starts of consecutive swings (ns).
    pub fn span_ns(&self) -> u64 {
        self.span_ns
    }

    /// Log time at which swing `swing` begins (ns), or `None` on overflow.
    pub fn swing_start_ns(&self, swing: u32) -> Option<u64> {
        u64::from(swing)
            .checked_mul(self.span_ns)?
            .checked_add(Self::BASE_NS)
    }

    /// Log time of time `t_s` in swing `swing` (ns); `None` if `t_s` is not in `[0, t_max_s]`
    /// (1 ns of slack) or the time overflows.
    pub fn log_time_ns(&self, swing: u32, t_s: f64) -> Option<u64> {
        if !(t_s.is_finite() && t_s >= 0.0 && t_s <= self.t_max_s + 1e-9) {
            return None;
        }
        self.swing_start_ns(swing)?
            .checked_add((t_s * 1e9).round() as u64)
    }
}

impl SwingClock {
    /// The (swing, time in the swing in s) of a log time of this clock, for messages.
    pub fn split(&self, log_time_ns: u64) -> (u32, f64) {
        let since = log_time_ns.saturating_sub(Self::BASE_NS);
        let swing = u32::try_from(since / self.span_ns.max(1)).unwrap_or(u32::MAX);
        (swing, (since % self.span_ns.max(1)) as f64 * 1e-9)
    }
}

impl Default for SwingClock {
    /// The simulator's default `t_max = 1 s`.
    fn default() -> Self {
        SwingClock {
            t_max_s: 1.0,
            span_ns: 1_100_000_000,
        }
    }
}

/// Thickness of the leg's line strip (m).
const LEG_THICKNESS_M: f64 = 0.02;
/// Thickness of the ground line (m).
const GROUND_THICKNESS_M: f64 = 0.01;
/// Diameter of the spheres drawn for the masses (m).
const MASS_DIAMETER_M: f64 = 0.06;
/// The ground line extends this far either side of the hip (m).
const GROUND_HALF_WIDTH_M: f64 = 1.5;
const LEG_COLOR: Color = Color {
    r: 0.15,
    g: 0.45,
    b: 0.85,
    a: 1.0,
};
const MASS_COLOR: Color = Color {
    r: 0.9,
    g: 0.35,
    b: 0.1,
    a: 1.0,
};
const GROUND_COLOR: Color = Color {
    r: 0.5,
    g: 0.5,
    b: 0.5,
    a: 1.0,
};

type McapFileWriter = mcap::Writer<BufWriter<File>>;

/// Writes one MCAP log. See the [module docs](super) for the content and conventions.
///
/// The file is written to `<path>.tmp-<pid>` beside `path` (a [`StagedFile`]) and moved onto
/// `path` by [`finish`](Self::finish) without replacing an existing file unless
/// [`replace_existing`](Self::replace_existing) said so (`crate::output::publish`); a writer
/// dropped without `finish` (an error, Ctrl-C unwinding) removes its temporary file and leaves
/// `path` untouched.
pub struct LogWriter {
    inner: Option<McapFileWriter>,
    path: PathBuf,
    tmp: PathBuf,
    /// The temporary file at `tmp`; taken by `finish`, removed on drop before that.
    staged: Option<StagedFile>,
    clock: SwingClock,
    channels: HashMap<&'static str, u16>,
    sequences: HashMap<u16, u32>,
    last_log_time_ns: u64,
}

impl std::fmt::Debug for LogWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogWriter")
            .field("path", &self.path)
            .field("tmp", &self.tmp)
            .field("clock", &self.clock)
            .finish_non_exhaustive()
    }
}

/// The temporary file a writer for `path` uses: `<file name>.tmp-<pid>` in the same directory
/// ([`crate::output::visible_temp_path`]).
fn tmp_path(path: &Path) -> Result<PathBuf, LogError> {
    path.file_name().ok_or_else(|| LogError::Io {
        action: "create",
        path: path.to_owned(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path names no file; give a path such as out/run.mcap",
        ),
    })?;
    Ok(crate::output::visible_temp_path(path))
}

/// The JSON path of the first `null` in `v` (where serde_json put a NaN or infinity).
fn find_null(v: &Value, path: &mut String) -> bool {
    match v {
        Value::Null => true,
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                if find_null(item, path) {
                    return true;
                }
                path.truncate(len);
            }
            false
        }
        Value::Object(map) => {
            for (k, item) in map {
                let len = path.len();
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(k);
                if find_null(item, path) {
                    return true;
                }
                path.truncate(len);
            }
            false
        }
        _ => false,
    }
}

/// Appends the JSON of `msg` to `out` (serialised straight from the struct, field order kept),
/// refusing non-finite numbers: serde_json writes them as `null`, and no message of ours has a
/// `null` of its own (optional fields are left out), so any `null` written is one; the message
/// is then serialised again through a `Value` only to name the field. On error `out` is left
/// as it was.
fn append_json<T: Serialize>(
    channel: &'static str,
    msg: &T,
    out: &mut Vec<u8>,
) -> Result<(), LogError> {
    let start = out.len();
    let failed = |e: serde_json::Error| LogError::NonFinite {
        channel,
        field: format!("(serialization failed: {e})"),
    };
    if let Err(e) = serde_json::to_writer(&mut *out, msg) {
        out.truncate(start);
        return Err(failed(e));
    }
    if !out[start..].windows(4).any(|w| w == b"null") {
        return Ok(());
    }
    out.truncate(start);
    let value = serde_json::to_value(msg).map_err(failed)?;
    let mut field = String::new();
    if find_null(&value, &mut field) {
        return Err(LogError::NonFinite { channel, field });
    }
    // A `null` inside a string, not a value: the bytes are right after all.
    serde_json::to_writer(&mut *out, msg).map_err(failed)
}

/// Sim `(x forward, y up)` ↦ Foxglove `(x, 0, z up)`.
fn to_foxglove(p: Point2) -> Vector3 {
    Vector3 {
        x: p.x,
        y: 0.0,
        z: p.y,
    }
}

/// Angle about Foxglove's y axis that turns a frame's −z axis onto the direction of `d`.
/// `R_y(θ)·(0, 0, −1) = (−sin θ, 0, −cos θ)`, so `θ = atan2(−d.x, −d.z)`.
fn pitch_of(d: Point2) -> f64 {
    (-d.x).atan2(-d.y)
}

/// Wraps an angle into (−π, π].
fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut w = a.rem_euclid(two_pi);
    if w > std::f64::consts::PI {
        w -= two_pi;
    }
    w
}

impl LogWriter {
    /// Starts a log at `path` with the default [`SwingClock`] (`t_max = 1 s`).
    pub fn create(path: &Path) -> Result<LogWriter, LogError> {
        Self::create_with_clock(path, SwingClock::default())
    }

    /// Starts a log at `path` whose swings last at most `clock.t_max_s()`.
    ///
    /// Creates `<path>.tmp-<pid>` (refusing to replace an existing one) in `path`'s directory,
    /// which must exist. Chunked, zstd-compressed at [`ZSTD_LEVEL`], single-threaded
    /// compression (the bytes do not depend on the thread count; a [`BackgroundLog`] runs the
    /// writer beside the threads that encode).
    pub fn create_with_clock(path: &Path, clock: SwingClock) -> Result<LogWriter, LogError> {
        let tmp = tmp_path(path)?;
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|source| {
                let source = if source.kind() == std::io::ErrorKind::AlreadyExists {
                    std::io::Error::new(
                        source.kind(),
                        "the temporary file already exists: another writer in this process is \
                         writing the same path, or an interrupted run left it; remove it",
                    )
                } else {
                    source
                };
                LogError::Io {
                    action: "create",
                    path: tmp.clone(),
                    source,
                }
            })?;
        // Created by this writer only now (never someone else's file): removed on drop.
        let mut staged = StagedFile::visible(path, false);
        debug_assert_eq!(staged.path(), tmp);
        // Its lock tells another run's cleaner that this temporary file is alive.
        staged.hold(&file).map_err(|source| LogError::Io {
            action: "lock",
            path: tmp.clone(),
            source,
        })?;
        let mut writer = LogWriter {
            inner: None,
            path: path.to_owned(),
            tmp,
            staged: Some(staged),
            clock,
            channels: HashMap::new(),
            sequences: HashMap::new(),
            last_log_time_ns: 0,
        };
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(0)
            .library(format!(
                "grp-cli {} ({})",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ));
        // On error `writer` drops here and removes the temporary file.
        let inner = options
            .create(BufWriter::new(file))
            .map_err(|e| writer.mcap_err(e))?;
        writer.inner = Some(inner);
        Ok(writer)
    }

    /// Whether [`finish`](Self::finish) may replace an existing regular file at the final path
    /// (`--force`); by default it never replaces anything.
    pub fn replace_existing(&mut self, replace: bool) {
        if let Some(s) = &mut self.staged {
            s.set_force(replace);
        }
    }

    /// The final path of the log.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The clock that places swings in time.
    pub fn clock(&self) -> SwingClock {
        self.clock
    }

    fn mcap_err(&self, source: mcap::McapError) -> LogError {
        LogError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    fn inner(&mut self) -> Result<&mut McapFileWriter, LogError> {
        match self.inner.as_mut() {
            Some(w) => Ok(w),
            None => Err(LogError::Mcap {
                path: self.path.clone(),
                source: mcap::McapError::AttemptedWriteAfterFailure,
            }),
        }
    }

    /// Adds a metadata record, e.g. `"config"` (the resolved config) or `"model"` (its hash).
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        let record = mcap::records::Metadata {
            name: name.to_owned(),
            metadata: entries,
        };
        let res = self.inner()?.write_metadata(&record);
        res.map_err(|e| self.mcap_err(e))
    }

    fn check_order(
        &self,
        channel: &'static str,
        swing: u32,
        t_s: f64,
        t: u64,
    ) -> Result<(), LogError> {
        if t < self.last_log_time_ns {
            return Err(LogError::Time {
                channel,
                problem: format!(
                    "swing {swing}, t_s = {t_s} s (log time {t} ns) comes before the previous \
                     message (log time {} ns): write swings in increasing index and each swing's \
                     messages in time order",
                    self.last_log_time_ns
                ),
            });
        }
        Ok(())
    }

    /// An empty [`SwingEncoder`] with this writer's clock: messages encoded by it, on any
    /// thread, are written by [`write_encoded`](Self::write_encoded).
    pub fn encoder(&self) -> SwingEncoder {
        SwingEncoder::new(self.clock)
    }

    /// Writes the messages of an encoder, in the order they were encoded; each must come no
    /// earlier than the message before it.
    pub fn write_encoded(&mut self, enc: &SwingEncoder) -> Result<(), LogError> {
        let mut start = 0;
        for &(topic, t, end) in &enc.messages {
            if t < self.last_log_time_ns {
                let (swing, t_s) = self.clock.split(t);
                self.check_order(topic, swing, t_s, t)?;
            }
            self.write_raw(topic, t, &enc.data[start..end])?;
            start = end;
        }
        Ok(())
    }

    fn encode_one(
        &mut self,
        f: impl FnOnce(&mut SwingEncoder) -> Result<(), LogError>,
    ) -> Result<(), LogError> {
        let mut enc = self.encoder();
        f(&mut enc)?;
        self.write_encoded(&enc)
    }

    /// Logs one step's state on `/swingleg/state`.
    pub fn state(&mut self, msg: &StateMsg) -> Result<(), LogError> {
        self.encode_one(|e| e.state(msg))
    }

    /// Logs one step of the target controller on `/swingleg/target`.
    pub fn target(&mut self, msg: &TargetMsg) -> Result<(), LogError> {
        self.encode_one(|e| e.target(msg))
    }

    /// Logs what disturbed one step on `/swingleg/disturbance`.
    pub fn disturbance(&mut self, msg: &DisturbanceMsg) -> Result<(), LogError> {
        self.encode_one(|e| e.disturbance(msg))
    }

    /// Logs one step of a joint's GRP output on `/grp/hip` or `/grp/knee`.
    pub fn grp(&mut self, joint: Joint, msg: &GrpMsg) -> Result<(), LogError> {
        self.encode_one(|e| e.grp(joint, msg))
    }

    /// Logs a swing's summary on `/swingleg/swing`; see [`SwingEncoder::swing`].
    pub fn swing(&mut self, msg: &SwingMsg) -> Result<(), LogError> {
        self.encode_one(|e| e.swing(msg))
    }

    /// Logs the leg's pose on `/tf` and `/swingleg/scene`; see [`SwingEncoder::leg`].
    pub fn leg(&mut self, swing: u32, t_s: f64, pose: &LegPose) -> Result<(), LogError> {
        self.encode_one(|e| e.leg(swing, t_s, pose))
    }

    fn channel_id(&mut self, topic: &'static str) -> Result<u16, LogError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let schema = CHANNELS
            .iter()
            .find(|(t, _)| *t == topic)
            .map(|(_, s)| *s)
            .unwrap_or(SCHEMA_STATE);
        let inner = self.inner()?;
        let res = inner
            .add_schema(schema.name, "jsonschema", schema.json.as_bytes())
            .and_then(|sid| inner.add_channel(sid, topic, "json", &BTreeMap::new()));
        let id = res.map_err(|e| self.mcap_err(e))?;
        self.channels.insert(topic, id);
        Ok(id)
    }

    fn write_raw(
        &mut self,
        topic: &'static str,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), LogError> {
        let channel_id = self.channel_id(topic)?;
        let seq = self.sequences.entry(channel_id).or_insert(0);
        *seq = seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: *seq,
            log_time,
            publish_time: log_time,
        };
        let res = self.inner()?.write_to_known_channel(&header, data);
        res.map_err(|e| self.mcap_err(e))?;
        self.last_log_time_ns = log_time;
        Ok(())
    }

    /// Completes the file: writes the summary, fsyncs, and moves the temporary file onto the
    /// final path (replacing a file there only after [`replace_existing`](Self::replace_existing)).
    /// On error the final path is untouched; the temporary file is removed, unless the log is
    /// complete and was kept because the path appeared meanwhile (the error names where).
    pub fn finish(mut self) -> Result<(), LogError> {
        let mut inner = self.inner.take().ok_or_else(|| LogError::Mcap {
            path: self.path.clone(),
            source: mcap::McapError::AttemptedWriteAfterFailure,
        })?;
        inner.finish().map_err(|e| self.mcap_err(e))?;
        let file = inner.into_inner().into_inner().map_err(|e| LogError::Io {
            action: "write",
            path: self.tmp.clone(),
            source: e.into_error(),
        })?;
        file.sync_all().map_err(|source| LogError::Io {
            action: "sync",
            path: self.tmp.clone(),
            source,
        })?;
        drop(file);
        if let Some(staged) = self.staged.take() {
            staged.persist()?;
        }
        // Make the rename itself durable. Opening a directory fails on some platforms; the
        // file is complete either way, so that is not an error.
        if let Some(dir) = self.path.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

impl Drop for LogWriter {
    fn drop(&mut self) {
        if let Some(inner) = self.inner.take() {
            // `into_inner` skips mcap's finish-on-drop: no point completing a file we delete.
            drop(inner.into_inner());
        }
        // `staged`, dropped after this, removes the temporary file unless it was persisted.
    }
}
