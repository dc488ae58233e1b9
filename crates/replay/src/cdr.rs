//! CDR (XCDR1) as ROS 2 puts it on the wire: a 4-byte encapsulation header
//! (`00 01 00 00` little endian, `00 00 00 00` big endian), then the fields,
//! each aligned to its own size relative to the byte after the header.
//!
//! The reader is bounds-checked: a truncated or malformed buffer is an
//! [`ReplayError::Cdr`], and sequence lengths are checked against the bytes
//! left before anything is allocated, so a corrupt length cannot ask for more
//! memory than the message itself holds.

use crate::error::ReplayError;

/// The encapsulation header this crate writes (CDR, little endian).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Reads primitive CDR values from one serialized message.
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    /// The bytes after the encapsulation header (alignment origin).
    body: &'a [u8],
    pos: usize,
    little_endian: bool,
}

fn err(offset: usize, message: impl Into<String>) -> ReplayError {
    ReplayError::Cdr { offset, message: message.into() }
}

impl<'a> CdrReader<'a> {
    /// Check the encapsulation header and position the reader on the first field.
    #[inline]
    pub fn new(data: &'a [u8]) -> Result<Self, ReplayError> {
        if data.len() < 4 {
            return Err(err(0, format!("{} bytes, shorter than the 4-byte encapsulation header", data.len())));
        }
        // Byte 1 is the representation id: 0 = CDR_BE, 1 = CDR_LE (byte 0 is 0
        // for plain CDR; XCDR2 ids 6..=11 are not supported).
        let little_endian = match (data[0], data[1]) {
            (0, 0) => false,
            (0, 1) => true,
            (a, b) => {
                return Err(err(0, format!("unsupported CDR encapsulation {a:02x} {b:02x} (expected 00 01 or 00 00)")));
            }
        };
        Ok(CdrReader { body: &data[4..], pos: 0, little_endian })
    }

    /// Bytes not yet consumed.
    pub fn remaining(&self) -> usize {
        self.body.len() - self.pos
    }

    /// Offset of the next byte from the start of the message (header included).
    pub fn offset(&self) -> usize {
        self.pos + 4
    }

    #[inline]
    fn align(&mut self, size: usize) -> Result<(), ReplayError> {
        let pad = (size - self.pos % size) % size;
        if pad > self.remaining() {
            return Err(self.truncated_in_padding());
        }
        self.pos += pad;
        Ok(())
    }

    // The error paths are out of line so that the checks inline cheaply.
    #[cold]
    #[inline(never)]
    fn truncated_in_padding(&self) -> ReplayError {
        err(self.offset(), "truncated (in alignment padding)")
    }

    #[cold]
    #[inline(never)]
    fn truncated(&self, what: &str, n: usize) -> ReplayError {
        err(self.offset(), format!("truncated: {what} needs {n} bytes, {} left", self.remaining()))
    }

