//! Reads that cannot exhaust memory: a size cap on every small text file
//! (geometry, calibration, scenario, error and timing specs, initial
//! state) and a length cap on every CSV line, each with an error naming
//! the file. `/dev/zero` or a multi-gigabyte file given by mistake fails
//! at once instead of growing memory until the machine runs out.

use crate::error::ReplayError;
use std::io::Read;
use std::path::Path;

/// Largest configuration file read (geometry, calibration, scenario, specs), bytes.
pub const MAX_CONFIG_BYTES: u64 = 4 << 20;

/// Longest CSV line accepted, bytes (a row of a few hundred numbers is a
/// few kilobytes).
pub const MAX_CSV_LINE_BYTES: usize = 1 << 20;

/// Read the text file `path`, refusing more than `max_bytes` and text that
/// is not UTF-8; `what` names the file's role in the error.
pub fn read_text(path: &Path, max_bytes: u64, what: &str) -> Result<String, ReplayError> {
    let file = std::fs::File::open(path).map_err(|error| ReplayError::Io { path: path.to_owned(), error })?;
    let mut bytes = Vec::new();
    file.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|error| ReplayError::Io { path: path.to_owned(), error })?;
    if bytes.len() as u64 > max_bytes {
        return Err(ReplayError::Input {
            path: path.to_owned(),
            message: format!("larger than {max_bytes} bytes: not {what}"),
        });
    }
    String::from_utf8(bytes).map_err(|e| ReplayError::Input {
        path: path.to_owned(),
        message: format!("not UTF-8 text (byte {}): not {what}", e.utf8_error().valid_up_to()),
    })
}

/// A time in decimal seconds (`1600000000.016000123`, `-2.5`, `3e-3`) as
/// integer nanoseconds, exactly where the text has at most nine decimals
/// (f64 would be about 240 ns off at today's epoch times); `None` if it is
/// not a number or does not fit in ±292 years.
pub fn parse_stamp_ns(text: &str) -> Option<i64> {
    let t = text.trim();
    let (neg, digits) = match t.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, t.strip_prefix('+').unwrap_or(t)),
    };
    let plain = !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit() || b == b'.');
    let ns: i64 = if plain && digits.bytes().filter(|&b| b == b'.').count() <= 1 {
        let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
        if int.is_empty() && frac.is_empty() {
            return None;
        }
        let whole: i64 = if int.is_empty() { 0 } else { int.parse().ok()? };
        let mut frac_ns: i64 = 0;
        for (k, b) in frac.bytes().enumerate() {
            let d = i64::from(b - b'0');
            if k < 9 {
                frac_ns = frac_ns * 10 + d;
            } else if k == 9 && d >= 5 {
                frac_ns += 1; // round half up at the tenth decimal
            }
        }
        frac_ns *= 10i64.pow(9u32.saturating_sub(frac.len().min(9) as u32));
        whole.checked_mul(1_000_000_000)?.checked_add(frac_ns)?
    } else {
        // Exponent or other forms: through f64 (exact for small values).
        let x: f64 = digits.parse().ok()?;
        let ns = (x * 1e9).round();
        if !(ns.abs() < 9.2e18) {
            return None;
        }
        ns as i64
    };
    Some(if neg { -ns } else { ns })
}

#[cfg(test)]
mod tests {
    use super::parse_stamp_ns;

    #[test]
    fn val_decimal_stamps_are_exact() {
        assert_eq!(parse_stamp_ns("1600000000.016000123"), Some(1_600_000_000_016_000_123));
        assert_eq!(parse_stamp_ns("1600000000.0160001234"), Some(1_600_000_000_016_000_123));
        assert_eq!(parse_stamp_ns("1600000000.0160001235"), Some(1_600_000_000_016_000_124));
        assert_eq!(parse_stamp_ns("60"), Some(60_000_000_000));
        assert_eq!(parse_stamp_ns(".5"), Some(500_000_000));
        assert_eq!(parse_stamp_ns("-2.25"), Some(-2_250_000_000));
        assert_eq!(parse_stamp_ns("1e-9"), Some(1));
        assert_eq!(parse_stamp_ns("3e-3"), Some(3_000_000));
        for bad in ["", ".", "1.2.3", "abc", "nan", "inf", "1e300", "99999999999999999999"] {
            assert_eq!(parse_stamp_ns(bad), None, "{bad}");
        }
    }
}
