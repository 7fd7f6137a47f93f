//! Length prefixes checked before a record is parsed: the one hand-written part of reading
//! MCAP that stays, because the mcap crate does not check them.
//!
//! `mcap::parse_record` (mcap 0.26.0) reserves memory for a string, byte array or map from the
//! length prefix written in the file before it reads the bytes, so a damaged prefix (say 3.3 GB
//! in a 40-byte Header) makes it allocate that much. The `LinearReader` bounds a record's own
//! length (its record-length limit) but not the prefixes inside the record. Reproducer, to
//! report upstream: `fuzz/regressions/mcap_inspect-oom-header-string-length.mcap`, a Header
//! record whose string length prefix claims far more bytes than the record holds;
//! `parse_record(0x01, body)` on its body reserves the 3.3 GB the prefix claims before it
//! reads (under `ulimit -v 1000000`: `memory allocation of 3327983616 bytes failed`, exit 134).
//! [`parse_record`] first walks the record's layout (MCAP spec, records section) and checks
//! that every length prefix fits in what is left of the record body; only then is the record
//! parsed.
//!
//! The fixed-size parts come from the specification's field tables (<https://mcap.dev/spec>,
//! format version 0): `uint16` 2 bytes, `uint32` 4, `uint64` and `Timestamp` 8, `uint8` 1. A
//! test writes every record type with the mcap crate's writer and checks that each layout
//! covers its record exactly.

use mcap::records::Record;

#[derive(Clone, Copy)]
enum Field {
    Fixed(usize),
    /// u32 length, then that many bytes (strings, byte arrays, maps of fixed-size entries).
    Len32,
    /// u32 length, then string → string entries.
    StringMap,
    /// u64 length, then that many bytes.
    Len64,
    /// The rest of the record (a Message's data).
    Rest,
}

use Field::*;

/// The fields of each record type in order (MCAP spec, "Records"); unknown opcodes have no
/// layout to check. The spec lets later versions append fields to a record, so bytes after the
/// last known field are not an error.
fn layout(opcode: u8) -> &'static [Field] {
    match opcode {
        // Header: profile, library.
        0x01 => &[Len32, Len32],
        // Footer: summary_start u64, summary_offset_start u64, summary_crc u32.
        0x02 => &[Fixed(20)],
        // Schema: id u16, name, encoding, data (u32-prefixed bytes).
        0x03 => &[Fixed(2), Len32, Len32, Len32],
        // Channel: id u16, schema_id u16, topic, message_encoding, metadata.
        0x04 => &[Fixed(4), Len32, Len32, StringMap],
        // Message: channel_id u16, sequence u32, log_time, publish_time, then the data.
        0x05 => &[Fixed(22), Rest],
        // Chunk: message_start_time, message_end_time, uncompressed_size u64,
        // uncompressed_crc u32, compression, records (u64-prefixed bytes).
        0x06 => &[Fixed(28), Len32, Len64],
        // Message Index: channel_id u16, records (u32-prefixed array of (Timestamp, u64)).
        0x07 => &[Fixed(2), Len32],
        // Chunk Index: message_start_time, message_end_time, chunk_start_offset u64,
        // chunk_length u64, message_index_offsets (u32-prefixed map u16 → u64),
        // message_index_length u64, compression, compressed_size u64, uncompressed_size u64.
        0x08 => &[Fixed(32), Len32, Fixed(8), Len32, Fixed(16)],
        // Attachment: log_time, create_time, name, media_type, data (u64-prefixed), crc u32.
        0x09 => &[Fixed(16), Len32, Len32, Len64, Fixed(4)],
        // Attachment Index: offset u64, length u64, log_time, create_time, data_size u64, name,
        // media_type.
        0x0A => &[Fixed(40), Len32, Len32],
        // Statistics: message_count u64, schema_count u16, channel_count u32,
        // attachment_count u32, metadata_count u32, chunk_count u32, message_start_time,
        // message_end_time (8 + 2 + 4·4 + 8 + 8 = 42 bytes), channel_message_counts
        // (u32-prefixed map u16 → u64).
        0x0B => &[Fixed(42), Len32],
        // Metadata: name, metadata.
        0x0C => &[Len32, StringMap],
        // Metadata Index: offset u64, length u64, name.
        0x0D => &[Fixed(16), Len32],
        // Summary Offset: group_opcode u8, group_start u64, group_length u64.
        0x0E => &[Fixed(17)],
        // Data End: data_section_crc u32.
        0x0F => &[Fixed(4)],
        _ => &[],
    }
}