    #[inline]
    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], ReplayError> {
        self.align(N)?;
        let Some(bytes) = self.body.get(self.pos..self.pos + N) else {
            return Err(self.truncated(what, N));
        };
        let b: [u8; N] = bytes.try_into().expect("slice of N bytes");
        self.pos += N;
        Ok(b)
    }

    /// `uint8` / `byte`.
    pub fn read_u8(&mut self) -> Result<u8, ReplayError> {
        Ok(self.take::<1>("uint8")?[0])
    }

    /// `int8`.
    pub fn read_i8(&mut self) -> Result<i8, ReplayError> {
        Ok(self.take::<1>("int8")?[0] as i8)
    }

    /// `bool`: one byte, 0 or 1 (anything else is malformed).
    pub fn read_bool(&mut self) -> Result<bool, ReplayError> {
        let offset = self.offset();
        match self.read_u8()? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(err(offset, format!("bool byte is {v}, expected 0 or 1"))),
        }
    }

    /// `uint16`.
    pub fn read_u16(&mut self) -> Result<u16, ReplayError> {
        let b = self.take::<2>("uint16")?;
        Ok(if self.little_endian { u16::from_le_bytes(b) } else { u16::from_be_bytes(b) })
    }

    /// `int32`.
    #[inline]
    pub fn read_i32(&mut self) -> Result<i32, ReplayError> {
        let b = self.take::<4>("int32")?;
        Ok(if self.little_endian { i32::from_le_bytes(b) } else { i32::from_be_bytes(b) })
    }

    /// `uint32`.
    #[inline]
    pub fn read_u32(&mut self) -> Result<u32, ReplayError> {
        let b = self.take::<4>("uint32")?;
        Ok(if self.little_endian { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    /// `float64`.
    #[inline]
    pub fn read_f64(&mut self) -> Result<f64, ReplayError> {
        let b = self.take::<8>("float64")?;
        Ok(if self.little_endian { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) })
    }

    /// A fixed-size `float64[N]` array (no length prefix).
    pub fn read_f64_array<const N: usize>(&mut self) -> Result<[f64; N], ReplayError> {
        let mut out = [0.0; N];
        // One alignment and one bounds check for the whole array: after the
        // first element the rest are aligned already. A short buffer falls
        // back to element-wise reads, which name the element that is cut.
        self.align(8)?;
        if self.remaining() < 8 * N {
            for v in &mut out {
                *v = self.read_f64()?;
            }
            return Ok(out);
        }
        let bytes = &self.body[self.pos..self.pos + 8 * N];
        for (v, b) in out.iter_mut().zip(bytes.chunks_exact(8)) {
            let b: [u8; 8] = b.try_into().expect("chunks of 8");
            *v = if self.little_endian { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) };
        }
        self.pos += 8 * N;
        Ok(out)
    }

    /// `n` consecutive `float64` fields (a message's fixed-size tail, say),
    /// aligned and bounds-checked once; pick the ones needed with
    /// [`F64Run::get`]. A short buffer fails with the error reading the
    /// fields one by one gives (naming the first field that is cut).
    #[inline]
    pub fn read_f64_run(&mut self, n: usize) -> Result<F64Run<'a>, ReplayError> {
        self.align(8)?;
        if self.remaining() < 8 * n {
            for _ in 0..n {
                self.read_f64()?;
            }
            // Not reached: n aligned float64 need 8 n bytes.
            return Err(self.truncated("float64", 8));
        }
        let body: &'a [u8] = self.body;
        let bytes = &body[self.pos..self.pos + 8 * n];
        self.pos += 8 * n;
        Ok(F64Run { bytes, little_endian: self.little_endian })
    }

    /// A sequence length, checked so that `len * element_size` bytes can
    /// still follow (the check that keeps allocations bounded by the input).
    #[inline]
    pub fn read_sequence_len(&mut self, element_size: usize) -> Result<usize, ReplayError> {
        let offset = self.offset();
        let len = self.read_u32()? as usize;
        // The elements may need alignment padding first (at most element_size - 1).
        let needed = len.saturating_mul(element_size);
        if needed > self.remaining() {
            return Err(err(
                offset,
                format!("sequence of {len} elements needs {needed} bytes, only {} left", self.remaining()),
            ));
        }
        Ok(len)
    }

    /// `string`: uint32 length including the terminating NUL, the bytes, NUL.
    pub fn read_string(&mut self) -> Result<String, ReplayError> {
        self.read_str().map(str::to_owned)
    }

    /// [`Self::read_string`] without allocating: the text borrows the message.
    #[inline]
    pub fn read_str(&mut self) -> Result<&'a str, ReplayError> {
        let offset = self.offset();
        let len = self.read_sequence_len(1)?;
        if len == 0 {
            // Some writers emit a zero length for an empty string.
            return Ok("");
        }
        let body: &'a [u8] = self.body;
        let bytes = &body[self.pos..self.pos + len];
        self.pos += len;
        let (last, text) = bytes.split_last().expect("len > 0");
        if *last != 0 {
            return Err(err(offset, "string is not NUL-terminated"));
        }
        std::str::from_utf8(text).map_err(|_| err(offset, "string is not UTF-8"))
    }

    /// `float64[]` into `out` (cleared first; its capacity is reused).
    #[inline]
    pub fn read_f64_seq(&mut self, out: &mut Vec<f64>) -> Result<(), ReplayError> {
        let len = self.read_sequence_len(8)?;
        out.clear();
        out.reserve(len);
        if len > 0 {
            // Aligned once; then the elements are contiguous.
            self.align(8)?;
            if self.remaining() >= 8 * len {
                let bytes = &self.body[self.pos..self.pos + 8 * len];
                let le = self.little_endian;
                out.extend(bytes.chunks_exact(8).map(|b| {
                    let b: [u8; 8] = b.try_into().expect("chunks of 8");
                    if le { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) }
                }));
                self.pos += 8 * len;
                return Ok(());
            }
        }
        for _ in 0..len {
            out.push(self.read_f64()?);
        }
        Ok(())
    }

    /// `bool[]` into `out` (cleared first).
    #[inline]
    pub fn read_bool_seq(&mut self, out: &mut Vec<bool>) -> Result<(), ReplayError> {
        let len = self.read_sequence_len(1)?;
        out.clear();
        out.reserve(len);
        // The length check above guarantees the bytes; a byte other than 0
        // or 1 falls through to the element-wise loop, which reports it.
        let bytes = &self.body[self.pos..self.pos + len];
        if bytes.iter().all(|b| *b <= 1) {
            out.extend(bytes.iter().map(|b| *b == 1));
            self.pos += len;
            return Ok(());
        }
        for _ in 0..len {
            out.push(self.read_bool()?);
        }
        Ok(())
    }
}

