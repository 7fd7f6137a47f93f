//! MCAP with JSON messages: each message on one topic is a row; `--obs` / `--act` name fields.
//!
//! A field is a path into the message's JSON: keys joined by `.`, array elements as `[i]`
//! (`layers[1].responsibility`). A field whose value is an array of numbers stands for its
//! elements, columns `field[0]` … (the same length in every message). A field may name another
//! topic, as Foxglove's message paths do: `/swingleg/target.hip_torque_nm` — the topic is what
//! precedes the first `.` after the last `/`; its value is taken from that topic's message with
//! the same log time as the row's. The rows' topic is `--topic`, else the topic of the first
//! observation field that names one. The file is read once, as a stream; chunks are
//! decompressed and their CRCs checked by the mcap crate's reader, records are parsed here with
//! every length checked against the record.

use std::collections::HashMap;
use std::fs::File;
use std::io::Read;
use std::path::Path;

use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde_json::Value;

use super::{Columns, FileError, MAX_ARRAY_BYTES, Role, RowKind, Table, key_of, label_of};

mod path;
use path::{Extracted, FieldPath};

fn corrupt(path: &Path, detail: impl ToString) -> FileError {
    FileError::Corrupt {
        path: path.to_path_buf(),
        format: "MCAP",
        detail: detail.to_string(),
    }
}

/// One record of interest, parsed by hand so that no length prefix is trusted.
enum Rec<'a> {
    Channel {
        id: u16,
        topic: &'a str,
        encoding: &'a str,
    },
    Message {
        channel: u16,
        log_time: u64,
        data: &'a [u8],
    },
}

fn parse(opcode: u8, b: &[u8]) -> Option<Rec<'_>> {
    let u16_at = |i: usize| Some(u16::from_le_bytes(b.get(i..i + 2)?.try_into().ok()?));
    let u32_at = |i: usize| Some(u32::from_le_bytes(b.get(i..i + 4)?.try_into().ok()?));
    let u64_at = |i: usize| Some(u64::from_le_bytes(b.get(i..i + 8)?.try_into().ok()?));
    let str_at = |i: usize| -> Option<(&str, usize)> {
        let len = u32_at(i)? as usize;
        let s = b.get(i + 4..(i + 4).checked_add(len)?)?;
        Some((std::str::from_utf8(s).ok()?, i + 4 + len))
    };
    match opcode {
        0x04 => {
            let id = u16_at(0)?;
            let (topic, next) = str_at(4)?;
            let (encoding, _) = str_at(next)?;
            Some(Rec::Channel {
                id,
                topic,
                encoding,
            })
        }
        0x05 => Some(Rec::Message {
            channel: u16_at(0)?,
            log_time: u64_at(6)?,
            data: b.get(22..)?,
        }),
        _ => None,
    }
}

/// Calls `each` on every record of the file, in file order.
fn stream(
    path: &Path,
    mut each: impl FnMut(u8, &[u8]) -> Result<(), FileError>,
) -> Result<(), FileError> {
    let mut file = File::open(path).map_err(|source| FileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let options = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_record_length_limit(MAX_ARRAY_BYTES as usize);
    let mut reader = LinearReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| corrupt(path, e))? {
            LinearReadEvent::ReadRequest(need) => {
                let n = file
                    .read(reader.insert(need))
                    .map_err(|source| FileError::Io {
                        path: path.to_path_buf(),
                        source,
                    })?;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { data, opcode } => each(opcode, data)?,
        }
    }
    Ok(())
}

pub(super) fn topics(path: &Path) -> Result<Vec<String>, FileError> {
    let mut topics: Vec<String> = Vec::new();
    stream(path, |op, data| {
        if let Some(Rec::Channel { topic, .. }) = parse(op, data)
            && !topics.iter().any(|t| t == topic)
        {
            topics.push(topic.to_string());
        }
        Ok(())
    })?;
    Ok(topics)
}

