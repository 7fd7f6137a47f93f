//! [`inspect`]: reads a whole MCAP log, checks it and summarizes it.
//!
//! The top-level record framing is walked by hand (so that every problem can be given an
//! offset, and no length in the file is trusted before it is bounded by the file's size);
//! records are parsed with `mcap::parse_record` once their length prefixes are bounded by the
//! record body (`bounds.rs`), and chunks are decompressed and their CRCs
//! checked by the mcap crate's sans-io reader with a record-length limit.
//!
//! Order of checks: magic and footer; record framing; data-section and summary CRCs (a data
//! CRC mismatch is then located in a chunk when it is there); every record in order (chunk
//! CRCs, channels and schemas, every message against its schema, time order, message indexes);
//! then the summary (statistics, chunk, metadata and attachment indexes, summary offsets)
//! against what was read; then the swings' time spans.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};

use mcap::records::{self, Record, op};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde_json::Value;

use super::crc::crc32;
use super::jsonschema;
use super::messages::SwingMsg;
use super::{Damage, LogError, TOPIC_SWING};

/// Largest decompressed chunk accepted (bytes). The writer's chunks are about 1 MiB; a bigger
/// declared size is treated as corruption rather than allocated.
const MAX_CHUNK_BYTES: u64 = 256 << 20;
/// Largest accepted ratio of a chunk's declared uncompressed size to its compressed size (plus
/// 64 KiB); JSON logs compress about 10–50×.
const MAX_COMPRESSION_RATIO: u64 = 4096;
const OPCODE_LEN: usize = 9;
const FOOTER_LEN: usize = OPCODE_LEN + 20;
/// The MCAP magic bytes every log starts (and ends) with.
pub const MAGIC: &[u8] = mcap::MAGIC;

/// Messages of one topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicStats {
    /// The topic.
    pub topic: String,
    /// Name of its schema.
    pub schema_name: String,
    /// Number of messages.
    pub message_count: u64,
    /// Log time of the first message (ns), if any.
    pub first_log_time_ns: Option<u64>,
    /// Log time of the last message (ns), if any.
    pub last_log_time_ns: Option<u64>,
}

/// The log-time span of one swing's messages (those with a `swing` field).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SwingSpan {
    /// Swing index.
    pub swing: u32,
    /// Earliest log time (ns).
    pub start_ns: u64,
    /// Latest log time (ns).
    pub end_ns: u64,
    /// Number of messages.
    pub message_count: u64,
}

/// What [`inspect`] found in a file that passed every check. `Display` prints a readable
/// report (summary, topics table, metadata, swings table).
#[derive(Debug, Clone, PartialEq)]
pub struct InspectReport {
    /// The file.
    pub path: PathBuf,
    /// Its size (bytes).
    pub file_size: u64,
    /// The header's profile.
    pub profile: String,
    /// The header's library (the writer).
    pub library: String,
    /// Number of chunks.
    pub chunk_count: u64,
    /// Number of messages.
    pub message_count: u64,
    /// Per-topic statistics, sorted by topic.
    pub topics: Vec<TopicStats>,
    /// Log times of the first and last message (ns), if any.
    pub time_range_ns: Option<(u64, u64)>,
    /// Metadata records in file order: name and entries.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// The `/swingleg/swing` messages, in file order.
    pub swings: Vec<SwingMsg>,
    /// Time spans of the swings, by swing index.
    pub swing_spans: Vec<SwingSpan>,
}

impl InspectReport {
    /// Statistics of `topic`, if the file has it.
    pub fn topic(&self, topic: &str) -> Option<&TopicStats> {
        self.topics.iter().find(|t| t.topic == topic)
    }

    /// Entries of the first metadata record named `name`.
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }
}

fn secs(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

fn one_line(s: &str, max: usize) -> String {
    let first = s.lines().next().unwrap_or("");
    let mut out: String = first.chars().take(max).collect();
    if first.chars().count() > max || s.lines().nth(1).is_some() {
        out.push('…');
    }
    out
}

/// Hex digits of a controller's hash kept in the swings table (the full hash is in the
/// metadata and in `grp inspect --json`).
pub const SHORT_HASH_DIGITS: usize = 12;

/// `learned:<64 hex>` shortened to `learned:<12 hex>…` for the table; other names as they are.
pub fn short_controller(name: &str) -> String {
    match name.split_once(':') {
        Some((kind, hash))
            if hash.len() > SHORT_HASH_DIGITS && hash.chars().all(|c| c.is_ascii_hexdigit()) =>
        {
            format!("{kind}:{}…", &hash[..SHORT_HASH_DIGITS])
        }
        _ => name.to_string(),
    }
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.prec$}"))
}

impl fmt::Display for InspectReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "file:     {}", self.path.display())?;
        writeln!(
            f,
            "size:     {} bytes, {} chunks, {} messages",
            self.file_size, self.chunk_count, self.message_count
        )?;
        writeln!(f, "writer:   {}", self.library)?;
        match self.time_range_ns {
            Some((a, b)) => writeln!(
                f,
                "time:     {} s .. {} s (log time; {:.3} s)",
                secs(a),
                secs(b),
                (b - a) as f64 * 1e-9
            )?,
            None => writeln!(f, "time:     (no messages)")?,
        }
        writeln!(
            f,
            "checks:   magic, CRCs, summary and indexes, schemas, every message: ok"
        )?;
        writeln!(f)?;
        let w = self
            .topics
            .iter()
            .map(|t| t.topic.len())
            .chain([5])
            .max()
            .unwrap_or(5);
        let sw = self
            .topics
            .iter()
            .map(|t| t.schema_name.len())
            .chain([6])
            .max()
            .unwrap_or(6);
        writeln!(
            f,
            "{:<w$}  {:<sw$}  {:>8}  {:>20}  {:>20}",
            "topic", "schema", "messages", "first (s)", "last (s)"
        )?;
        for t in &self.topics {
            writeln!(
                f,
                "{:<w$}  {:<sw$}  {:>8}  {:>20}  {:>20}",
                t.topic,
                t.schema_name,
                t.message_count,
                t.first_log_time_ns.map_or("-".into(), secs),
                t.last_log_time_ns.map_or("-".into(), secs),
            )?;
        }
        if !self.metadata.is_empty() {
            writeln!(f)?;
            writeln!(f, "metadata:")?;
            for (name, entries) in &self.metadata {
                writeln!(f, "  {name}:")?;
                for (k, v) in entries {
                    writeln!(f, "    {k} = {}", one_line(v, 64))?;
                }
            }
        }
        writeln!(f)?;
        writeln!(f, "swings: {}", self.swings.len())?;
        if !self.swings.is_empty() {
            let cw = self
                .swings
                .iter()
                .map(|s| short_controller(&s.controller).chars().count())
                .chain([10])
                .max()
                .unwrap_or(10);
            writeln!(
                f,
                "{:>5}  {:<cw$}  {:<9}  {:>9}  {:>9}  {:>9}  {:>8}  {:>8}  {:>10}",
                "swing",
                "controller",
                "outcome",
                "tgt (deg)",
                "end (deg)",
                "err (deg)",
                "hip v0",
                "knee v0",
                "duration s"
            )?;
            for s in &self.swings {
                writeln!(
                    f,
                    "{:>5}  {:<cw$}  {:<9}  {:>9.3}  {:>9}  {:>9}  {:>8.3}  {:>8.3}  {:>10.4}",
                    s.swing,
                    short_controller(&s.controller),
                    s.outcome.as_str(),
                    s.alpha_tgt_deg,
                    opt(s.alpha_end_deg, 3),
                    opt(s.error_deg, 3),
                    s.hip_velocity_rad_s,
                    s.knee_velocity_rad_s,
                    s.duration_s
                )?;
            }
        }
        Ok(())
    }
}

