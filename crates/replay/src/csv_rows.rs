//! The rows of a numeric CSV log, fast: the file is read in large blocks
//! and each record is split on `,` in one pass over its bytes, its fields
//! trimmed in place. A record with a `"` is read by a second, byte by byte
//! pass that follows the `csv` crate's states (quoted fields, `""`
//! escapes, line breaks inside quotes), so every CSV file reads as the
//! `csv` crate reads it (checked against it on random texts); unquoted
//! rows, nearly all of a log, take the fast path.
//!
//! As `csv` does: records end at `\n`, `\r` or `\r\n`; empty lines are
//! skipped; a leading UTF-8 byte-order mark is dropped; every record must
//! have as many fields as the header. Lines are numbered from 1 (the
//! header) and count every `\n` (in a CRLF file `csv` itself numbers each
//! record a line early). A record longer
//! than [`MAX_CSV_LINE_BYTES`] is an error, not a buffer without bound (the
//! cap is checked before each further read, so a record up to one read
//! past it still passes).

use crate::bounded::MAX_CSV_LINE_BYTES;
use crate::error::ReplayError;
use std::fs::File;
use std::io::Read;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Bytes asked of the file per read (fewer for a smaller file).
const BLOCK_BYTES: usize = 256 << 10;

/// A CSV file read record by record.
#[derive(Debug)]
pub(crate) struct CsvRows {
    path: PathBuf,
    file: File,
    /// Bytes asked of the file per read.
    block: usize,
    /// Bytes read and not yet consumed are `buf[start..end]`.
    buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
    /// Line of the next byte at `start`.
    line: u64,
    /// The header's field count, once read.
    width: Option<usize>,
    /// Fields of the current record: ranges into `buf`, or into `quoted`
    /// for a record the `csv` crate read.
    fields: Vec<Range<usize>>,
    quoted: Option<String>,
    /// Where the current record's bytes are in `buf`.
    record: Range<usize>,
    /// The scan saw no byte above 0x7f in it.
    record_ascii: bool,
}

/// One record: trimmed fields and the line it starts on.
#[derive(Debug)]
pub(crate) struct Row<'a> {
    /// The record's text, or the unquoted fields'.
    text: &'a str,
    fields: &'a [Range<usize>],
    path: &'a Path,
    /// The line the record starts on (1: the header).
    pub line: u64,
}

impl<'a> Row<'a> {
    /// Field `i`, trimmed of white space (`str::trim`), if the record has it.
    pub fn get(&self, i: usize) -> Option<&'a str> {
        self.text.get(self.fields.get(i)?.clone())
    }

    /// The number of fields.
    pub fn len(&self) -> usize {
        self.fields.len()
    }

    /// Field `i` as a finite number; the error names the column `name`.
    pub fn finite(&self, i: usize, name: &str) -> Result<f64, ReplayError> {
        let text = self.get(i).ok_or_else(|| self.error(format!("missing field `{name}`")))?;
        match text.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(self.error(format!("`{name}` = {text} is not finite"))),
            Err(_) => Err(self.error(format!("`{name}` = {text:?} is not a number"))),
        }
    }

    /// An error in this row: names the file and the line.
    pub fn error(&self, message: String) -> ReplayError {
        ReplayError::Row { path: self.path.to_owned(), line: self.line, message }
    }
}