/// The fields of one row read from one message.
type Row = Vec<Extracted>;

/// What is read from the file: each topic's fields, by topic.
struct Reading {
    /// The fields, in the order obs, act, episode, labels.
    fields: Vec<FieldPath>,
    /// The rows' topic.
    topic: String,
    /// Per rows' message: its log time and the fields on the rows' topic (others `Missing`).
    rows: Vec<(u64, Row)>,
    /// Other topics' messages by log time (the first message at a time is kept).
    others: HashMap<String, HashMap<u64, Row>>,
}

pub(super) fn read(path: &Path, cols: &Columns) -> Result<Table, FileError> {
    let mut fields = Vec::new();
    for (role, list) in [(Role::Obs, &cols.obs), (Role::Act, &cols.act)] {
        if list.is_empty() {
            return Err(FileError::NoColumns {
                path: path.to_path_buf(),
                role,
                available: topics(path)?,
            });
        }
        for given in list {
            fields.push(FieldPath::parse(path, role, given)?);
        }
    }
    for (role, given) in [(Role::Episode, &cols.episode), (Role::Labels, &cols.labels)] {
        if let Some(given) = given {
            fields.push(FieldPath::parse(path, role, given)?);
        }
    }
    let topic = cols
        .topic
        .clone()
        .or_else(|| fields.iter().find_map(|f| f.topic.clone()));
    let Some(topic) = topic else {
        return Err(FileError::NoTopic {
            path: path.to_path_buf(),
            available: topics(path)?,
        });
    };
    let mut r = Reading {
        fields,
        topic,
        rows: Vec::new(),
        others: HashMap::new(),
    };
    for f in &r.fields {
        let t = f.topic.as_deref().unwrap_or(&r.topic);
        if t != r.topic {
            r.others.entry(t.to_string()).or_default();
        }
    }
    let mut channels: HashMap<u16, String> = HashMap::new();
    let mut seen: Vec<String> = Vec::new();
    let mut counts: HashMap<String, usize> = HashMap::new();
    stream(path, |op, data| {
        match parse(op, data) {
            Some(Rec::Channel {
                id,
                topic,
                encoding,
            }) => {
                if !seen.iter().any(|t| t == topic) {
                    seen.push(topic.to_string());
                }
                let wanted = topic == r.topic || r.others.contains_key(topic);
                if wanted && encoding != "json" {
                    return Err(FileError::Corrupt {
                        path: path.to_path_buf(),
                        format: "MCAP",
                        detail: format!(
                            "messages on {topic} are {encoding:?}; only JSON messages are read \
                             (docs/fit-files.md)"
                        ),
                    });
                }
                if wanted {
                    channels.insert(id, topic.to_string());
                }
            }
            Some(Rec::Message {
                channel,
                log_time,
                data,
            }) => {
                let Some(topic) = channels.get(&channel) else {
                    return Ok(());
                };
                let k = counts.entry(topic.clone()).or_default();
                let at = format!("message {k} on {topic} (log time {log_time} ns)");
                *k += 1;
                let value: Value = serde_json::from_slice(data)
                    .map_err(|e| corrupt(path, format!("{at} is not JSON: {e}")))?;
                let row: Row = r
                    .fields
                    .iter()
                    .map(|f| {
                        if f.topic.as_deref().unwrap_or(&r.topic) == topic {
                            f.extract(path, &at, &value)
                        } else {
                            Ok(Extracted::Missing)
                        }
                    })
                    .collect::<Result<_, _>>()?;
                if *topic == r.topic {
                    r.rows.push((log_time, row));
                } else if let Some(m) = r.others.get_mut(topic) {
                    m.entry(log_time).or_insert(row);
                }
            }
            None => {}
        }
        Ok(())
    })?;
    for t in std::iter::once(&r.topic).chain(r.others.keys()) {
        if !seen.contains(t) {
            return Err(FileError::MissingTopic {
                path: path.to_path_buf(),
                topic: t.clone(),
                available: seen,
            });
        }
    }
    r.into_table(path)
}

