//! The file's framing: magic and footer, the top-level records streamed through the mcap
//! crate's `LinearReader` (which bounds every record's length and validates the data-section
//! and summary CRCs), and reading records and chunks once their lengths are bounded.

use std::io::SeekFrom;

use super::*;

/// Bytes asked of the source per read; the reader asks for what it needs, at most this.
const READ_SIZE: usize = 1 << 16;

/// How a pass over the top-level records ended: all read, or the reader's error at the record
/// starting at that offset.
type PassEnd = Result<(), (u64, mcap::McapError)>;

impl<'a> Checker<'a> {
    fn io_err(&self, source: std::io::Error) -> LogError {
        LogError::Io {
            action: "read",
            path: self.path.to_owned(),
            source,
        }
    }

    /// `n` bytes at `offset` (fewer at the end of the file).
    fn read_at(&mut self, offset: u64, n: usize) -> Result<Vec<u8>, LogError> {
        let mut src = self
            .src
            .take()
            .ok_or_else(|| self.io_err(std::io::Error::other("busy")))?;
        let mut out = vec![0u8; n];
        let res = src.seek(SeekFrom::Start(offset)).and_then(|_| {
            let mut got = 0;
            while got < n {
                match src.read(&mut out[got..]) {
                    Ok(0) => break,
                    Ok(k) => got += k,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(e) => return Err(e),
                }
            }
            Ok(got)
        });
        self.src = Some(src);
        let got = res.map_err(|e| self.io_err(e))?;
        out.truncate(got);
        Ok(out)
    }