impl CsvRows {
    /// Open `path` and read its header: the field names, trimmed.
    pub fn open(path: &Path) -> Result<(Self, Vec<String>), ReplayError> {
        let file = File::open(path).map_err(|error| ReplayError::Io { path: path.to_owned(), error })?;
        // A small file gets a small buffer (it may still grow: the length
        // is a hint; a pipe or device reports none, and gets a full block).
        let length = file.metadata().ok().filter(|m| m.is_file()).map_or(u64::MAX, |m| m.len());
        let block = usize::try_from(length.saturating_add(1)).unwrap_or(BLOCK_BYTES).clamp(4096, BLOCK_BYTES);
        let mut rows = CsvRows {
            path: path.to_owned(),
            file,
            block,
            buf: Vec::new(),
            start: 0,
            end: 0,
            eof: false,
            line: 1,
            width: None,
            fields: Vec::new(),
            quoted: None,
            record: 0..0,
            record_ascii: true,
        };
        rows.fill()?;
        if rows.buf[..rows.end].starts_with(b"\xef\xbb\xbf") {
            rows.start = 3;
        }
        let header_err = |message: String| ReplayError::Header { path: path.to_owned(), message };
        let names = match rows.next()? {
            Some(header) => (0..header.len()).map(|i| header.get(i).unwrap_or("").to_owned()).collect::<Vec<_>>(),
            None => return Err(header_err("empty file: no header row".into())),
        };
        rows.width = Some(names.len());
        Ok((rows, names))
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The next record, `Ok(None)` at the end of the file.
    pub fn next(&mut self) -> Result<Option<Row<'_>>, ReplayError> {
        let line = loop {
            // Skip the `\n` of a `\r\n` and empty lines.
            if self.start == self.end && !self.fill()? {
                return Ok(None);
            }
            match self.buf[self.start] {
                b'\n' => {
                    self.start += 1;
                    self.line += 1;
                }
                b'\r' => self.start += 1,
                _ => break self.line,
            }
        };
        self.split(line)?;
        let text = match &self.quoted {
            Some(text) => text.as_str(),
            None => {
                let record = &self.buf[self.record.clone()];
                let text = std::str::from_utf8(record).map_err(|e| ReplayError::Row {
                    path: self.path.clone(),
                    line,
                    message: format!("not UTF-8 text (byte {} of the row)", e.valid_up_to() + 1),
                })?;
                if self.record_ascii || text.is_ascii() {
                    for f in &mut self.fields {
                        *f = trim_ascii(record, f.clone());
                    }
                } else {
                    for f in &mut self.fields {
                        let field = &text[f.clone()];
                        let trimmed = field.trim_start();
                        let begin = f.end - trimmed.len();
                        *f = begin..begin + trimmed.trim_end().len();
                    }
                }
                text
            }
        };
        if let Some(width) = self.width
            && self.fields.len() != width
        {
            return Err(ReplayError::Row {
                path: self.path.clone(),
                line,
                message: format!("{} fields where the header has {width}", self.fields.len()),
            });
        }
        Ok(Some(Row { text, fields: &self.fields, path: &self.path, line }))
    }

    /// Find the record starting at `start` (not a line break): its
    /// untrimmed field ranges, relative to the record's start, and consume
    /// it.
    fn split(&mut self, line: u64) -> Result<(), ReplayError> {
        self.quoted = None;
        loop {
            self.fields.clear();
            let bytes = &self.buf[self.start..self.end];
            let mut field_start = 0;
            let mut i = 0;
            // Every byte looked at, or-ed: the record is ASCII if no high
            // bit is set (bytes past its end may add one: then the slower
            // check below decides).
            let mut seen = 0u64;
            let ended = loop {
                // Eight bytes at a time up to the next byte below `-` (the
                // separators, line breaks, quotes and white space; not a
                // digit, `.`, `-` or letter): the lowest flagged byte of
                // `(v − 0x2d…) & !v & 0x80…` is the first such byte.
                while let Some(chunk) = bytes.get(i..i + 8)
                    && let Ok(chunk) = <[u8; 8]>::try_from(chunk)
                {
                    let v = u64::from_le_bytes(chunk);
                    seen |= v;
                    let below = v.wrapping_sub(0x2d2d_2d2d_2d2d_2d2d) & !v & 0x8080_8080_8080_8080;
                    if below != 0 {
                        i += below.trailing_zeros() as usize / 8;
                        break;
                    }
                    i += 8;
                }
                let Some(&b) = bytes.get(i) else { break None };
                seen |= u64::from(b);
                match b {
                    b',' => {
                        self.fields.push(field_start..i);
                        field_start = i + 1;
                    }
                    b'\n' | b'\r' => break Some(i),
                    b'"' => return self.split_quoted(line),
                    _ => {}
                }
                i += 1;
            };
            let end = match ended {
                Some(i) => i,
                None if self.eof => bytes.len(),
                None => {
                    self.more(line)?;
                    continue;
                }
            };
            self.fields.push(field_start..end);
            self.record = self.start..self.start + end;
            self.record_ascii = seen & 0x8080_8080_8080_8080 == 0;
            self.start += end;
            return Ok(());
        }
    }

