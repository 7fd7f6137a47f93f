//! The summary section against what was read (statistics, chunk, metadata and attachment
//! indexes, summary offsets), the swings' time spans, and the report.

use super::*;

impl<'a> Checker<'a> {
    pub(super) fn check_chunks_indexes_follow(&self) -> Result<(), LogError> {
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

    pub(super) fn summary_schema(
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

    pub(super) fn summary_channel(
        &mut self,
        pos: usize,
        ch: records::Channel,
    ) -> Result<(), LogError> {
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

    /// The summary (`recs`: its records, in file order) against what was read.
    pub(super) fn check_summary(&self, recs: &[Rec<'_>]) -> Result<(), LogError> {
        let idx = |what: String| self.err(Damage::Index, format!("{what}; {REDO}"));
        let (footer_pos, footer) = match &self.footer {
            Some((p, f)) => (*p, *f),
            None => return Err(idx("no footer".into())),
        };
        // Where the summary section starts, per the footer and per the records.
        let summary: Vec<&Rec<'_>> = recs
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

    pub(super) fn check_spans(&self) -> Result<(), LogError> {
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

    pub(super) fn report(&self) -> InspectReport {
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
            file_size: self.len,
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
