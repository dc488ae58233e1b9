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
}

fn write_err(path: &Path) -> impl Fn(std::io::Error) -> ReplayError + '_ {
    move |source| ReplayError::Io { path: path.to_owned(), error: source }
}

impl NavCsvWriter {
    /// Start writing `path`.
    pub fn create(path: &Path) -> Result<Self, ReplayError> {
        let mut out = AtomicFile::create(path)?;
        writeln!(out, "{NAV_HEADER}").map_err(write_err(path))?;
        Ok(NavCsvWriter { path: path.to_owned(), out, rows: 0, line: Vec::with_capacity(256) })
    }

    /// Append one state ([`nav_row`]).
    pub fn write(&mut self, s: &NavState) -> Result<(), ReplayError> {
        push_row(&mut self.line, &nav_row(s));
        self.out.write_all(&self.line).map_err(write_err(&self.path))?;
        self.rows += 1;
        if self.rows.is_multiple_of(1 << 16) {
            // About 10 MB: the final sync then waits for the tail only.
            self.out.write_back().map_err(write_err(&self.path))?;
        }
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

/// Append `x` as the shortest decimal text that reads back to it
/// (serde_json's float printer: `1.5`, `100.0`, `-0.0`, `1e-7`,
/// `4.973042830621006e-17`), or `NaN`, `inf`, `-inf`: what `str::parse`,
/// numpy and pandas read back to the same bits. Several times faster than
/// `{}`, which also spells 5e-17 with 16 zeros.
fn push_f64(out: &mut Vec<u8>, x: f64) {
    if x.is_finite() {
        // Writing to a Vec cannot fail.
        let _ = serde_json::to_writer(&mut *out, &x);
    } else {
        out.extend_from_slice(if x.is_nan() {
            b"NaN"
        } else if x > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
    }
}

/// `values` as one CSV row, `\n`-terminated, into `line` (cleared first).
fn push_row(line: &mut Vec<u8>, values: &[f64]) {
    line.clear();
    for (k, &x) in values.iter().enumerate() {
        if k > 0 {
            line.push(b',');
        }
        push_f64(line, x);
    }
    line.push(b'\n');
}

/// Writes an IMU log in the form [`crate::ImuCsvReader`] reads.
#[derive(Debug)]
pub struct ImuCsvWriter {
    path: PathBuf,
    out: AtomicFile,
    /// One row's text, reused.
    line: Vec<u8>,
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
        Ok(ImuCsvWriter { path: path.to_owned(), out, line: Vec::with_capacity(192) })
    }

    /// Append one row: the time and the two triads (rate/accel or theta/dv).
    pub fn write(&mut self, time_s: f64, a: &Vector3<f64>, b: &Vector3<f64>) -> Result<(), ReplayError> {
        push_row(&mut self.line, &[time_s, a.x, a.y, a.z, b.x, b.y, b.z]);
        self.out.write_all(&self.line).map_err(write_err(&self.path))
    }

    /// Complete the file under its final name.
    pub fn finish(self) -> Result<(), ReplayError> {
        self.out.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::push_f64;

    #[test]
    fn val_floats_read_back_to_the_same_bits() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut values = vec![0.0, -0.0, 1.0, 100.0, 1e-7, 5e-324, f64::MIN_POSITIVE, f64::MAX, f64::MIN, f64::EPSILON];
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            values.push(f64::from_bits(state));
            values.push((state >> 11) as f64 / (1u64 << 53) as f64 * 720.0 - 360.0);
        }
        values.extend([f64::NAN, f64::INFINITY, -f64::INFINITY]);
        let mut out = Vec::new();
        for x in values {
            out.clear();
            push_f64(&mut out, x);
            let text = std::str::from_utf8(&out).unwrap();
            let back: f64 = text.parse().unwrap_or_else(|_| panic!("{text:?} does not parse"));
            assert!(back.to_bits() == x.to_bits() || (x.is_nan() && back.is_nan()), "{x:?} printed {text:?}");
        }
    }
}