    /// A record with a quote: up to its first line break outside a quoted
    /// field, its fields unquoted as the `csv` crate reads them
    /// ([`Quoting`]).
    fn split_quoted(&mut self, line: u64) -> Result<(), ReplayError> {
        let (raw, ranges, end) = loop {
            let bytes = &self.buf[self.start..self.end];
            match unquote(bytes) {
                (raw, ranges, Some(end)) => break (raw, ranges, end),
                (raw, ranges, None) if self.eof => break (raw, ranges, bytes.len()),
                // The record goes on past what is read: read more, start over.
                _ => self.more(line)?,
            }
        };
        let bytes = &self.buf[self.start..self.start + end];
        let mut text = String::with_capacity(raw.len());
        self.fields.clear();
        for (k, r) in ranges.into_iter().enumerate() {
            let field = std::str::from_utf8(&raw[r])
                .map_err(|_| self.row_err(line, format!("field {} is not UTF-8 text", k + 1)))?
                .trim();
            self.fields.push(text.len()..text.len() + field.len());
            text.push_str(field);
        }
        self.line += bytes.iter().filter(|&&b| b == b'\n').count() as u64;
        self.start += end;
        self.quoted = Some(text);
        Ok(())
    }

    /// Make room for and read more of a record that does not end in the
    /// bytes read so far.
    fn more(&mut self, line: u64) -> Result<(), ReplayError> {
        if self.end - self.start > MAX_CSV_LINE_BYTES {
            return Err(self.row_err(line, format!("a line longer than {MAX_CSV_LINE_BYTES} bytes: not a CSV log")));
        }
        self.fill()?;
        Ok(())
    }

    /// Move the unread bytes to the front and read a block after them;
    /// `false` at the end of the file with nothing unread.
    fn fill(&mut self) -> Result<bool, ReplayError> {
        self.buf.copy_within(self.start..self.end, 0);
        self.end -= self.start;
        self.start = 0;
        if self.buf.len() < self.end + self.block {
            self.buf.resize(self.end + self.block, 0);
        }
        while !self.eof {
            match self.file.read(&mut self.buf[self.end..]) {
                Ok(0) => self.eof = true,
                Ok(n) => {
                    self.end += n;
                    break;
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(error) => return Err(ReplayError::Io { path: self.path.clone(), error }),
            }
        }
        Ok(self.end > 0)
    }

    fn row_err(&self, line: u64, message: String) -> ReplayError {
        ReplayError::Row { path: self.path.clone(), line, message }
    }
}

/// Where a field of a record with quotes stands, as the `csv` crate
/// reads it (RFC 4180 with its leniencies): a `"` opens a quoted field
/// only as the field's first byte, `""` inside one is a quote, and after
/// the closing quote the field goes on unquoted; a `"` there, or anywhere
/// in an unquoted field, is an ordinary byte.
#[derive(Debug, Clone, Copy)]
enum Quoting {
    FieldStart,
    Unquoted,
    Quoted,
    /// A `"` in a quoted field: the closing quote, or the first of `""`.
    QuoteInQuoted,
}

/// What a byte of a record with quotes is.
#[derive(Debug, Clone, Copy)]
enum Byte {
    /// Part of the field's text.
    Keep,
    /// A quote that opens, closes or escapes.
    Drop,
    FieldEnd,
    RecordEnd,
}

impl Quoting {
    /// The state after `b`, and what `b` is.
    fn next(self, b: u8) -> (Quoting, Byte) {
        use Quoting::*;
        match (self, b) {
            (Quoted, b'"') => (QuoteInQuoted, Byte::Drop),
            (Quoted, _) => (Quoted, Byte::Keep),
            (QuoteInQuoted, b'"') => (Quoted, Byte::Keep),
            (FieldStart, b'"') => (Quoted, Byte::Drop),
            (_, b',') => (FieldStart, Byte::FieldEnd),
            (_, b'\n' | b'\r') => (self, Byte::RecordEnd),
            _ => (Unquoted, Byte::Keep),
        }
    }
}

/// The record at the start of `bytes`, its fields unquoted ([`Quoting`]):
/// their text one after another, each field's range in it, and where the
/// record ends (its first `\n` or `\r` outside a quoted field; `None`: not
/// in `bytes`).
fn unquote(bytes: &[u8]) -> (Vec<u8>, Vec<Range<usize>>, Option<usize>) {
    let mut raw = Vec::with_capacity(bytes.len().min(256));
    let mut ranges = Vec::new();
    let (mut state, mut field_start) = (Quoting::FieldStart, 0);
    for (i, &b) in bytes.iter().enumerate() {
        let (next, byte) = state.next(b);
        match byte {
            Byte::Keep => raw.push(b),
            Byte::Drop => {}
            Byte::FieldEnd => {
                ranges.push(field_start..raw.len());
                field_start = raw.len();
            }
            Byte::RecordEnd => {
                ranges.push(field_start..raw.len());
                return (raw, ranges, Some(i));
            }
        }
        state = next;
    }
    ranges.push(field_start..raw.len());
    (raw, ranges, None)
}

/// `range` of `bytes` without the ASCII white space `str::trim` removes
/// (space and `\t`..=`\r`).
fn trim_ascii(bytes: &[u8], range: Range<usize>) -> Range<usize> {
    let white = |b: u8| matches!(b, b' ' | b'\t'..=b'\r');
    let (mut a, mut b) = (range.start, range.end);
    while a < b && white(bytes[a]) {
        a += 1;
    }
    while b > a && white(bytes[b - 1]) {
        b -= 1;
    }
    a..b
}

#[cfg(test)]
mod tests {
    use super::CsvRows;

