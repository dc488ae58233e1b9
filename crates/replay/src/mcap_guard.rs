//! Length checks on MCAP record bodies before the `mcap` crate parses them.
//!
//! `mcap::parse_record` (0.26) reserves the declared length of a string or
//! byte field before it finds that the record is too short for it: a 4-byte
//! length of 4 GiB inside a 30-byte schema record makes it ask for 4 GiB
//! (found by the `mcap_replay` fuzz target). Every length-prefixed field of
//! the record types in the MCAP specification is walked here first, so
//! that whatever the parser then allocates is bounded by the record body,
//! which the readers have already bounded by the file size.

use crate::error::ReplayError;
use mcap::records::{Record, op};
use std::path::Path;

/// One field of a record body.
#[derive(Clone, Copy)]
enum Field {
    /// A fixed-size field of this many bytes.
    Fixed(usize),
    /// `uint32` length + that many bytes (strings, schema data).
    Bytes32,
    /// `uint64` length + that many bytes (chunk records, attachment data).
    Bytes64,
    /// `uint32` byte length of a map of string to string.
    StringMap,
    /// `uint32` byte length of entries of this fixed size.
    FixedEntries(usize),
}

use Field::{Bytes32, Bytes64, Fixed, FixedEntries, StringMap};

/// The fields of each record type (MCAP specification, format version 0),
/// up to the part a record may leave open (message data, unknown opcodes).
fn layout(opcode: u8) -> &'static [Field] {
    match opcode {
        op::HEADER => &[Bytes32, Bytes32],
        op::FOOTER => &[Fixed(20)],
        op::SCHEMA => &[Fixed(2), Bytes32, Bytes32, Bytes32],
        op::CHANNEL => &[Fixed(4), Bytes32, Bytes32, StringMap],
        op::MESSAGE => &[Fixed(22)],
        op::CHUNK => &[Fixed(28), Bytes32, Bytes64],
        op::MESSAGE_INDEX => &[Fixed(2), FixedEntries(16)],
        op::CHUNK_INDEX => &[Fixed(32), FixedEntries(10), Fixed(8), Bytes32, Fixed(16)],
        op::ATTACHMENT => &[Fixed(16), Bytes32, Bytes32, Bytes64, Fixed(4)],
        op::ATTACHMENT_INDEX => &[Fixed(40), Bytes32, Bytes32],
        op::STATISTICS => &[Fixed(42), FixedEntries(10)],
        op::METADATA => &[Bytes32, StringMap],
        op::METADATA_INDEX => &[Fixed(16), Bytes32],
        op::SUMMARY_OFFSET => &[Fixed(17)],
        op::DATA_END => &[Fixed(4)],
        _ => &[],
    }
}

/// Consume `n` bytes of `body` from `*at`.
fn take(body: &[u8], at: &mut usize, n: u64) -> Result<(), String> {
    let left = (body.len() - *at) as u64;
    if n > left {
        return Err(format!("a field of {n} bytes at byte {} of the record, only {left} left", *at));
    }
    *at += n as usize;
    Ok(())
}

fn length(body: &[u8], at: &mut usize, bytes: usize) -> Result<u64, String> {
    let start = *at;
    take(body, at, bytes as u64)?;
    let mut le = [0u8; 8];
    le[..bytes].copy_from_slice(&body[start..*at]);
    Ok(u64::from_le_bytes(le))
}

/// `Err` naming the first length-prefixed field of `body` that claims more
/// bytes than the body has left.
pub(crate) fn check_lengths(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut at = 0;
    for field in layout(opcode) {
        match *field {
            Fixed(n) => take(body, &mut at, n as u64)?,
            Bytes32 => {
                let n = length(body, &mut at, 4)?;
                take(body, &mut at, n)?;
            }
            Bytes64 => {
                let n = length(body, &mut at, 8)?;
                take(body, &mut at, n)?;
            }
            FixedEntries(size) => {
                let n = length(body, &mut at, 4)?;
                take(body, &mut at, n)?;
                if n % size as u64 != 0 {
                    return Err(format!("{n} bytes of {size}-byte entries"));
                }
            }
            StringMap => {
                let n = length(body, &mut at, 4)?;
                let end = at as u64 + n;
                take(body, &mut at, n)?;
                let map = &body[..end as usize];
                let mut inner = end as usize - n as usize;
                while inner < map.len() {
                    for _ in 0..2 {
                        let len = length(map, &mut inner, 4)?;
                        take(map, &mut inner, len)?;
                    }
                }
            }
        }
    }
    Ok(())
}

/// [`mcap::parse_record`] after [`check_lengths`], with errors naming `path`.
pub(crate) fn parse_record<'a>(path: &Path, opcode: u8, body: &'a [u8]) -> Result<Record<'a>, ReplayError> {
    let err = |message: String| ReplayError::Mcap { path: path.to_owned(), message };
    check_lengths(opcode, body).map_err(|m| err(format!("record with opcode 0x{opcode:02x}: {m}")))?;
    mcap::parse_record(opcode, body).map_err(|e| err(crate::mcap_out::error_chain(&e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &[u8]) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s);
        v
    }

    #[test]
    fn regress_huge_string_length_in_a_schema_is_refused_before_parsing() {
        // Schema id 1, name "a", encoding of declared length 0xFFFF_FFF0 in a 16-byte body.
        let mut body = 1u16.to_le_bytes().to_vec();
        body.extend(string(b"a"));
        body.extend(0xFFFF_FFF0u32.to_le_bytes());
        body.extend(b"ros2");
        let msg = check_lengths(op::SCHEMA, &body).unwrap_err();
        assert!(msg.contains("4294967280 bytes"), "{msg}");
        let e = parse_record(Path::new("x.mcap"), op::SCHEMA, &body).unwrap_err().to_string();
        assert!(e.contains("x.mcap") && e.contains("0x03"), "{e}");
    }

    #[test]
    fn regress_string_map_entries_are_bounded_by_the_map() {
        // Metadata "m" with a map of 9 bytes whose value claims 1000 bytes.
        let mut map = string(b"k");
        map.extend(1000u32.to_le_bytes());
        let mut body = string(b"m");
        body.extend((map.len() as u32).to_le_bytes());
        body.extend(&map);
        body.extend([0u8; 1000]); // bytes after the map do not count for its entries
        assert!(check_lengths(op::METADATA, &body).is_err());
    }

    #[test]
    fn records_the_writer_makes_pass_and_parse() {
        let mut map = string(b"toml");
        map.extend(string(b"format = 1"));
        let mut metadata = string(b"abins_geometry");
        metadata.extend((map.len() as u32).to_le_bytes());
        metadata.extend(&map);
        check_lengths(op::METADATA, &metadata).unwrap();
        let Record::Metadata(m) = parse_record(Path::new("x"), op::METADATA, &metadata).unwrap() else { panic!() };
        assert_eq!(m.metadata["toml"], "format = 1");
        let mut header = string(b"ros2");
        header.extend(string(b"abins"));
        assert!(matches!(parse_record(Path::new("x"), op::HEADER, &header).unwrap(), Record::Header(_)));
        // Unknown opcodes carry opaque bytes.
        check_lengths(0x80, &[1, 2, 3]).unwrap();
    }
}