/// Reads and checks the MCAP log at `path`; see [`inspect_bytes`].
pub fn inspect(path: &Path) -> Result<InspectReport, LogError> {
    let bytes = crate::input::read_capped(path, crate::input::Kind::Mcap, Some(MAGIC))?;
    inspect_bytes(path, &bytes)
}

/// Checks `bytes`, the contents of the MCAP log `path` (used in messages only), and summarizes
/// it. Any damage or departure from the project's conventions is a [`LogError::Damaged`]
/// saying what and where; arbitrary bytes never make it panic.
pub fn inspect_bytes(path: &Path, bytes: &[u8]) -> Result<InspectReport, LogError> {
    let mut c = Checker::new(path, bytes);
    c.run()?;
    Ok(c.report())
}

/// What [`inspect_bytes_with`] calls for every message once it has passed its checks: the
/// topic, the log time (ns) and the parsed JSON body.
pub type MessageSink<'s> = dyn FnMut(&str, u64, Value) + 's;

/// [`inspect_bytes`], handing every message to `sink` (in file order, which the check makes
/// time order) once it has passed its own checks, so that a reader need not parse the file a
/// second time. A later part of the file may still fail: discard what the sink got when this
/// returns an error.
pub fn inspect_bytes_with<'a>(
    path: &'a Path,
    bytes: &'a [u8],
    sink: &'a mut MessageSink<'a>,
) -> Result<InspectReport, LogError> {
    let mut c = Checker::new(path, bytes);
    c.sink = Some(sink);
    c.run()?;
    Ok(c.report())
}

fn op_name(opcode: u8) -> String {
    match opcode {
        op::HEADER => "Header".into(),
        op::FOOTER => "Footer".into(),
        op::SCHEMA => "Schema".into(),
        op::CHANNEL => "Channel".into(),
        op::MESSAGE => "Message".into(),
        op::CHUNK => "Chunk".into(),
        op::MESSAGE_INDEX => "Message Index".into(),
        op::CHUNK_INDEX => "Chunk Index".into(),
        op::ATTACHMENT => "Attachment".into(),
        op::ATTACHMENT_INDEX => "Attachment Index".into(),
        op::STATISTICS => "Statistics".into(),
        op::METADATA => "Metadata".into(),
        op::METADATA_INDEX => "Metadata Index".into(),
        op::SUMMARY_OFFSET => "Summary Offset".into(),
        op::DATA_END => "Data End".into(),
        other => format!("opcode 0x{other:02x}"),
    }
}

const REDO: &str = "re-run the command that produced it";

/// A top-level record: its offset, opcode and body.
#[derive(Clone, Copy)]
struct Rec<'a> {
    pos: usize,
    opcode: u8,
    body: &'a [u8],
}

impl Rec<'_> {
    fn total_len(&self) -> u64 {
        (OPCODE_LEN + self.body.len()) as u64
    }
}

#[derive(PartialEq)]
struct SchemaRec {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

#[derive(PartialEq)]
struct ChannelRec {
    topic: String,
    schema_id: u16,
    message_encoding: String,
}

struct ChunkInfo {
    pos: usize,
    total_len: u64,
    header: records::ChunkHeader,
    /// Messages actually in the chunk: channel → (log_time, offset in the decompressed data).
    messages: BTreeMap<u16, Vec<(u64, u64)>>,
    /// Message index records after the chunk: channel → offset of the record.
    index_records: BTreeMap<u16, usize>,
    index_len: u64,
}

#[derive(Default)]
struct TopicAcc {
    count: u64,
    first: Option<u64>,
    last: Option<u64>,
}

struct Checker<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    recs: Vec<Rec<'a>>,
    data_end: Option<usize>,
    summary_start: Option<usize>,
    footer: Option<(usize, records::Footer)>,
    header: Option<records::Header>,
    schemas: HashMap<u16, SchemaRec>,
    parsed_schemas: HashMap<u16, Value>,
    channels: HashMap<u16, ChannelRec>,
    chunks: Vec<ChunkInfo>,
    metadata: Vec<(usize, u64, String, BTreeMap<String, String>)>,
    attachments: u64,
    /// Offset of each record → opcode of the record before it.
    prev_ops: HashMap<usize, u8>,
    topic_acc: HashMap<u16, TopicAcc>,
    message_count: u64,
    last_log_time: Option<u64>,
    swings: Vec<SwingMsg>,
    spans: BTreeMap<u32, SwingSpan>,
    sink: Option<&'a mut MessageSink<'a>>,
}