impl Reading {
    /// Joins each row with the other topics' messages of its log time and lays out the table.
    fn into_table(mut self, path: &Path) -> Result<Table, FileError> {
        for (i, (t, row)) in self.rows.iter_mut().enumerate() {
            for (k, f) in self.fields.iter().enumerate() {
                let Some(topic) = f.topic.as_ref().filter(|t| **t != self.topic) else {
                    continue;
                };
                let other = self.others.get(topic).and_then(|m| m.get(t));
                let Some(other) = other else {
                    return Err(FileError::Ragged {
                        path: path.to_path_buf(),
                        detail: format!(
                            "message {i} on {} (log time {t} ns) has no message on {topic} at \
                             the same log time, for field {:?}",
                            self.topic, f.given
                        ),
                    });
                };
                row[k] = other[k].clone();
            }
        }
        self.layout(path)
    }

    fn layout(self, path: &Path) -> Result<Table, FileError> {
        let at = |i: usize, t: u64| format!("message {i} on {} (log time {t} ns)", self.topic);
        // Column names from the first row: an array field expands to its elements.
        let first = self.rows.first().map(|(_, r)| r.as_slice()).unwrap_or(&[]);
        let mut names: [Vec<String>; 2] = [Vec::new(), Vec::new()];
        let mut widths = Vec::new();
        for (k, f) in self.fields.iter().enumerate() {
            let w = match first.get(k) {
                Some(Extracted::Array(v)) => v.len(),
                _ => 1,
            };
            widths.push(w);
            let side = match f.role {
                Role::Obs => 0,
                Role::Act => 1,
                _ => continue,
            };
            match first.get(k) {
                Some(Extracted::Array(v)) => {
                    names[side].extend((0..v.len()).map(|e| format!("{}[{e}]", f.given)))
                }
                _ => names[side].push(f.given.clone()),
            }
        }
        let [obs_names, act_names] = names;
        let mut table = Table::new(obs_names, act_names, RowKind::Message);
        table.context = self.topic.clone();
        let (mut keys, mut labels) = (Vec::new(), Vec::new());
        for (i, (t, row)) in self.rows.iter().enumerate() {
            for (k, (f, v)) in self.fields.iter().zip(row).enumerate() {
                let out = match f.role {
                    Role::Obs => &mut table.obs,
                    Role::Act => &mut table.act,
                    Role::Episode => {
                        keys.push(match v {
                            Extracted::Number(x) => key_of(*x),
                            Extracted::Text(s) => s.clone(),
                            _ => String::new(),
                        });
                        continue;
                    }
                    Role::Labels => {
                        let x = match v {
                            Extracted::Number(x) => *x,
                            _ => f64::NAN,
                        };
                        labels.push(label_of(x).ok_or_else(|| FileError::BadValue {
                            path: path.to_path_buf(),
                            at: at(i, *t),
                            column: f.given.clone(),
                            value: x.to_string(),
                            why: "is not an integer label",
                        })?);
                        continue;
                    }
                };
                match v {
                    Extracted::Number(x) if widths[k] == 1 => out.push(*x),
                    Extracted::Array(a) if a.len() == widths[k] => out.extend_from_slice(a),
                    other => {
                        return Err(FileError::Ragged {
                            path: path.to_path_buf(),
                            detail: format!(
                                "field {:?} has {} value(s) in {}, {} in the first message",
                                f.given,
                                other.width(),
                                at(i, *t),
                                widths[k]
                            ),
                        });
                    }
                }
            }
            table.tags.push(*t);
        }
        for f in &self.fields {
            match f.role {
                Role::Episode => table.episode = Some((f.given.clone(), std::mem::take(&mut keys))),
                Role::Labels => table.labels = Some(std::mem::take(&mut labels)),
                _ => {}
            }
        }
        Ok(table)
    }
}