fn take(body: &[u8], at: usize, n: usize) -> Result<usize, String> {
    let end = at
        .checked_add(n)
        .filter(|&e| e <= body.len())
        .ok_or_else(|| {
            format!(
                "a field at byte {at} of the record needs {n} bytes but only {} remain",
                body.len().saturating_sub(at)
            )
        })?;
    Ok(end)
}

fn prefixed(body: &[u8], at: usize, width: usize) -> Result<(usize, usize), String> {
    let start = take(body, at, width)?;
    let mut raw = [0u8; 8];
    raw[..width].copy_from_slice(&body[at..start]);
    let len = u64::from_le_bytes(raw);
    let len = usize::try_from(len)
        .map_err(|_| format!("length prefix {len} at byte {at} is too large"))?;
    let end = take(body, start, len).map_err(|_| {
        format!(
            "length prefix at byte {at} claims {len} bytes but only {} remain in the record",
            body.len() - start
        )
    })?;
    Ok((start, end))
}

/// Checks every length prefix of a record body against the body's size.
pub fn check_lengths(opcode: u8, body: &[u8]) -> Result<(), String> {
    known_len(opcode, body).map(|_| ())
}

/// Walks the known fields of a record body (checking every length prefix) and returns where
/// the last one ends.
fn known_len(opcode: u8, body: &[u8]) -> Result<usize, String> {
    let mut at = 0;
    for field in layout(opcode) {
        at = match *field {
            Fixed(n) => take(body, at, n)?,
            Len32 => prefixed(body, at, 4)?.1,
            Len64 => prefixed(body, at, 8)?.1,
            StringMap => {
                let (mut entry, end) = prefixed(body, at, 4)?;
                while entry < end {
                    let inner = &body[..end];
                    entry = prefixed(inner, entry, 4)?.1;
                    entry = prefixed(inner, entry, 4)?.1;
                }
                end
            }
            Rest => body.len(),
        };
    }
    Ok(at)
}