impl<'a> Checker<'a> {
    fn new(path: &'a Path, bytes: &'a [u8]) -> Self {
        Checker {
            path,
            bytes,
            recs: Vec::new(),
            data_end: None,
            summary_start: None,
            footer: None,
            header: None,
            schemas: HashMap::new(),
            parsed_schemas: HashMap::new(),
            channels: HashMap::new(),
            chunks: Vec::new(),
            metadata: Vec::new(),
            attachments: 0,
            prev_ops: HashMap::new(),
            topic_acc: HashMap::new(),
            message_count: 0,
            last_log_time: None,
            swings: Vec::new(),
            spans: BTreeMap::new(),
            sink: None,
        }
    }

    fn err(&self, kind: Damage, problem: impl Into<String>) -> LogError {
        LogError::Damaged {
            path: self.path.to_owned(),
            kind,
            problem: problem.into(),
        }
    }

    fn run(&mut self) -> Result<(), LogError> {
        self.check_ends()?;
        self.walk()?;
        self.check_crcs()?;
        let recs = std::mem::take(&mut self.recs);
        for rec in &recs {
            self.record(rec)?;
        }
        self.check_chunks_indexes_follow()?;
        self.check_summary(&recs)?;
        self.recs = recs;
        self.check_spans()
    }

    fn check_ends(&self) -> Result<(), LogError> {
        let b = self.bytes;
        if b.is_empty() {
            return Err(self.err(
                Damage::Empty,
                format!(
                    "empty file (0 bytes), not an MCAP log: the writer was interrupted; {REDO}"
                ),
            ));
        }
        if !b.starts_with(MAGIC) {
            if MAGIC.starts_with(b) {
                return Err(self.err(
                    Damage::Truncated,
                    format!(
                        "truncated: only {} bytes, no footer — the writer was interrupted; {REDO}",
                        b.len()
                    ),
                ));
            }
            let head: Vec<String> = b.iter().take(8).map(|x| format!("{x:02x}")).collect();
            return Err(self.err(
                Damage::NotMcap,
                format!(
                    "not an MCAP file: it does not start with the MCAP magic bytes (starts with {})",
                    head.join(" ")
                ),
            ));
        }
        if b.len() < MAGIC.len() + FOOTER_LEN + MAGIC.len() || !b.ends_with(MAGIC) {
            return Err(self.err(
                Damage::Truncated,
                format!(
                    "truncated: no footer — the writer was interrupted; {REDO} ({} bytes, no end \
                     magic)",
                    b.len()
                ),
            ));
        }
        let fpos = b.len() - MAGIC.len() - FOOTER_LEN;
        if b[fpos] != op::FOOTER || b[fpos + 1..fpos + OPCODE_LEN] != 20u64.to_le_bytes() {
            return Err(self.err(
                Damage::Truncated,
                format!(
                    "truncated or corrupt: no footer record before the end magic (expected at \
                     offset {fpos}) — the writer was interrupted or the file was damaged; {REDO}"
                ),
            ));
        }
        Ok(())
    }

    /// Splits the file into top-level records, bounding every length by the file's size.
    fn walk(&mut self) -> Result<(), LogError> {
        let b = self.bytes;
        let end = b.len() - MAGIC.len();
        let mut pos = MAGIC.len();
        let mut in_summary = false;
        while pos < end {
            if end - pos < OPCODE_LEN {
                return Err(self.err(
                    Damage::Corrupt,
                    format!("record at offset {pos} is cut off by the end magic: the file is corrupt; {REDO}"),
                ));
            }
            let opcode = b[pos];
            let mut len_bytes = [0u8; 8];
            len_bytes.copy_from_slice(&b[pos + 1..pos + OPCODE_LEN]);
            let len = u64::from_le_bytes(len_bytes);
            let avail = (end - pos - OPCODE_LEN) as u64;
            if len > avail {
                return Err(self.err(
                    Damage::Corrupt,
                    format!(
                        "{} record at offset {pos} claims {len} bytes but only {avail} remain: the \
                         file is corrupt; {REDO}",
                        op_name(opcode)
                    ),
                ));
            }
            let body = &b[pos + OPCODE_LEN..pos + OPCODE_LEN + len as usize];
            let rec = Rec { pos, opcode, body };
            if self.recs.is_empty() && opcode != op::HEADER {
                return Err(self.err(
                    Damage::Corrupt,
                    format!(
                        "the first record (offset {pos}) is a {}, not a Header: the file is corrupt",
                        op_name(opcode)
                    ),
                ));
            }
            let next = pos + OPCODE_LEN + len as usize;
            match opcode {
                op::DATA_END => {
                    if in_summary {
                        return Err(self.err(
                            Damage::Corrupt,
                            format!("second Data End record at offset {pos}"),
                        ));
                    }
                    in_summary = true;
                    self.data_end = Some(pos);
                    if next < end - FOOTER_LEN {
                        self.summary_start = Some(next);
                    }
                }
                op::FOOTER => {
                    if next != end {
                        return Err(self.err(
                            Damage::Corrupt,
                            format!("Footer record at offset {pos} is not the last record"),
                        ));
                    }
                    let footer = match super::bounds::parse_record(opcode, body) {
                        Ok(Record::Footer(f)) => f,
                        _ => {
                            return Err(self.err(
                                Damage::Corrupt,
                                format!("malformed Footer record at offset {pos}"),
                            ));
                        }
                    };
                    self.footer = Some((pos, footer));
                }
                _ => {}
            }
            if let Some(prev) = self.recs.last() {
                self.prev_ops.insert(pos, prev.opcode);
            }
            self.recs.push(rec);
            pos = next;
        }
        if self.footer.is_none() {
            return Err(self.err(
                Damage::Truncated,
                format!("truncated: no footer — the writer was interrupted; {REDO}"),
            ));
        }
        if self.data_end.is_none() {
            return Err(self.err(
                Damage::Corrupt,
                "no Data End record: the file is corrupt or was not written by a complete writer",
            ));
        }
        Ok(())
    }

