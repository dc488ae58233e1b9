//! Navigation solutions and IMU logs written as CSV (degrees at this edge).

use crate::csv_imu::ImuForm;
use crate::error::ReplayError;
use crate::output::AtomicFile;
use abins_attitude::euler_from_quat;
use abins_navigation::NavState;
use nalgebra::Vector3;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Header of a navigation CSV (the column names of the peer `pyins`).
pub const NAV_HEADER: &str = "time,lat,lon,alt,VN,VE,VD,roll,pitch,heading";

/// One navigation CSV row's values, in [`NAV_HEADER`]'s order and units
/// (s, deg, deg, m, m/s × 3, deg × 3; heading in (−180°, 180°]): what
/// [`NavCsvWriter`] prints, and what the Python bindings return.
pub fn nav_row(s: &NavState) -> [f64; 10] {
    let (roll, pitch, heading) = euler_from_quat(&s.q_nb);
    [
        s.time_s,
        s.lat_rad.to_degrees(),
        s.lon_rad.to_degrees(),
        s.alt_m,
        s.v_n.x,
        s.v_n.y,
        s.v_n.z,
        roll.to_degrees(),
        pitch.to_degrees(),
        heading.to_degrees(),
    ]
}

/// Writes `time,lat,lon,alt,VN,VE,VD,roll,pitch,heading` rows (s, deg, deg,
/// m, m/s, deg) to a file that gets its final name on [`NavCsvWriter::finish`].
#[derive(Debug)]
pub struct NavCsvWriter {
    path: PathBuf,
    out: AtomicFile,
    rows: u64,
    /// One row's text, reused.
    line: Vec<u8>,
    /// Scratch for [`push_display_f64`].
    scratch: Vec<u8>,
}

fn write_err(path: &Path) -> impl Fn(std::io::Error) -> ReplayError + '_ {
    move |source| ReplayError::Io { path: path.to_owned(), error: source }
}

impl NavCsvWriter {
    /// Start writing `path`.
    pub fn create(path: &Path) -> Result<Self, ReplayError> {
        let mut out = AtomicFile::create(path)?;
        writeln!(out, "{NAV_HEADER}").map_err(write_err(path))?;
        Ok(NavCsvWriter {
            path: path.to_owned(),
            out,
            rows: 0,
            line: Vec::with_capacity(256),
            scratch: Vec::with_capacity(32),
        })
    }

    /// Append one state ([`nav_row`]).
    pub fn write(&mut self, s: &NavState) -> Result<(), ReplayError> {
        let values = nav_row(s);
        self.line.clear();
        for (k, &x) in values.iter().enumerate() {
            if k > 0 {
                self.line.push(b',');
            }
            push_display_f64(&mut self.line, x, &mut self.scratch);
        }
        self.line.push(b'\n');
        self.out.write_all(&self.line).map_err(write_err(&self.path))?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Complete the file under its final name.
    pub fn finish(self) -> Result<(), ReplayError> {
        self.out.commit()
    }
}

/// Append `x` exactly as `format!("{x}")` writes it (shortest round-trip
/// digits, never an exponent, no `.0` on integers, `-0` for negative
/// zero), about three times faster: the digits come from ryu (through
/// `serde_json`, which prints finite floats with it), laid out here the way
/// `core::fmt` lays out its own shortest digits. Both pick the shortest
/// digit string that reads back to `x`, the closest one when several do.
fn push_display_f64(out: &mut Vec<u8>, x: f64, scratch: &mut Vec<u8>) {
    if !x.is_finite() {
        // NaN, inf, -inf: rare, and serde_json would write `null`.
        // Writing to a Vec cannot fail.
        let _ = write!(out, "{x}");
        return;
    }
    scratch.clear();
    // Writing a finite f64 to a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *scratch, &x);
    // ryu's text: `-`?, digits with at most one `.`, then `e` and a signed
    // exponent or nothing (`1.5`, `100.0`, `1e-7`, `1.2345e20`, `-0.0`).
    let text = scratch.as_slice();
    // The common case: not an integer, and x = m·2^e (m odd) with e < −26,
    // which no tie can be (see `is_tie`). Where ryu then writes no exponent
    // its text is `{}`'s: `-`?, the digits, `.` at its place, no padding.
    let bits = x.to_bits();
    let odd_exponent = ((bits >> 52) & 0x7ff).max(1) as i32 - 1075 + bits.trailing_zeros().min(52) as i32;
    if x != 0.0 && odd_exponent < -26 && !text.contains(&b'e') {
        out.extend_from_slice(text);
        return;
    }
    let (negative, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    let (mantissa, exp10) = match text.iter().position(|&b| b == b'e') {
        Some(i) => {
            let e = std::str::from_utf8(&text[i + 1..]).ok().and_then(|e| e.parse::<i32>().ok()).unwrap_or(0);
            (&text[..i], e)
        }
        None => (text, 0),
    };
    // Significant digits d₁d₂… and `point` with x = 0.d₁d₂… × 10^point
    // (core::fmt's convention).
    let mut digits = [0u8; 40];
    let mut n = 0;
    let mut point = exp10;
    let mut before_dot = true;
    for &b in mantissa {
        if b == b'.' {
            before_dot = false;
            continue;
        }
        if n == 0 && b == b'0' {
            // A leading zero: shifts the point, is not a digit.
            if !before_dot {
                point -= 1;
            }
            continue;
        }
        if n < digits.len() {
            digits[n] = b;
            n += 1;
        }
        if before_dot {
            point += 1;
        }
    }
    while n > 0 && digits[n - 1] == b'0' {
        n -= 1;
    }
    // On an exact tie between two shortest digit strings ryu takes the even
    // one, core::fmt the upper one (…562.25 → ryu …562.2, `{}` …562.3).
    // The tie makes the last digit even, so adding one never carries.
    if n > 0 && digits[n - 1] < b'9' && is_tie(x.abs(), &digits[..n], point - n as i32 - 1) {
        digits[n - 1] += 1;
    }
    if negative {
        out.push(b'-');
    }
    let digits = &digits[..n];
    if digits.is_empty() {
        out.push(b'0');
    } else if point <= 0 {
        out.extend_from_slice(b"0.");
        out.extend(std::iter::repeat_n(b'0', point.unsigned_abs() as usize));
        out.extend_from_slice(digits);
    } else if (point as usize) < digits.len() {
        let (int, frac) = digits.split_at(point as usize);
        out.extend_from_slice(int);
        out.push(b'.');
        out.extend_from_slice(frac);
    } else {
        out.extend_from_slice(digits);
        out.extend(std::iter::repeat_n(b'0', point as usize - digits.len()));
    }
}

/// Whether `x` (finite, positive) is exactly `digits` followed by a `5`,
/// times `10^k`: the midpoint between `digits` and the next string up.
fn is_tie(x: f64, digits: &[u8], k: i32) -> bool {
    // x = m·2^e with m odd.
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1 << 52) - 1);
    let (mut m, mut e) = if biased == 0 { (fraction, -1074) } else { (fraction | 1 << 52, biased - 1075) };
    if m == 0 {
        return false;
    }
    e += m.trailing_zeros() as i32;
    m >>= m.trailing_zeros();
    // For k < 0, x·10^−k = m·5^−k·2^(e−k) must be the odd number
    // digits·10 + 5, so e = k; for k ≥ 0, x is an integer, so e ≥ 0. This
    // rules out nearly every value before any arithmetic on the digits.
    if (k < 0 && e != k) || (k >= 0 && e < 0) {
        return false;
    }
    let Some(tie) = digits
        .iter()
        .try_fold(0u128, |a, &d| a.checked_mul(10)?.checked_add(u128::from(d - b'0')))
        .and_then(|t| t.checked_mul(10)?.checked_add(5))
    else {
        return false;
    };
    let m = u128::from(m);
    if k >= 0 {
        // x = tie·10^k.
        let Some(target) = 10u128.checked_pow(k as u32).and_then(|p| p.checked_mul(tie)) else {
            return false;
        };
        e < 128 && m.checked_shl(e as u32).is_some_and(|v| v >> e == m && v == target)
    } else {
        // m·5^−k = tie.
        5u128.checked_pow(k.unsigned_abs()).and_then(|p| p.checked_mul(m)) == Some(tie)
    }
}