    /// Reads the file from its start through a `LinearReader` with `options` (chunks are
    /// emitted whole, records are limited to [`MAX_RECORD_BYTES`]), calling `visit` on each
    /// top-level record with its offset, in file order.
    fn pass(
        &mut self,
        options: LinearReaderOptions,
        mut visit: impl FnMut(&mut Self, &Rec<'_>) -> Result<(), LogError>,
    ) -> Result<PassEnd, LogError> {
        let mut src = self
            .src
            .take()
            .ok_or_else(|| self.io_err(std::io::Error::other("busy")))?;
        let res = (|| {
            src.seek(SeekFrom::Start(0)).map_err(|e| self.io_err(e))?;
            let mut reader = LinearReader::new_with_options(
                options
                    .with_emit_chunks(true)
                    .with_record_length_limit(MAX_RECORD_BYTES as usize),
            );
            let mut pos = MAGIC.len() as u64;
            while let Some(event) = reader.next_event() {
                match event {
                    Ok(LinearReadEvent::ReadRequest(n)) => {
                        let buf = reader.insert(n.min(READ_SIZE));
                        let got = loop {
                            match src.read(buf) {
                                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                                other => break other,
                            }
                        }
                        .map_err(|e| self.io_err(e))?;
                        reader.notify_read(got);
                    }
                    Ok(LinearReadEvent::Record { opcode, data }) => {
                        let rec = Rec {
                            pos: pos as usize,
                            opcode,
                            body: data,
                        };
                        self.record_count += 1;
                        visit(self, &rec)?;
                        self.prev_op = Some(opcode);
                        pos += (OPCODE_LEN + data.len()) as u64;
                    }
                    Err(e) => return Ok(Err((pos, e))),
                }
            }
            Ok(Ok(()))
        })();
        self.src = Some(src);
        self.record_count = 0;
        self.prev_op = None;
        res
    }

    pub(super) fn check_ends(&mut self) -> Result<(), LogError> {
        let head = self.read_at(0, MAGIC.len())?;
        let tail_len = MAGIC.len() + FOOTER_LEN;
        let tail_at = self.len.saturating_sub(tail_len as u64);
        let tail = self.read_at(tail_at, tail_len)?;
        let len = self.len;
        if len == 0 {
            return Err(self.err(
                Damage::Empty,
                format!(
                    "empty file (0 bytes), not an MCAP log: the writer was interrupted; {REDO}"
                ),
            ));
        }
        if !head.starts_with(MAGIC) {
            if MAGIC.starts_with(&head) {
                return Err(self.err(
                    Damage::Truncated,
                    format!(
                        "truncated: only {len} bytes, no footer — the writer was interrupted; {REDO}"
                    ),
                ));
            }
            let hex: Vec<String> = head.iter().take(8).map(|x| format!("{x:02x}")).collect();
            return Err(self.err(
                Damage::NotMcap,
                format!(
                    "not an MCAP file: it does not start with the MCAP magic bytes (starts with {})",
                    hex.join(" ")
                ),
            ));
        }
        if len < (MAGIC.len() + FOOTER_LEN + MAGIC.len()) as u64 || !tail.ends_with(MAGIC) {
            return Err(self.err(
                Damage::Truncated,
                format!(
                    "truncated: no footer — the writer was interrupted; {REDO} ({len} bytes, no end \
                     magic)"
                ),
            ));
        }
        if tail[0] != op::FOOTER || tail[1..OPCODE_LEN] != 20u64.to_le_bytes() {
            return Err(self.err(
                Damage::Truncated,
                format!(
                    "truncated or corrupt: no footer record before the end magic (expected at \
                     offset {tail_at}) — the writer was interrupted or the file was damaged; {REDO}"
                ),
            ));
        }
        Ok(())
    }

    /// The first pass: the framing of the top-level records and the CRCs the reader checks.
    /// Keeps the summary section's records; a data-section CRC mismatch is kept for
    /// [`check_crcs`](Self::check_crcs), which names the damaged chunk.
    pub(super) fn walk(&mut self) -> Result<(), LogError> {
        let end = self.len as usize - MAGIC.len();
        let options = LinearReaderOptions::default()
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true);
        let ended = self.pass(options, |c, rec| {
            let pos = rec.pos;
            let opcode = rec.opcode;
            if c.record_count == 1 && opcode != op::HEADER {
                return Err(c.err(
                    Damage::Corrupt,
                    format!(
                        "the first record (offset {pos}) is a {}, not a Header: the file is corrupt",
                        op_name(opcode)
                    ),
                ));
            }
            let next = pos + OPCODE_LEN + rec.body.len();
            match opcode {
                op::DATA_END => {
                    if c.data_end.is_some() {
                        return Err(c.err(
                            Damage::Corrupt,
                            format!("second Data End record at offset {pos}"),
                        ));
                    }
                    c.data_end = Some(pos);
                    if next < end - FOOTER_LEN {
                        c.summary_start = Some(next);
                    }
                }
                op::FOOTER => {
                    if next != end {
                        return Err(c.err(
                            Damage::Corrupt,
                            format!("Footer record at offset {pos} is not the last record"),
                        ));
                    }
                    let footer = match crate::mcaplog::bounds::parse_record(opcode, rec.body) {
                        Ok(Record::Footer(f)) => f,
                        _ => {
                            return Err(c.err(
                                Damage::Corrupt,
                                format!("malformed Footer record at offset {pos}"),
                            ));
                        }
                    };
                    c.footer = Some((pos, footer));
                }
                _ if c.data_end.is_some() => c.summary_recs.push(OwnedRec {
                    pos,
                    opcode,
                    body: rec.body.to_vec(),
                }),
                _ => {}
            }
            Ok(())
        })?;
        match ended {
            Ok(()) => {}
            Err((_, mcap::McapError::BadDataCrc { saved, calculated })) => {
                self.data_crc_mismatch = Some((saved, calculated));
                return Ok(());
            }
            Err((_, mcap::McapError::BadSummaryCrc { saved, calculated })) => {
                let start = self.summary_start.unwrap_or(0);
                return Err(self.err(
                    Damage::Crc,
                    format!(
                        "summary section CRC mismatch (stored {saved:08x}, computed \
                         {calculated:08x}, section at offset {start}): the summary is damaged; \
                         {REDO}"
                    ),
                ));
            }
            Err((pos, e)) => return Err(self.framing_err(pos, e)?),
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

    /// What the reader's error at the record starting at `pos` means.
    fn framing_err(&mut self, pos: u64, e: mcap::McapError) -> Result<LogError, LogError> {
        let end = self.len - MAGIC.len() as u64;
        if pos + OPCODE_LEN as u64 > end {
            return Ok(self.err(
                Damage::Corrupt,
                format!(
                    "record at offset {pos} is cut off by the end magic: the file is corrupt; \
                     {REDO}"
                ),
            ));
        }
        let head = self.read_at(pos, OPCODE_LEN)?;
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&head[1..OPCODE_LEN]);
        let len = u64::from_le_bytes(len_bytes);
        let avail = end - pos - OPCODE_LEN as u64;
        let name = op_name(head[0]);
        Ok(if len > avail {
            self.err(
                Damage::Corrupt,
                format!(
                    "{name} record at offset {pos} claims {len} bytes but only {avail} remain: the \
                     file is corrupt; {REDO}"
                ),
            )
        } else if len > MAX_RECORD_BYTES {
            self.err(
                Damage::Corrupt,
                format!(
                    "{name} record at offset {pos} claims {len} bytes, more than the {} MiB a \
                     record of a grp log may have (MAX_RECORD_BYTES): the file is corrupt; {REDO}",
                    MAX_RECORD_BYTES >> 20
                ),
            )
        } else {
            self.err(
                Damage::Corrupt,
                format!("{name} record at offset {pos}: {e}: the file is corrupt; {REDO}"),
            )
        })
    }

    /// After the first pass: the data-section CRC mismatch it found, located in a chunk when
    /// the damage is in one (a third pass, decoding the chunks), and the summary's bounds.
    pub(super) fn check_crcs(&mut self) -> Result<(), LogError> {
        let data_end = self.data_end.unwrap_or(0);
        if let Some((saved, calculated)) = self.data_crc_mismatch {
            let options = LinearReaderOptions::default();
            let ended = self.pass(options, |c, rec| {
                if rec.opcode == op::CHUNK {
                    let header = c.chunk_header(rec)?;
                    c.decode_chunk(rec, &header, |_, _, _| Ok(()))?;
                }
                Ok(())
            })?;
            if let Err((pos, e)) = ended {
                return Err(self.framing_err(pos, e)?);
            }
            return Err(self.err(
                Damage::Crc,
                format!(
                    "data section CRC mismatch (stored {saved:08x}, computed {calculated:08x}): \
                     a byte outside the chunks, before offset {data_end}, is damaged; {REDO}"
                ),
            ));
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
        }
        Ok(())
    }

    /// The second pass: every record in order ([`record`](Self::record)).
    pub(super) fn check_records(&mut self) -> Result<(), LogError> {
        let ended = self.pass(LinearReaderOptions::default(), |c, rec| c.record(rec))?;
        match ended {
            Ok(()) => Ok(()),
            Err((pos, e)) => Err(self.framing_err(pos, e)?),
        }
    }

    pub(super) fn parse<'r>(&self, rec: &Rec<'r>) -> Result<Record<'r>, LogError> {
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

    pub(super) fn chunk_header(&self, rec: &Rec<'_>) -> Result<records::ChunkHeader, LogError> {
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
        rec: &Rec<'_>,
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
        let mut prefix = [0u8; OPCODE_LEN];
        prefix[0] = rec.opcode;
        prefix[1..].copy_from_slice(&(rec.body.len() as u64).to_le_bytes());
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_emit_chunks(false)
                .with_prevalidate_chunk_crcs(true)
                .with_validate_chunk_crcs(true)
                .with_record_length_limit(MAX_CHUNK_BYTES as usize),
        );
        let mut prefix: &[u8] = &prefix;
        let mut remaining = rec.body;
        let mut offset = 0u64;
        let mut inner_records = 0u64;
        while let Some(event) = reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let from = if prefix.is_empty() {
                        &mut remaining
                    } else {
                        &mut prefix
                    };
                    let n = n.min(from.len());
                    reader.insert(n).copy_from_slice(&from[..n]);
                    reader.notify_read(n);
                    *from = &from[n..];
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