    /// Every record's fields as `csv` reads them, trimmed.
    fn by_csv(text: &str) -> Vec<Vec<String>> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        reader.records().map(|r| r.expect("valid CSV").iter().map(|f| f.trim().to_owned()).collect()).collect()
    }

    /// Every record's line and fields, the header first.
    fn by_rows(path: &std::path::Path) -> Vec<(u64, Vec<String>)> {
        let (mut rows, header) = CsvRows::open(path).expect("open");
        let mut out = vec![(1, header)];
        rows.width = None;
        while let Some(row) = rows.next().expect("row") {
            out.push((row.line, (0..row.len()).map(|i| row.get(i).unwrap().to_owned()).collect()));
        }
        out
    }

    #[test]
    fn val_rows_are_the_csv_crates_records() {
        let dir = tempfile::tempdir().unwrap();
        // The text, and the line each record starts on (counted by hand:
        // `csv` itself puts a CRLF file's records one line early).
        let cases: [(&str, &[u64]); 13] = [
            ("a,b\n1,2\n3,4\n", &[1, 2, 3]),
            ("a,b\r\n1,2\r\n3,4", &[1, 2, 3]),
            ("a,b\n\n1,2\n\n\n3,4\n", &[1, 3, 6]),
            ("a,b\r1,2\r3,4\r", &[1, 1, 1]),
            (" a , b \n 1 ,\t2\t\n", &[1, 2]),
            ("a,b\n\"1\",\"x,y\"\n\"multi\nline\",\"q\"\"q\"\n5,6\n", &[1, 2, 3, 5]),
            ("a,b\n1,\n,\n", &[1, 2, 3]),
            ("a\n1\n2\n", &[1, 2, 3]),
            ("\u{feff}time,x\n0,1\n", &[1, 2]),
            ("a,b\n\u{a0}1\u{a0},é\n", &[1, 2]),
            // A quote inside an unquoted field is an ordinary byte: every
            // row is read, none swallowed by a quote left open.
            ("t,note\n0,5\" lens\n1,2\n2,x\"y\n3,4\n", &[1, 2, 3, 4, 5]),
            // Text after a closing quote goes on unquoted; a quote there too.
            ("a,b\n\"x\"y\"z,1\n2,3\n", &[1, 2, 3]),
            (" \"a,b\n1,2\n", &[1, 2]),
        ];
        for (k, (text, lines)) in cases.iter().enumerate() {
            let path = dir.path().join(format!("{k}.csv"));
            std::fs::write(&path, text).unwrap();
            let (got_lines, got): (Vec<u64>, Vec<Vec<String>>) = by_rows(&path).into_iter().unzip();
            assert_eq!(got, by_csv(text.trim_start_matches('\u{feff}')), "{text:?}");
            assert_eq!(&got_lines, lines, "{text:?}");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(3000))]

