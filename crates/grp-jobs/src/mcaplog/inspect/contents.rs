//! Every record in order: schemas, channels, messages read into their schemas' types and in time
//! order, chunks and their message indexes.

use super::typed::{self, Typed};
use super::*;

impl<'a> Checker<'a> {
    pub(super) fn add_schema(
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
        if !(value.is_object() || value.is_boolean()) {
            return Err(self.err(
                Damage::Content,
                format!(
                    "schema `{}` (offset {pos}) is not a JSON Schema: one is an object or a \
                     boolean, this is {}",
                    s.name,
                    json_kind(&value)
                ),
            ));
        }
        self.schemas.insert(header.id, s);
        Ok(())
    }

    pub(super) fn add_channel(&mut self, pos: usize, ch: records::Channel) -> Result<(), LogError> {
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

    pub(super) fn message(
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
        let Some(schema_name) = self.schemas.get(&schema_id).map(|s| s.name.clone()) else {
            return Err(self.err(
                Damage::Content,
                format!("{}: its channel has no schema", here()),
            ));
        };
        let mut swing_msg = None;
        match typed::check(&schema_name, &value) {
            Err(e) => {
                return Err(self.err(
                    Damage::Content,
                    format!("{}: does not match its schema `{schema_name}`: {e}", here()),
                ));
            }
            Ok(Typed::Swing(m)) => swing_msg = Some(m),
            Ok(Typed::Stamps(stamps)) => {
                if let Some(s) = stamps.iter().find(|s| **s != FoxgloveTime::from_ns(t)) {
                    return Err(self.err(
                        Damage::Content,
                        format!(
                            "{}: its timestamp {{\"sec\":{},\"nsec\":{}}} is not its log time",
                            here(),
                            s.sec,
                            s.nsec
                        ),
                    ));
                }
            }
            Ok(Typed::Done) => {}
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
            let msg = match swing_msg {
                Some(m) => m,
                None => serde_json::from_value(value.clone()).map_err(|e| {
                    self.err(
                        Damage::Content,
                        format!("{}: not a swing summary: {e}", here()),
                    )
                })?,
            };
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

    pub(super) fn record(&mut self, rec: &Rec<'_>) -> Result<(), LogError> {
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

    pub(super) fn chunk(
        &mut self,
        rec: &Rec<'_>,
        header: records::ChunkHeader,
    ) -> Result<(), LogError> {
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
            let r = crate::mcaplog::bounds::parse_record(opcode, &data).map_err(|e| {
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
        // Message indexes refer to the chunk just before them: the previous chunk's message
        // list is no longer needed (its channels are, for `check_chunks_indexes_follow`), so
        // memory does not grow with the message count.
        if let Some(prev) = self.chunks.last_mut() {
            for list in prev.messages.values_mut() {
                *list = Vec::new();
            }
        }
        self.chunks.push(info);
        Ok(())
    }

    pub(super) fn message_index(
        &mut self,
        rec: &Rec<'_>,
        mi: records::MessageIndex,
    ) -> Result<(), LogError> {
        let path_err = |c: &Self, what: String| {
            Err(c.err(
                Damage::Index,
                format!("message index at offset {}: {what}; {REDO}", rec.pos),
            ))
        };
        // A message index belongs to the chunk just before it (only other indexes between).
        let prev_is_chunk_or_index = self
            .prev_op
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
}

/// What kind of JSON value `v` is, for messages.
fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}
