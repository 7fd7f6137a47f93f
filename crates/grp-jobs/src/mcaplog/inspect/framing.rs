//! The file's framing: magic and footer, the top-level record walk, the data-section and summary
//! CRCs, and reading records and chunks once their lengths are bounded.

use super::*;

impl<'a> Checker<'a> {
    pub(super) fn check_ends(&self) -> Result<(), LogError> {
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
    pub(super) fn walk(&mut self) -> Result<(), LogError> {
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
                    let footer = match crate::mcaplog::bounds::parse_record(opcode, body) {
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

    pub(super) fn check_crcs(&mut self) -> Result<(), LogError> {
        let data_end = self.data_end.unwrap_or(0);
        let rec = self.recs.iter().find(|r| r.pos == data_end).copied();
        let saved = match rec.map(|r| crate::mcaplog::bounds::parse_record(r.opcode, r.body)) {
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

    pub(super) fn parse(&self, rec: &Rec<'a>) -> Result<Record<'a>, LogError> {
        crate::mcaplog::bounds::parse_record(rec.opcode, rec.body).map_err(|e| {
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

    pub(super) fn chunk_header(&self, rec: &Rec<'a>) -> Result<records::ChunkHeader, LogError> {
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
    pub(super) fn decode_chunk(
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
}
