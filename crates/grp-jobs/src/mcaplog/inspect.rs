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

mod report;
pub use report::*;
mod contents;
mod framing;
mod summary;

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
}
