//! [`inspect`]: reads an MCAP log as a stream, checks it and summarizes it.
//!
//! The file is read twice from start to end by the mcap crate's sans-io `LinearReader`, never
//! held in memory: what is held is one top-level record (a chunk, at most
//! [`MAX_RECORD_BYTES`]) and its decompressed records, the summary section's records, and the
//! per-channel and per-swing tallies of the report. The first pass checks the framing (record
//! lengths bounded by the reader's record-length limit and by what the file holds) and the
//! data-section and summary CRCs (the reader's own validation); the second pass checks every
//! record. Records are parsed with `mcap::parse_record` once their length prefixes are bounded
//! by the record body (`bounds.rs`); chunks are decompressed and their CRCs checked by a second
//! `LinearReader` with a record-length limit.
//!
//! Order of checks: magic and footer; record framing; data-section and summary CRCs (a data
//! CRC mismatch is then located in a chunk when it is there); every record in order (chunk
//! CRCs, channels and schemas, every message read into the type of its schema (`typed.rs`),
//! time order, message indexes);
//! then the summary (statistics, chunk, metadata and attachment indexes, summary offsets)
//! against what was read; then the swings' time spans.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt;
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use mcap::records::{self, Record, op};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde_json::Value;

use super::messages::{FoxgloveTime, SwingMsg};
use super::{Damage, LogError, TOPIC_SWING};

mod report;
pub use report::*;
mod contents;
mod framing;
mod summary;
mod typed;

/// Largest decompressed chunk accepted (bytes). The writer's chunks are about 1 MiB; a bigger
/// declared size is treated as corruption rather than allocated.
const MAX_CHUNK_BYTES: u64 = 256 << 20;
/// Largest accepted ratio of a chunk's declared uncompressed size to its compressed size (plus
/// 64 KiB); JSON logs compress about 10–50×.
const MAX_COMPRESSION_RATIO: u64 = 4096;
/// Largest top-level record accepted (bytes): a chunk of 256 MiB (the largest decompressed chunk read) stored
/// uncompressed, with its header. A longer length prefix is corruption, never allocated.
pub const MAX_RECORD_BYTES: u64 = MAX_CHUNK_BYTES + (64 << 10);
const OPCODE_LEN: usize = 9;
const FOOTER_LEN: usize = OPCODE_LEN + 20;
/// The MCAP magic bytes every log starts (and ends) with.
pub const MAGIC: &[u8] = mcap::MAGIC;

/// Reads and checks the MCAP log at `path` as a stream (memory does not grow with the file's
/// size: it holds one record at a time, at most [`MAX_RECORD_BYTES`]); otherwise as
/// [`inspect_bytes`].
pub fn inspect(path: &Path) -> Result<InspectReport, LogError> {
    let (src, len) = open(path)?;
    let mut c = Checker::new(path, src, len);
    c.run()?;
    Ok(c.report())
}

/// [`inspect`], handing every message to `sink` as [`inspect_bytes_with`] does.
pub fn inspect_with<'a>(
    path: &'a Path,
    sink: &'a mut MessageSink<'a>,
) -> Result<InspectReport, LogError> {
    let (src, len) = open(path)?;
    let mut c = Checker::new(path, src, len);
    c.sink = Some(sink);
    c.run()?;
    Ok(c.report())
}

/// The log at `path` as a seekable stream and its length. A file that is not a regular one
/// (a pipe, a device) cannot be read twice: its first 8 bytes are read, to say what it is not
/// when they are not the MCAP magic, and an MCAP stream is refused with what to do.
fn open<'a>(path: &Path) -> Result<(Box<dyn Source + 'a>, u64), LogError> {
    let io = |source| {
        LogError::Input(crate::input::InputError::Io {
            what: "MCAP log",
            path: path.to_owned(),
            source,
        })
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::other(
            "it is a directory; give the file inside it",
        )));
    }
    if meta.is_file() {
        return Ok((Box::new(std::io::BufReader::new(file)), meta.len()));
    }
    let mut head = Vec::new();
    file.take(MAGIC.len() as u64)
        .read_to_end(&mut head)
        .map_err(io)?;
    if head != MAGIC {
        let len = head.len() as u64;
        return Ok((Box::new(std::io::Cursor::new(head)), len));
    }
    Err(io(std::io::Error::other(
        "it is a pipe or a device, not a regular file; grp reads MCAP logs from files (it reads \
         them twice): save the stream to a file first",
    )))
}

/// Checks `bytes`, the contents of the MCAP log `path` (used in messages only), and summarizes
/// it. Any damage or departure from the project's conventions is a [`LogError::Damaged`]
/// saying what and where; arbitrary bytes never make it panic.
pub fn inspect_bytes(path: &Path, bytes: &[u8]) -> Result<InspectReport, LogError> {
    let mut c = Checker::new(
        path,
        Box::new(std::io::Cursor::new(bytes)),
        bytes.len() as u64,
    );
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
    let mut c = Checker::new(
        path,
        Box::new(std::io::Cursor::new(bytes)),
        bytes.len() as u64,
    );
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

/// A record of the summary section, kept for the checks after the data section.
struct OwnedRec {
    pos: usize,
    opcode: u8,
    body: Vec<u8>,
}

/// What is inspected: a file or a slice, read from start to end by each pass.
trait Source: Read + Seek {}
impl<T: Read + Seek> Source for T {}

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
    /// The bytes, taken out while a pass reads them.
    src: Option<Box<dyn Source + 'a>>,
    len: u64,
    /// The summary section's records (read in the first pass).
    summary_recs: Vec<OwnedRec>,
    /// Records read so far in the current pass.
    record_count: u64,
    /// Opcode of the record before the one being checked.
    prev_op: Option<u8>,
    /// A data-section CRC mismatch (stored, computed) found by the first pass.
    data_crc_mismatch: Option<(u32, u32)>,
    data_end: Option<usize>,
    summary_start: Option<usize>,
    footer: Option<(usize, records::Footer)>,
    header: Option<records::Header>,
    schemas: HashMap<u16, SchemaRec>,
    channels: HashMap<u16, ChannelRec>,
    chunks: Vec<ChunkInfo>,
    metadata: Vec<(usize, u64, String, BTreeMap<String, String>)>,
    attachments: u64,
    topic_acc: HashMap<u16, TopicAcc>,
    message_count: u64,
    last_log_time: Option<u64>,
    swings: Vec<SwingMsg>,
    spans: BTreeMap<u32, SwingSpan>,
    sink: Option<&'a mut MessageSink<'a>>,
}

impl<'a> Checker<'a> {
    fn new(path: &'a Path, src: Box<dyn Source + 'a>, len: u64) -> Self {
        Checker {
            path,
            src: Some(src),
            len,
            summary_recs: Vec::new(),
            record_count: 0,
            prev_op: None,
            data_crc_mismatch: None,
            data_end: None,
            summary_start: None,
            footer: None,
            header: None,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            chunks: Vec::new(),
            metadata: Vec::new(),
            attachments: 0,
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
        self.check_records()?;
        self.check_chunks_indexes_follow()?;
        let summary = std::mem::take(&mut self.summary_recs);
        let recs: Vec<Rec<'_>> = summary
            .iter()
            .map(|r| Rec {
                pos: r.pos,
                opcode: r.opcode,
                body: &r.body,
            })
            .collect();
        self.check_summary(&recs)?;
        drop(recs);
        self.summary_recs = summary;
        self.check_spans()
    }
}