/// Writes an IMU log in the form [`crate::ImuCsvReader`] reads.
#[derive(Debug)]
pub struct ImuCsvWriter {
    path: PathBuf,
    out: AtomicFile,
}

impl ImuCsvWriter {
    /// Start writing `path` in the given form.
    pub fn create(path: &Path, form: ImuForm) -> Result<Self, ReplayError> {
        let mut out = AtomicFile::create(path)?;
        let header = match form {
            ImuForm::Rates => "time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z",
            ImuForm::Increments => "time,theta_x,theta_y,theta_z,dv_x,dv_y,dv_z",
        };
        writeln!(out, "{header}").map_err(write_err(path))?;
        Ok(ImuCsvWriter { path: path.to_owned(), out })
    }

    /// Append one row: the time and the two triads (rate/accel or theta/dv).
    pub fn write(&mut self, time_s: f64, a: &Vector3<f64>, b: &Vector3<f64>) -> Result<(), ReplayError> {
        writeln!(self.out, "{},{},{},{},{},{},{}", time_s, a.x, a.y, a.z, b.x, b.y, b.z).map_err(write_err(&self.path))
    }

    /// Complete the file under its final name.
    pub fn finish(self) -> Result<(), ReplayError> {
        self.out.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::push_display_f64;

    fn check(x: f64) {
        let mut out = Vec::new();
        let mut scratch = Vec::new();
        push_display_f64(&mut out, x, &mut scratch);
        assert_eq!(std::str::from_utf8(&out).unwrap(), format!("{x}"), "bits {:#018x}", x.to_bits());
    }

    #[test]
    fn floats_print_as_display_does() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            100.0,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            1e23,
            1e-5,
            1e-6,
            1e-7,
            123.456,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            9.809000000000001,
            f64::NAN,
            f64::INFINITY,
            -f64::INFINITY,
        ] {
            check(x);
        }
        // Random bit patterns (every exponent) and values of navigation size.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        // Exact ties between two shortest strings (…562.25).
        for m in 0..100_000u64 {
            check((1u64 << 50) as f64 + m as f64 * 0.25);
            check((1u64 << 53) as f64 + m as f64 * 2.0);
            check(m as f64 * 0.5 + 1e15);
        }
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            check(f64::from_bits(state));
            check((state >> 11) as f64 / (1u64 << 53) as f64 * 720.0 - 360.0);
            check(((state >> 40) as f64) / 1000.0);
        }
    }
}