/// A run of `float64` fields read by [`CdrReader::read_f64_run`].
#[derive(Debug, Clone, Copy)]
pub struct F64Run<'a> {
    bytes: &'a [u8],
    little_endian: bool,
}

impl F64Run<'_> {
    /// Number of fields.
    pub fn len(&self) -> usize {
        self.bytes.len() / 8
    }

    /// No fields.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// Field `i`; panics if `i >= self.len()`.
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        let b: [u8; 8] = self.bytes[8 * i..8 * i + 8].try_into().expect("8 bytes");
        if self.little_endian { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) }
    }
}

/// Writes a little-endian CDR message (header `00 01 00 00`).
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
    /// Where the message starts in `buf`.
    origin: usize,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// Start a message: the encapsulation header is written here.
    pub fn new() -> Self {
        Self::with_buffer(Vec::with_capacity(128))
    }

    /// Start a message in a reused buffer (cleared first).
    pub fn with_buffer(mut buf: Vec<u8>) -> Self {
        buf.clear();
        Self::appending(buf)
    }

    /// Start a message at the end of `buf`, after what it holds (the
    /// alignment counts from the message's start).
    #[inline]
    pub fn appending(mut buf: Vec<u8>) -> Self {
        let origin = buf.len();
        buf.extend_from_slice(&CDR_LE_HEADER);
        CdrWriter { buf, origin }
    }

    /// Pad to a multiple of `N` (1, 2, 4 or 8) from the message start, then
    /// append `bytes`: one fixed 16-byte copy of the padding and the value,
    /// then the excess cut (inlined as a few moves, where the old padding
    /// called memset).
    #[inline]
    fn put<const N: usize>(&mut self, bytes: [u8; N]) {
        const { assert!(N.is_power_of_two() && N <= 8) };
        let len = self.buf.len();
        let pad = (len - self.origin - 4).wrapping_neg() & (N - 1);
        let mut padded = [0u8; 16];
        padded[pad..pad + N].copy_from_slice(&bytes);
        self.buf.extend_from_slice(&padded);
        self.buf.truncate(len + pad + N);
    }

    /// `uint8` / `byte`.
    pub fn write_u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// `int8`.
    pub fn write_i8(&mut self, v: i8) {
        self.buf.push(v as u8);
    }

    /// `bool`.
    pub fn write_bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    /// `uint16`.
    pub fn write_u16(&mut self, v: u16) {
        self.put(v.to_le_bytes());
    }

    /// `int32`.
    #[inline]
    pub fn write_i32(&mut self, v: i32) {
        self.put(v.to_le_bytes());
    }

    /// `uint32`.
    #[inline]
    pub fn write_u32(&mut self, v: u32) {
        self.put(v.to_le_bytes());
    }

    /// `float64`.
    #[inline]
    pub fn write_f64(&mut self, v: f64) {
        self.put(v.to_le_bytes());
    }

    /// Fixed-size `float64[N]`: the first element aligned, the rest then
    /// aligned already.
    #[inline]
    pub fn write_f64_array(&mut self, v: &[f64]) {
        let Some((first, rest)) = v.split_first() else { return };
        self.write_f64(*first);
        for x in rest {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// Sequence length prefix. Panics only if a sequence has more than
    /// 2³² − 1 elements, which no caller of this crate can build in memory
    /// for a message.
    #[inline]
    pub fn write_sequence_len(&mut self, len: usize) {
        self.write_u32(u32::try_from(len).expect("CDR sequences hold fewer than 2^32 elements"));
    }

    /// `string` (length with NUL, bytes, NUL).
    #[inline]
    pub fn write_string(&mut self, s: &str) {
        self.write_sequence_len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// `float64[]`.
    pub fn write_f64_seq(&mut self, v: &[f64]) {
        self.write_sequence_len(v.len());
        self.write_f64_array(v);
    }

    /// `bool[]`.
    pub fn write_bool_seq(&mut self, v: &[bool]) {
        self.write_sequence_len(v.len());
        for b in v {
            self.write_bool(*b);
        }
    }

    /// The buffer: what it held before the message, then the message,
    /// header included.
    #[inline]
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    /// The message's bytes written so far, header included.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[self.origin..]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn regress_alignment_is_relative_to_the_body() {
        let mut w = CdrWriter::new();
        w.write_u8(7);
        w.write_f64(1.5);
        w.write_string("ab");
        w.write_u16(3);
        let b = w.into_bytes();
        // header(4) u8(1) pad(7) f64(8) len(4) "ab\0"(3) pad(1) u16(2)
        assert_eq!(b.len(), 4 + 1 + 7 + 8 + 4 + 3 + 1 + 2);
        assert_eq!(&b[12..20], &1.5f64.to_le_bytes());
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.read_u8().unwrap(), 7);
        assert_eq!(r.read_f64().unwrap(), 1.5);
        assert_eq!(r.read_string().unwrap(), "ab");
        assert_eq!(r.read_u16().unwrap(), 3);
        assert_eq!(r.remaining(), 0);
        // Appended after bytes that are not a multiple of 8 (a message in a
        // chunk), the padding counts from the message's own start.
        for before in 0..9 {
            let mut w = CdrWriter::appending(vec![0xAA; before]);
            w.write_u8(7);
            w.write_f64(1.5);
            w.write_string("ab");
            w.write_u16(3);
            w.write_f64_array(&[2.5, -0.0]);
            let mut alone = CdrWriter::new();
            alone.write_u8(7);
            alone.write_f64(1.5);
            alone.write_string("ab");
            alone.write_u16(3);
            alone.write_f64_array(&[2.5, -0.0]);
            let (with, alone) = (w.into_bytes(), alone.into_bytes());
            assert_eq!((&with[..before], &with[before..]), (&vec![0xAA; before][..], &alone[..]));
            // The u16 ends at body offset 26: 6 bytes of padding, the array
            // at body offset 32 (byte 36 with the header).
            assert_eq!(alone.len(), 36 + 16);
            assert_eq!(&alone[36..], [2.5f64.to_le_bytes(), (-0.0f64).to_le_bytes()].concat());
        }
    }

    #[test]
    fn regress_f64_runs_fail_like_single_reads() {
        let mut w = CdrWriter::new();
        w.write_u8(1);
        w.write_f64_array(&[0.5, -1.5, 2.5, 1e300]);
        let b = w.into_bytes();
        let mut r = CdrReader::new(&b).unwrap();
        r.read_u8().unwrap();
        let run = r.read_f64_run(4).unwrap();
        assert_eq!(run.len(), 4);
        assert_eq!((0..4).map(|i| run.get(i)).collect::<Vec<_>>(), vec![0.5, -1.5, 2.5, 1e300]);
        assert_eq!(r.remaining(), 0);
        for n in 0..b.len() {
            let singles = || -> Result<(), ReplayError> {
                let mut r = CdrReader::new(&b[..n])?;
                r.read_u8()?;
                for _ in 0..4 {
                    r.read_f64()?;
                }
                Ok(())
            };
            let e = singles().unwrap_err().to_string();
            let run = || -> Result<(), ReplayError> {
                let mut r = CdrReader::new(&b[..n])?;
                r.read_u8()?;
                r.read_f64_run(4).map(|_| ())
            };
            assert_eq!(run().unwrap_err().to_string(), e, "{n}");
            let array = || -> Result<(), ReplayError> {
                let mut r = CdrReader::new(&b[..n])?;
                r.read_u8()?;
                r.read_f64_array::<4>().map(|_| ())
            };
            assert_eq!(array().unwrap_err().to_string(), e, "{n}");
        }
    }

    #[test]
    fn regress_big_endian_is_read() {
        let mut b = vec![0, 0, 0, 0];
        b.extend_from_slice(&7i32.to_be_bytes());
        b.extend_from_slice(&[0; 4]);
        b.extend_from_slice(&2.25f64.to_be_bytes());
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.read_i32().unwrap(), 7);
        assert_eq!(r.read_f64().unwrap(), 2.25);
        // The bulk paths swap too.
        let mut b = vec![0, 0, 0, 0];
        b.extend_from_slice(&2u32.to_be_bytes());
        b.extend_from_slice(&[0; 4]);
        b.extend_from_slice(&2.25f64.to_be_bytes());
        b.extend_from_slice(&(-0.5f64).to_be_bytes());
        let mut v = Vec::new();
        CdrReader::new(&b).unwrap().read_f64_seq(&mut v).unwrap();
        assert_eq!(v, vec![2.25, -0.5]);
        let mut r = CdrReader::new(&b[..4]).unwrap();
        assert!(r.read_f64_run(1).is_err());
        let mut r = CdrReader::new(&b).unwrap();
        r.read_u32().unwrap();
        let run = r.read_f64_run(2).unwrap();
        assert_eq!((run.get(0), run.get(1)), (2.25, -0.5));
        let mut r = CdrReader::new(&b).unwrap();
        r.read_u32().unwrap();
        assert_eq!(r.read_f64_array::<2>().unwrap(), [2.25, -0.5]);
    }

    #[test]
    fn regress_malformed_input_is_an_error() {
        assert!(CdrReader::new(&[0, 1]).is_err());
        assert!(CdrReader::new(&[0, 7, 0, 0]).is_err());
        let mut r = CdrReader::new(&[0, 1, 0, 0, 1, 2, 3]).unwrap();
        assert!(r.read_u32().is_err());
        // A huge sequence length is rejected before any allocation.
        let mut b = CDR_LE_HEADER.to_vec();
        b.extend_from_slice(&u32::MAX.to_le_bytes());
        let mut v = Vec::new();
        let e = CdrReader::new(&b).unwrap().read_f64_seq(&mut v).unwrap_err();
        assert!(e.to_string().contains("sequence of 4294967295"), "{e}");
        assert_eq!(v.capacity(), 0);
        // String without NUL, bool out of range.
        let mut b = CDR_LE_HEADER.to_vec();
        b.extend_from_slice(&2u32.to_le_bytes());
        b.extend_from_slice(b"ab");
        assert!(CdrReader::new(&b).unwrap().read_string().is_err());
        assert!(CdrReader::new(&[0, 1, 0, 0, 2]).unwrap().read_bool().is_err());
    }

    proptest! {
        #[test]
        fn regress_round_trip(a in any::<u8>(), s in "[a-z/_0-9]{0,20}", x in any::<f64>(), i in any::<i32>(),
                              v in proptest::collection::vec(any::<f64>(), 0..20),
                              bits in proptest::collection::vec(any::<bool>(), 0..20)) {
            let mut w = CdrWriter::new();
            w.write_u8(a);
            w.write_string(&s);
            w.write_f64(x);
            w.write_i32(i);
            w.write_bool_seq(&bits);
            w.write_f64_seq(&v);
            let b = w.into_bytes();
            let mut r = CdrReader::new(&b).unwrap();
            prop_assert_eq!(r.read_u8().unwrap(), a);
            prop_assert_eq!(r.read_string().unwrap(), s);
            prop_assert_eq!(r.read_f64().unwrap().to_bits(), x.to_bits());
            prop_assert_eq!(r.read_i32().unwrap(), i);
            let mut bb = Vec::new();
            r.read_bool_seq(&mut bb).unwrap();
            prop_assert_eq!(bb, bits);
            let mut vv = Vec::new();
            r.read_f64_seq(&mut vv).unwrap();
            prop_assert_eq!(vv.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
            prop_assert_eq!(r.remaining(), 0);
            // Every truncation is an error, never a panic.
            for n in 0..b.len() {
                let run = || -> Result<(), ReplayError> {
                    let mut r = CdrReader::new(&b[..n])?;
                    r.read_u8()?; r.read_string()?; r.read_f64()?; r.read_i32()?;
                    r.read_bool_seq(&mut Vec::new())?; r.read_f64_seq(&mut Vec::new())?;
                    Ok(())
                };
                prop_assert!(run().is_err());
            }
        }
    }
}
