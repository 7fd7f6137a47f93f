//! Length prefixes checked before a record is parsed.
//!
//! `mcap::parse_record` reserves memory for a string, byte array or map from the length prefix
//! written in the file before it reads the bytes, so a damaged prefix (say 3.3 GB in a 40-byte
//! Header) makes it allocate that much. [`parse_record`] first walks the record's layout (MCAP
//! spec, records section) and checks that every length prefix fits in what is left of the
//! record body; only then is the record parsed.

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
}

use Field::*;

fn layout(opcode: u8) -> &'static [Field] {
    match opcode {
        0x01 => &[Len32, Len32],
        0x03 => &[Fixed(2), Len32, Len32, Len32],
        0x04 => &[Fixed(4), Len32, Len32, StringMap],
        0x06 => &[Fixed(28), Len32, Len64],
        0x07 => &[Fixed(2), Len32],
        0x08 => &[Fixed(32), Len32, Fixed(8), Len32, Fixed(16)],
        0x09 => &[Fixed(16), Len32, Len32, Len64, Fixed(4)],
        0x0A => &[Fixed(40), Len32, Len32],
        0x0B => &[Fixed(38), Len32],
        0x0C => &[Len32, StringMap],
        0x0D => &[Fixed(16), Len32],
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
        };
    }
    Ok(())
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

    #[test]
    fn the_fuzz_finding_is_a_clean_error() {
        let bytes = include_bytes!(
            "../../../../fuzz/regressions/mcap_inspect-oom-header-string-length.mcap"
        );
        let e = super::super::inspect_bytes(std::path::Path::new("x.mcap"), bytes).unwrap_err();
        assert!(e.to_string().contains("claims"), "{e}");
    }
}