    fn check_crcs(&mut self) -> Result<(), LogError> {
        let data_end = self.data_end.unwrap_or(0);
        let rec = self.recs.iter().find(|r| r.pos == data_end).copied();
        let saved = match rec.map(|r| super::bounds::parse_record(r.opcode, r.body)) {
            Some(Ok(Record::DataEnd(d))) => d.data_section_crc,
            _ => {
                return Err(self.err(
                    Damage::Corrupt,
                    format!("malformed Data End record at offset {data_end}"),
                ));
            }
        };
        if saved != 0 {
            let calculated = crc32(&self.bytes[..data_end]);
            if calculated != saved {
                // Name the damaged chunk when the damage is in one.
                let chunks: Vec<Rec<'a>> = self
                    .recs
                    .iter()
                    .filter(|r| r.opcode == op::CHUNK)
                    .copied()
                    .collect();
                for r in chunks {
                    let header = self.chunk_header(&r)?;
                    self.decode_chunk(&r, &header, |_, _, _| Ok(()))?;
                }
                return Err(self.err(
                    Damage::Crc,
                    format!(
                        "data section CRC mismatch (stored {saved:08x}, computed \
                         {calculated:08x}): a byte outside the chunks, before offset {data_end}, \
                         is damaged; {REDO}"
                    ),
                ));
            }
        }
        if let Some((fpos, footer)) = &self.footer
            && footer.summary_crc != 0
        {
            let start = footer.summary_start as usize;
            let stop = fpos + OPCODE_LEN + 16;
            if footer.summary_start == 0 || start > stop {
                return Err(self.err(
                    Damage::Index,
                    format!(
                        "the footer's summary start {} is not inside the file",
                        footer.summary_start
                    ),
                ));
            }
            let calculated = crc32(&self.bytes[start..stop]);
            if calculated != footer.summary_crc {
                return Err(self.err(
                    Damage::Crc,
                    format!(
                        "summary section CRC mismatch (stored {:08x}, computed {calculated:08x}, \
                         section at offset {start}): the summary is damaged; {REDO}",
                        footer.summary_crc
                    ),
                ));
            }
        }
        Ok(())
    }