        /// Any text over the bytes that matter (separators, both line
        /// breaks, quotes, white space, a non-ASCII letter) reads as `csv`
        /// reads it: no error, never other records, never fewer.
        #[test]
        fn val_any_text_reads_as_csv_reads_it(
            body in proptest::collection::vec(proptest::sample::select(
                vec!["a", "1", ",", "\"", "\n", "\r", " ", "é"]), 0..60)
        ) {
            let text = format!("h\n{}", body.concat());
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("p.csv");
            std::fs::write(&path, &text).unwrap();
            let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(text.as_bytes());
            // Flexible, on UTF-8 text, `csv` reads anything.
            let want: Vec<Vec<String>> = reader
                .records()
                .map(|r| r.expect("csv reads it").iter().map(|f| f.trim().to_owned()).collect())
                .collect();
            let (mut rows, header) = CsvRows::open(&path).unwrap();
            rows.width = None;
            let mut got = vec![header];
            let mut failed = false;
            loop {
                match rows.next() {
                    Ok(Some(row)) => got.push((0..row.len()).map(|i| row.get(i).unwrap().to_owned()).collect()),
                    Ok(None) => break,
                    Err(_) => {
                        failed = true;
                        break;
                    }
                }
            }
            proptest::prop_assert!(!failed, "{text:?}: an error where csv reads {want:?}");
            proptest::prop_assert_eq!(got, want, "{:?}", text);
        }
    }

    #[test]
    fn val_records_across_blocks_and_long_lines() {
        let dir = tempfile::tempdir().unwrap();
        // Rows of varying length so that records straddle every block edge.
        let mut text = String::from("t,v\n");
        for k in 0..60_000 {
            text.push_str(&format!("{k},{}\n", "7".repeat(k % 23)));
        }
        let path = dir.path().join("long.csv");
        std::fs::write(&path, &text).unwrap();
        let (lines, fields): (Vec<u64>, Vec<Vec<String>>) = by_rows(&path).into_iter().unzip();
        assert_eq!(fields, by_csv(&text));
        assert!(lines.iter().enumerate().all(|(k, &line)| line == k as u64 + 1));
        // The same with every field quoted, some over two lines, so that
        // quoted records straddle the block edges too.
        let mut text = String::from("\"t\",\"v\"\n");
        for k in 0..60_000 {
            let brk = if k % 7 == 0 { "\n" } else { "" };
            text.push_str(&format!("\"{k}\",\"{}{brk}\"\"\"\n", "7".repeat(k % 23)));
        }
        let path = dir.path().join("quoted.csv");
        std::fs::write(&path, &text).unwrap();
        let (_, fields): (Vec<u64>, Vec<Vec<String>>) = by_rows(&path).into_iter().unzip();
        assert_eq!(fields, by_csv(&text));
        assert_eq!(fields.len(), 60_001);
        let path = dir.path().join("endless.csv");
        std::fs::write(&path, format!("a,b\n1,{}", "2".repeat(super::MAX_CSV_LINE_BYTES + 10))).unwrap();
        let (mut rows, _) = CsvRows::open(&path).unwrap();
        let msg = rows.next().unwrap_err().to_string();
        assert!(msg.contains("line 2") && msg.contains("longer than"), "{msg}");
    }

    #[test]
    fn regress_bad_rows_name_their_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.csv");
        std::fs::write(&path, "a,b\n1,2\n\n3\n").unwrap();
        let (mut rows, _) = CsvRows::open(&path).unwrap();
        assert!(rows.next().unwrap().is_some());
        let msg = rows.next().unwrap_err().to_string();
        assert!(
            msg.contains("w.csv") && msg.contains("line 4") && msg.contains("1 fields where the header has 2"),
            "{msg}"
        );
        let path = dir.path().join("u.csv");
        std::fs::write(&path, b"a,b\n1,\xff\n").unwrap();
        let (mut rows, _) = CsvRows::open(&path).unwrap();
        let msg = rows.next().unwrap_err().to_string();
        assert!(msg.contains("line 2") && msg.contains("not UTF-8"), "{msg}");
        let path = dir.path().join("e.csv");
        std::fs::write(&path, "").unwrap();
        assert!(CsvRows::open(&path).unwrap_err().to_string().contains("no header"));
    }
}