/// [`check_lengths`], then `mcap::parse_record`.
pub fn parse_record(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    check_lengths(opcode, body)?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(profile: &[u8], library: &[u8]) -> Vec<u8> {
        let mut b = Vec::new();
        for s in [profile, library] {
            b.extend_from_slice(&(s.len() as u32).to_le_bytes());
            b.extend_from_slice(s);
        }
        b
    }

    #[test]
    fn a_valid_header_parses() {
        let body = header(b"", b"grp");
        assert!(matches!(parse_record(0x01, &body), Ok(Record::Header(_))));
    }

    #[test]
    fn a_length_prefix_past_the_body_is_refused_before_parsing() {
        let mut body = header(b"", b"grp");
        body[4..8].copy_from_slice(&3_300_000_000u32.to_le_bytes());
        let e = parse_record(0x01, &body).unwrap_err();
        assert!(e.contains("claims 3300000000 bytes"), "{e}");
    }

    #[test]
    fn string_map_entries_are_bounded_too() {
        // Metadata: name "m", then a map whose single key claims far more than the map holds.
        let mut body = Vec::new();
        body.extend_from_slice(&1u32.to_le_bytes());
        body.push(b'm');
        body.extend_from_slice(&8u32.to_le_bytes());
        body.extend_from_slice(&u32::MAX.to_le_bytes());
        body.extend_from_slice(&0u32.to_le_bytes());
        assert!(check_lengths(0x0C, &body).is_err());
    }

    /// Every record of an MCAP byte stream (opcode, body), descending into uncompressed chunks.
    fn records(mut bytes: &[u8], out: &mut Vec<(u8, Vec<u8>)>) {
        while !bytes.is_empty() {
            let opcode = bytes[0];
            let len = u64::from_le_bytes(bytes[1..9].try_into().unwrap()) as usize;
            let body = &bytes[9..9 + len];
            if opcode == 0x06 {
                // Fixed(28), compression (empty: uncompressed), records.
                let clen = u32::from_le_bytes(body[28..32].try_into().unwrap()) as usize;
                assert_eq!(clen, 0, "the test writes uncompressed chunks");
                records(&body[32 + 8..], out);
            }
            out.push((opcode, body.to_vec()));
            bytes = &bytes[9 + len..];
        }
    }

    /// Writes a log holding every record type of the spec (0x01 to 0x0F) with the mcap crate,
    /// times past 2³² ns and several channels (so that the statistics' counts map is not empty),
    /// and checks that each record's layout covers its body exactly: a fixed part sized wrong
    /// would read a length prefix from the wrong bytes.
    #[test]
    fn every_record_layout_matches_what_the_mcap_writer_writes() {
        use std::collections::BTreeMap;
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(64))
            .create(&mut buf)
            .unwrap();
        let schema = w.add_schema("s", "jsonschema", b"{}").unwrap();
        let meta = BTreeMap::from([("k".to_string(), "v".to_string())]);
        let channels = [
            w.add_channel(schema, "/a", "json", &meta).unwrap(),
            w.add_channel(schema, "/b", "json", &BTreeMap::new())
                .unwrap(),
        ];
        for i in 0..10u32 {
            let header = mcap::records::MessageHeader {
                channel_id: channels[i as usize % 2],
                sequence: i,
                log_time: 10_000_000_000 + u64::from(i) * 1_000_000_000,
                publish_time: 10_000_000_000 + u64::from(i) * 1_000_000_000,
            };
            w.write_to_known_channel(&header, b"{\"x\": 1}").unwrap();
        }
        w.attach(&mcap::Attachment {
            log_time: 5_000_000_000,
            create_time: 5_000_000_000,
            name: "a.txt".into(),
            media_type: "text/plain".into(),
            data: std::borrow::Cow::Borrowed(b"attached"),
        })
        .unwrap();
        w.write_metadata(&mcap::records::Metadata {
            name: "run".into(),
            metadata: meta.clone(),
        })
        .unwrap();
        w.finish().unwrap();
        drop(w);
        let bytes = buf.into_inner();
        let magic = 8;
        let mut recs = Vec::new();
        records(&bytes[magic..bytes.len() - magic], &mut recs);
        let mut seen = std::collections::BTreeSet::new();
        for (opcode, body) in &recs {
            let end =
                known_len(*opcode, body).unwrap_or_else(|e| panic!("record 0x{opcode:02X}: {e}"));
            assert_eq!(
                end,
                body.len(),
                "record 0x{opcode:02X}: the layout covers {end} of its {} bytes",
                body.len()
            );
            parse_record(*opcode, body).unwrap_or_else(|e| panic!("record 0x{opcode:02X}: {e}"));
            seen.insert(*opcode);
        }
        assert_eq!(
            seen,
            (0x01..=0x0F).collect(),
            "the log must hold every record type"
        );
    }

    #[test]
    fn the_fuzz_finding_is_a_clean_error() {
        let bytes = include_bytes!(
            "../../../../fuzz/regressions/mcap_inspect-oom-header-string-length.mcap"
        );
        let e = super::super::inspect_bytes(std::path::Path::new("x.mcap"), bytes).unwrap_err();
        assert!(e.to_string().contains("claims"), "{e}");
    }
}