    fn parse(&self, rec: &Rec<'a>) -> Result<Record<'a>, LogError> {
        super::bounds::parse_record(rec.opcode, rec.body).map_err(|e| {
            self.err(
                Damage::Corrupt,
                format!(
                    "malformed {} record at offset {}: {e}; {REDO}",
                    op_name(rec.opcode),
                    rec.pos
                ),
            )
        })
    }

    fn chunk_header(&self, rec: &Rec<'a>) -> Result<records::ChunkHeader, LogError> {
        match self.parse(rec)? {
            Record::Chunk { header, .. } => Ok(header),
            _ => Err(self.err(
                Damage::Corrupt,
                format!("malformed Chunk record at offset {}", rec.pos),
            )),
        }
    }

    /// Decompresses the chunk `rec`, checks its CRC and calls `f(opcode, body, offset)` for
    /// each record inside it (offset in the decompressed data).
    fn decode_chunk(
        &self,
        rec: &Rec<'a>,
        header: &records::ChunkHeader,
        mut f: impl FnMut(u8, &[u8], u64) -> Result<(), LogError>,
    ) -> Result<(), LogError> {
        let pos = rec.pos;
        let corrupt = |what: String| {
            self.err(
                Damage::Corrupt,
                format!("chunk at offset {pos} is corrupt: {what}; {REDO}"),
            )
        };
        match header.compression.as_str() {
            "" => {
                if header.uncompressed_size != header.compressed_size {
                    return Err(corrupt(format!(
                        "uncompressed, yet its sizes differ ({} vs {})",
                        header.uncompressed_size, header.compressed_size
                    )));
                }
            }
            "zstd" | "lz4" => {}
            other => {
                return Err(corrupt(format!(
                    "unsupported compression {other:?} (grp reads zstd, lz4 or none)"
                )));
            }
        }
        let limit = header
            .compressed_size
            .saturating_mul(MAX_COMPRESSION_RATIO)
            .saturating_add(64 << 10)
            .min(MAX_CHUNK_BYTES);
        if header.uncompressed_size > limit {
            return Err(corrupt(format!(
                "it declares {} uncompressed bytes from {} compressed ones",
                header.uncompressed_size, header.compressed_size
            )));
        }
        let whole = &self.bytes[pos..pos + OPCODE_LEN + rec.body.len()];
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_emit_chunks(false)
                .with_prevalidate_chunk_crcs(true)
                .with_validate_chunk_crcs(true)
                .with_record_length_limit(MAX_CHUNK_BYTES as usize),
        );
        let mut remaining = whole;
        let mut offset = 0u64;
        let mut inner_records = 0u64;
        while let Some(event) = reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let n = n.min(remaining.len());
                    reader.insert(n).copy_from_slice(&remaining[..n]);
                    reader.notify_read(n);
                    remaining = &remaining[n..];
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    inner_records += 1;
                    let len = data.len() as u64;
                    f(opcode, data, offset)?;
                    offset += OPCODE_LEN as u64 + len;
                }
                Err(mcap::McapError::BadChunkCrc { saved, calculated }) => {
                    return Err(self.err(
                        Damage::Crc,
                        format!(
                            "chunk CRC mismatch at offset {pos} (stored {saved:08x}, computed \
                             {calculated:08x}): the chunk is damaged; {REDO}"
                        ),
                    ));
                }
                Err(e) => return Err(corrupt(e.to_string())),
            }
        }
        if offset != header.uncompressed_size {
            return Err(corrupt(format!(
                "its {inner_records} records take {offset} bytes, the header says {}",
                header.uncompressed_size
            )));
        }
        Ok(())
    }

    fn add_schema(
        &mut self,
        pos: usize,
        header: records::SchemaHeader,
        data: &[u8],
    ) -> Result<(), LogError> {
        if header.id == 0 {
            return Err(self.err(
                Damage::Corrupt,
                format!("Schema record at offset {pos} has id 0"),
            ));
        }
        let s = SchemaRec {
            name: header.name,
            encoding: header.encoding,
            data: data.to_vec(),
        };
        if let Some(old) = self.schemas.get(&header.id) {
            if *old != s {
                return Err(self.err(
                    Damage::Corrupt,
                    format!(
                        "Schema record at offset {pos} redefines schema {} differently",
                        header.id
                    ),
                ));
            }
            return Ok(());
        }
        if s.encoding != "jsonschema" {
            return Err(self.err(
                Damage::Content,
                format!(
                    "schema `{}` has encoding {:?}; grp logs use \"jsonschema\"",
                    s.name, s.encoding
                ),
            ));
        }
        let value: Value = serde_json::from_slice(&s.data).map_err(|e| {
            self.err(
                Damage::Content,
                format!("schema `{}` (offset {pos}) is not valid JSON: {e}", s.name),
            )
        })?;
        jsonschema::check_schema(&value).map_err(|e| {
            self.err(
                Damage::Content,
                format!("schema `{}` (offset {pos}): {e}", s.name),
            )
        })?;
        self.parsed_schemas.insert(header.id, value);
        self.schemas.insert(header.id, s);
        Ok(())
    }

    fn add_channel(&mut self, pos: usize, ch: records::Channel) -> Result<(), LogError> {
        let c = ChannelRec {
            topic: ch.topic,
            schema_id: ch.schema_id,
            message_encoding: ch.message_encoding,
        };
        if let Some(old) = self.channels.get(&ch.id) {
            if *old != c {
                return Err(self.err(
                    Damage::Corrupt,
                    format!(
                        "Channel record at offset {pos} redefines channel {} differently",
                        ch.id
                    ),
                ));
            }
            return Ok(());
        }
        if c.message_encoding != "json" {
            return Err(self.err(
                Damage::Content,
                format!(
                    "channel {} has message encoding {:?}; grp logs use \"json\"",
                    c.topic, c.message_encoding
                ),
            ));
        }
        if c.schema_id == 0 || !self.schemas.contains_key(&c.schema_id) {
            return Err(self.err(
                Damage::Content,
                format!(
                    "channel {} (offset {pos}) has no schema (schema id {} is not defined \
                     before it)",
                    c.topic, c.schema_id
                ),
            ));
        }
        self.channels.insert(ch.id, c);
        Ok(())
    }

    fn message(
        &mut self,
        header: &records::MessageHeader,
        data: &[u8],
        chunk: Option<(usize, &records::ChunkHeader)>,
    ) -> Result<(), LogError> {
        let Some(ch) = self.channels.get(&header.channel_id) else {
            return Err(self.err(
                Damage::Corrupt,
                format!(
                    "message {} refers to channel {}, which is not defined before it",
                    header.sequence, header.channel_id
                ),
            ));
        };
        let topic = ch.topic.clone();
        let schema_id = ch.schema_id;
        let t = header.log_time;
        let here = || {
            format!(
                "message {} on {topic} at log time {} s",
                header.sequence,
                secs(t)
            )
        };
        if let Some(last) = self.last_log_time
            && t < last
        {
            return Err(self.err(
                Damage::Content,
                format!(
                    "{}: log time goes back (previous message at {} s): messages are not in \
                     time order",
                    here(),
                    secs(last)
                ),
            ));
        }
        if header.publish_time != t {
            return Err(self.err(
                Damage::Content,
                format!(
                    "{}: publish time {} ns differs from log time",
                    here(),
                    header.publish_time
                ),
            ));
        }
        if let Some((pos, ch)) = chunk
            && (t < ch.message_start_time || t > ch.message_end_time)
        {
            return Err(self.err(
                Damage::Index,
                format!(
                    "{}: outside its chunk's time range (chunk at offset {pos}: {} .. {} ns)",
                    here(),
                    ch.message_start_time,
                    ch.message_end_time
                ),
            ));
        }
        let value: Value = serde_json::from_slice(data)
            .map_err(|e| self.err(Damage::Content, format!("{}: not valid JSON: {e}", here())))?;
        let (schema_name, schema) = match (
            self.schemas.get(&schema_id),
            self.parsed_schemas.get(&schema_id),
        ) {
            (Some(s), Some(v)) => (s.name.clone(), v),
            _ => {
                return Err(self.err(
                    Damage::Content,
                    format!("{}: its channel has no schema", here()),
                ));
            }
        };
        jsonschema::validate(schema, &value).map_err(|e| {
            self.err(
                Damage::Content,
                format!("{}: does not match its schema `{schema_name}`: {e}", here()),
            )
        })?;
        if schema_name.starts_with("foxglove.") {
            let mut stamps: Vec<&Value> = value.get("timestamp").into_iter().collect();
            if let Some(Value::Array(entities)) = value.get("entities") {
                stamps.extend(entities.iter().filter_map(|e| e.get("timestamp")));
            }
            for s in stamps {
                let ns = s
                    .get("sec")
                    .and_then(Value::as_u64)
                    .zip(s.get("nsec").and_then(Value::as_u64))
                    .and_then(|(sec, nsec)| sec.checked_mul(1_000_000_000)?.checked_add(nsec));
                if ns != Some(t) {
                    return Err(self.err(
                        Damage::Content,
                        format!("{}: its timestamp {s} is not its log time", here()),
                    ));
                }
            }
        }
        if let Some(swing) = value.get("swing").and_then(Value::as_u64) {
            let swing = u32::try_from(swing).map_err(|_| {
                self.err(
                    Damage::Content,
                    format!("{}: swing index {swing} is too large", here()),
                )
            })?;
            let span = self.spans.entry(swing).or_insert(SwingSpan {
                swing,
                start_ns: t,
                end_ns: t,
                message_count: 0,
            });
            span.start_ns = span.start_ns.min(t);
            span.end_ns = span.end_ns.max(t);
            span.message_count += 1;
        }
        if topic == TOPIC_SWING {
            let msg: SwingMsg = serde_json::from_value(value.clone()).map_err(|e| {
                self.err(
                    Damage::Content,
                    format!("{}: not a swing summary: {e}", here()),
                )
            })?;
            self.swings.push(msg);
        }
        let acc = self.topic_acc.entry(header.channel_id).or_default();
        acc.count += 1;
        acc.first.get_or_insert(t);
        acc.last = Some(t);
        self.message_count += 1;
        self.last_log_time = Some(t);
        if let Some(sink) = self.sink.as_mut() {
            sink(&topic, t, value);
        }
        Ok(())
    }

    fn record(&mut self, rec: &Rec<'a>) -> Result<(), LogError> {
        let in_data = self.data_end.is_some_and(|d| rec.pos < d);
        let in_summary = self.data_end.is_some_and(|d| rec.pos > d)
            && self.footer.as_ref().is_some_and(|(f, _)| rec.pos < *f);
        let misplaced = |c: &Self, where_: &str| {
            Err(c.err(
                Damage::Corrupt,
                format!(
                    "{} record at offset {} does not belong in the {where_}",
                    op_name(rec.opcode),
                    rec.pos
                ),
            ))
        };
        if rec.opcode >= 0x80 {
            // Private records are allowed anywhere and ignored.
            return Ok(());
        }
        let parsed = self.parse(rec)?;
        match parsed {
            Record::Header(h) => {
                if rec.pos != MAGIC.len() {
                    return misplaced(self, "middle of the file");
                }
                self.header = Some(h);
            }
            Record::Footer(_) | Record::DataEnd(_) => {}
            Record::Schema { header, data } => {
                if in_summary {
                    self.summary_schema(rec.pos, header, &data)?;
                } else {
                    self.add_schema(rec.pos, header, &data)?;
                }
            }
            Record::Channel(ch) => {
                if in_summary {
                    self.summary_channel(rec.pos, ch)?;
                } else {
                    self.add_channel(rec.pos, ch)?;
                }
            }
            Record::Message { header, data } => {
                if !in_data {
                    return misplaced(self, "summary section");
                }
                self.message(&header, &data, None)?;
            }
            Record::Chunk { header, .. } => {
                if !in_data {
                    return misplaced(self, "summary section");
                }
                self.chunk(rec, header)?;
            }
            Record::MessageIndex(mi) => {
                if !in_data {
                    return misplaced(self, "summary section");
                }
                self.message_index(rec, mi)?;
            }
            Record::Attachment { .. } => {
                if !in_data {
                    return misplaced(self, "summary section");
                }
                self.attachments += 1;
            }
            Record::Metadata(m) => {
                if !in_data {
                    return misplaced(self, "summary section");
                }
                self.metadata
                    .push((rec.pos, rec.total_len(), m.name, m.metadata));
            }
            Record::ChunkIndex(_)
            | Record::AttachmentIndex(_)
            | Record::MetadataIndex(_)
            | Record::Statistics(_)
            | Record::SummaryOffset(_) => {
                if !in_summary {
                    return misplaced(self, "data section");
                }
            }
            Record::Unknown { opcode, .. } => {
                return Err(self.err(
                    Damage::Corrupt,
                    format!("unknown record opcode 0x{opcode:02x} at offset {}", rec.pos),
                ));
            }
        }
        Ok(())
    }

    fn chunk(&mut self, rec: &Rec<'a>, header: records::ChunkHeader) -> Result<(), LogError> {
        let pos = rec.pos;
        // Collect the inner records first: handling them needs `&mut self`.
        let mut inner: Vec<(u8, Vec<u8>, u64)> = Vec::new();
        self.decode_chunk(rec, &header, |opcode, data, offset| {
            inner.push((opcode, data.to_vec(), offset));
            Ok(())
        })?;
        let mut info = ChunkInfo {
            pos,
            total_len: rec.total_len(),
            header: header.clone(),
            messages: BTreeMap::new(),
            index_records: BTreeMap::new(),
            index_len: 0,
        };
        for (opcode, data, offset) in inner {
            let r = super::bounds::parse_record(opcode, &data).map_err(|e| {
                self.err(
                    Damage::Corrupt,
                    format!(
                        "malformed {} record inside the chunk at offset {pos}: {e}; {REDO}",
                        op_name(opcode)
                    ),
                )
            })?;
            match r {
                Record::Schema { header: h, data } => self.add_schema(pos, h, &data)?,
                Record::Channel(ch) => self.add_channel(pos, ch)?,
                Record::Message { header: h, data } => {
                    self.message(&h, &data, Some((pos, &header)))?;
                    info.messages
                        .entry(h.channel_id)
                        .or_default()
                        .push((h.log_time, offset));
                }
                other => {
                    return Err(self.err(
                        Damage::Corrupt,
                        format!(
                            "a {} record inside the chunk at offset {pos} does not belong there",
                            op_name(other.opcode())
                        ),
                    ));
                }
            }
        }
        self.chunks.push(info);
        Ok(())
    }

    fn message_index(&mut self, rec: &Rec<'a>, mi: records::MessageIndex) -> Result<(), LogError> {
        let path_err = |c: &Self, what: String| {
            Err(c.err(
                Damage::Index,
                format!("message index at offset {}: {what}; {REDO}", rec.pos),
            ))
        };
        // A message index belongs to the chunk just before it (only other indexes between).
        let prev_is_chunk_or_index = self
            .recs_before(rec.pos)
            .is_some_and(|op| op == op::CHUNK || op == op::MESSAGE_INDEX);
        let Some(chunk) = self.chunks.last() else {
            return path_err(self, "no chunk precedes it".into());
        };
        if !prev_is_chunk_or_index {
            return path_err(self, "it does not follow a chunk".into());
        }
        let mut listed: Vec<(u64, u64)> =
            mi.records.iter().map(|e| (e.log_time, e.offset)).collect();
        let mut actual = chunk
            .messages
            .get(&mi.channel_id)
            .cloned()
            .unwrap_or_default();
        listed.sort_unstable();
        actual.sort_unstable();
        if listed != actual {
            let topic = self
                .channels
                .get(&mi.channel_id)
                .map_or_else(|| format!("channel {}", mi.channel_id), |c| c.topic.clone());
            return path_err(
                self,
                format!(
                    "for {topic} it lists {} messages, the chunk at offset {} holds {} (or their \
                     times and offsets differ)",
                    listed.len(),
                    chunk.pos,
                    actual.len()
                ),
            );
        }
        let chunk = self.chunks.last_mut().expect("checked above");
        if chunk.index_records.insert(mi.channel_id, rec.pos).is_some() {
            return path_err(self, format!("second index for channel {}", mi.channel_id));
        }
        chunk.index_len += rec.total_len();
        Ok(())
    }

    /// Opcode of the record just before offset `pos`.
    fn recs_before(&self, pos: usize) -> Option<u8> {
        self.prev_ops.get(&pos).copied()
    }

    fn check_chunks_indexes_follow(&self) -> Result<(), LogError> {
        for c in &self.chunks {
            let with_messages: HashSet<u16> = c.messages.keys().copied().collect();
            let indexed: HashSet<u16> = c.index_records.keys().copied().collect();
            if with_messages != indexed {
                return Err(self.err(
                    Damage::Index,
                    format!(
                        "the chunk at offset {} holds messages of {} channels but is followed by \
                         message indexes for {}; {REDO}",
                        c.pos,
                        with_messages.len(),
                        indexed.len()
                    ),
                ));
            }
        }
        Ok(())
    }

    fn summary_schema(
        &mut self,
        pos: usize,
        header: records::SchemaHeader,
        data: &[u8],
    ) -> Result<(), LogError> {
        let matches = self.schemas.get(&header.id).is_some_and(|s| {
            s.name == header.name && s.encoding == header.encoding && s.data == data
        });
        if !matches {
            return Err(self.err(
                Damage::Index,
                format!(
                    "the summary's schema {} (`{}`, offset {pos}) does not match the data section's",
                    header.id, header.name
                ),
            ));
        }
        Ok(())
    }

    fn summary_channel(&mut self, pos: usize, ch: records::Channel) -> Result<(), LogError> {
        let matches = self.channels.get(&ch.id).is_some_and(|c| {
            c.topic == ch.topic
                && c.schema_id == ch.schema_id
                && c.message_encoding == ch.message_encoding
        });
        if !matches {
            return Err(self.err(
                Damage::Index,
                format!(
                    "the summary's channel {} ({}, offset {pos}) does not match the data section's",
                    ch.id, ch.topic
                ),
            ));
        }
        Ok(())
    }

    fn check_summary(&self, recs: &[Rec<'a>]) -> Result<(), LogError> {
        let idx = |what: String| self.err(Damage::Index, format!("{what}; {REDO}"));
        let (footer_pos, footer) = match &self.footer {
            Some((p, f)) => (*p, *f),
            None => return Err(idx("no footer".into())),
        };
        // Where the summary section starts, per the footer and per the records.
        let summary: Vec<&Rec<'a>> = recs
            .iter()
            .filter(|r| self.data_end.is_some_and(|d| r.pos > d) && r.pos < footer_pos)
            .collect();
        match (self.summary_start, footer.summary_start) {
            (None, 0) => {}
            (Some(s), f) if s as u64 == f => {}
            (s, f) => {
                return Err(idx(format!(
                    "the footer says the summary starts at offset {f}, but it starts at {}",
                    s.map_or("(none)".into(), |s| s.to_string())
                )));
            }
        }
        let first_offset = summary
            .iter()
            .find(|r| r.opcode == op::SUMMARY_OFFSET)
            .map(|r| r.pos);
        match (first_offset, footer.summary_offset_start) {
            (None, 0) => {}
            (Some(s), f) if s as u64 == f => {}
            (s, f) => {
                return Err(idx(format!(
                    "the footer says the summary offsets start at {f}, but they start at {}",
                    s.map_or("(none)".into(), |s| s.to_string())
                )));
            }
        }

        let mut stats = None;
        let mut chunk_indexes = Vec::new();
        let mut metadata_indexes = Vec::new();
        let mut attachment_indexes = 0u64;
        let mut offsets = Vec::new();
        for r in &summary {
            match self.parse(r)? {
                Record::Statistics(_) if stats.is_some() => {
                    return Err(idx(format!("second Statistics record at offset {}", r.pos)));
                }
                Record::Statistics(s) => stats = Some(s),
                Record::ChunkIndex(ci) => chunk_indexes.push((r.pos, ci)),
                Record::MetadataIndex(mi) => metadata_indexes.push((r.pos, mi)),
                Record::AttachmentIndex(_) => attachment_indexes += 1,
                Record::SummaryOffset(so) => offsets.push((r.pos, so)),
                _ => {}
            }
        }

        let Some(stats) = stats else {
            return Err(self.err(
                Damage::Index,
                "no Statistics record in the summary: optional in MCAP, but every grp log has \
                 one, so this file was not written by grp (or a tool rewrote it without it); \
                 grp inspect checks grp logs only — read other MCAP files with the mcap CLI or \
                 Foxglove",
            ));
        };
        let counts = [
            ("messages", stats.message_count, self.message_count),
            (
                "schemas",
                u64::from(stats.schema_count),
                self.schemas.len() as u64,
            ),
            (
                "channels",
                u64::from(stats.channel_count),
                self.channels.len() as u64,
            ),
            (
                "chunks",
                u64::from(stats.chunk_count),
                self.chunks.len() as u64,
            ),
            (
                "metadata records",
                u64::from(stats.metadata_count),
                self.metadata.len() as u64,
            ),
            (
                "attachments",
                u64::from(stats.attachment_count),
                self.attachments,
            ),
        ];
        for (what, stated, read) in counts {
            if stated != read {
                return Err(idx(format!(
                    "the summary statistics count {stated} {what}, the file holds {read}"
                )));
            }
        }
        for (ch, &stated) in &stats.channel_message_counts {
            let read = self.topic_acc.get(ch).map_or(0, |a| a.count);
            if stated != read {
                let topic = self
                    .channels
                    .get(ch)
                    .map_or("(unknown channel)", |c| c.topic.as_str());
                return Err(idx(format!(
                    "the summary statistics count {stated} messages on {topic}, the file holds {read}"
                )));
            }
        }
        for (ch, acc) in &self.topic_acc {
            if !stats.channel_message_counts.contains_key(ch) && acc.count > 0 {
                return Err(idx(format!(
                    "the summary statistics have no message count for channel {ch}"
                )));
            }
        }
        if self.message_count > 0 {
            let first = self
                .topic_acc
                .values()
                .filter_map(|a| a.first)
                .min()
                .unwrap_or(0);
            let last = self
                .topic_acc
                .values()
                .filter_map(|a| a.last)
                .max()
                .unwrap_or(0);
            if (stats.message_start_time, stats.message_end_time) != (first, last) {
                return Err(idx(format!(
                    "the summary statistics give the time range {} .. {} ns, the messages span \
                     {first} .. {last} ns",
                    stats.message_start_time, stats.message_end_time
                )));
            }
        }

        // Chunk indexes: one per chunk, agreeing with the chunk and its message indexes.
        if chunk_indexes.len() != self.chunks.len() {
            return Err(idx(format!(
                "the summary indexes {} chunks, the file holds {}",
                chunk_indexes.len(),
                self.chunks.len()
            )));
        }
        let by_pos: HashMap<u64, &ChunkInfo> =
            self.chunks.iter().map(|c| (c.pos as u64, c)).collect();
        for (ipos, ci) in &chunk_indexes {
            let Some(c) = by_pos.get(&ci.chunk_start_offset) else {
                return Err(idx(format!(
                    "chunk index at offset {ipos} points to offset {}, where no chunk starts",
                    ci.chunk_start_offset
                )));
            };
            let h = &c.header;
            let agree = ci.chunk_length == c.total_len
                && ci.message_start_time == h.message_start_time
                && ci.message_end_time == h.message_end_time
                && ci.compression == h.compression
                && ci.compressed_size == h.compressed_size
                && ci.uncompressed_size == h.uncompressed_size
                && ci.message_index_length == c.index_len;
            if !agree {
                return Err(idx(format!(
                    "chunk index at offset {ipos} disagrees with the chunk at offset {} (length, \
                     times, sizes or compression)",
                    c.pos
                )));
            }
            let listed: BTreeMap<u16, u64> = ci.message_index_offsets.clone();
            let actual: BTreeMap<u16, u64> = c
                .index_records
                .iter()
                .map(|(k, v)| (*k, *v as u64))
                .collect();
            if listed != actual {
                return Err(idx(format!(
                    "chunk index at offset {ipos} points to message indexes that are not the ones \
                     after the chunk at offset {}",
                    c.pos
                )));
            }
        }

        // Metadata indexes.
        if metadata_indexes.len() != self.metadata.len() {
            return Err(idx(format!(
                "the summary indexes {} metadata records, the file holds {}",
                metadata_indexes.len(),
                self.metadata.len()
            )));
        }
        let metadata_at: HashMap<u64, (u64, &str)> = self
            .metadata
            .iter()
            .map(|(p, len, name, _)| (*p as u64, (*len, name.as_str())))
            .collect();
        for (ipos, mi) in &metadata_indexes {
            if metadata_at.get(&mi.offset) != Some(&(mi.length, mi.name.as_str())) {
                return Err(idx(format!(
                    "metadata index at offset {ipos} (`{}`) does not point to that metadata record",
                    mi.name
                )));
            }
        }
        if attachment_indexes != self.attachments {
            return Err(idx(format!(
                "the summary indexes {attachment_indexes} attachments, the file holds {}",
                self.attachments
            )));
        }

        // Summary offsets: each names a run of records of one opcode in the summary.
        if offsets.len() > 256 {
            return Err(idx(format!(
                "the summary has {} Summary Offset records; a valid one has one per record kind",
                offsets.len()
            )));
        }
        for (opos, so) in &offsets {
            // `summary` is in file order: find the group's first record, then walk it.
            let start = so.group_start;
            let end = start.checked_add(so.group_length);
            let first = summary.partition_point(|r| (r.pos as u64) < start);
            let mut ok = summary.get(first).is_some_and(|r| r.pos as u64 == start);
            let mut at = start;
            for r in summary.iter().skip(first) {
                if Some(at) == end {
                    break;
                }
                ok &= r.opcode == so.group_opcode;
                at = r.pos as u64 + r.total_len();
            }
            ok &= Some(at) == end;
            if !ok {
                return Err(idx(format!(
                    "summary offset at offset {opos} ({} records at {start}, {} bytes) does not \
                     match the summary section",
                    op_name(so.group_opcode),
                    so.group_length
                )));
            }
        }
        Ok(())
    }

    fn check_spans(&self) -> Result<(), LogError> {
        let mut spans: Vec<&SwingSpan> = self.spans.values().collect();
        spans.sort_by_key(|s| (s.start_ns, s.end_ns));
        for w in spans.windows(2) {
            if w[1].start_ns <= w[0].end_ns {
                return Err(self.err(
                    Damage::Content,
                    format!(
                        "swings {} and {} overlap in log time ({} .. {} s and {} .. {} s): each \
                         swing must occupy its own time span",
                        w[0].swing,
                        w[1].swing,
                        secs(w[0].start_ns),
                        secs(w[0].end_ns),
                        secs(w[1].start_ns),
                        secs(w[1].end_ns)
                    ),
                ));
            }
        }
        let mut seen = HashSet::new();
        for s in &self.swings {
            if !seen.insert(s.swing) {
                return Err(self.err(
                    Damage::Content,
                    format!("swing {} has more than one {TOPIC_SWING} message", s.swing),
                ));
            }
        }
        Ok(())
    }

    fn report(&self) -> InspectReport {
        let mut topics: Vec<TopicStats> = self
            .channels
            .iter()
            .map(|(id, c)| {
                let acc = self.topic_acc.get(id);
                TopicStats {
                    topic: c.topic.clone(),
                    schema_name: self
                        .schemas
                        .get(&c.schema_id)
                        .map_or_else(String::new, |s| s.name.clone()),
                    message_count: acc.map_or(0, |a| a.count),
                    first_log_time_ns: acc.and_then(|a| a.first),
                    last_log_time_ns: acc.and_then(|a| a.last),
                }
            })
            .collect();
        topics.sort_by(|a, b| a.topic.cmp(&b.topic));
        let first = topics.iter().filter_map(|t| t.first_log_time_ns).min();
        let last = topics.iter().filter_map(|t| t.last_log_time_ns).max();
        let header = self.header.clone().unwrap_or(records::Header {
            profile: String::new(),
            library: String::new(),
        });
        InspectReport {
            path: self.path.to_owned(),
            file_size: self.bytes.len() as u64,
            profile: header.profile,
            library: header.library,
            chunk_count: self.chunks.len() as u64,
            message_count: self.message_count,
            topics,
            time_range_ns: first.zip(last),
            metadata: self
                .metadata
                .iter()
                .map(|(_, _, n, m)| (n.clone(), m.clone()))
                .collect(),
            swings: self.swings.clone(),
            swing_spans: self.spans.values().cloned().collect(),
        }
    }
}

#[cfg(test)]
mod short_name_tests {
    use super::short_controller;

    #[test]
    fn a_learned_hash_is_shortened_and_other_names_are_kept() {
        let hash = "0123456789abcdef".repeat(4);
        assert_eq!(
            short_controller(&format!("learned:{hash}")),
            "learned:0123456789ab…"
        );
        assert_eq!(short_controller("target"), "target");
        assert_eq!(short_controller("learned:abc"), "learned:abc");
        assert_eq!(
            short_controller("hip-1:not hex at all"),
            "hip-1:not hex at all"
        );
    }
}
