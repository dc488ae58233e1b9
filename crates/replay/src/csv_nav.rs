//! Navigation solutions and IMU logs written as CSV (degrees at this edge).

use crate::csv_imu::ImuForm;
use crate::error::ReplayError;
use crate::output::AtomicFile;
use abins_attitude::euler_from_quat;
use abins_navigation::NavState;
use nalgebra::Vector3;
use std::fs::File;
use std::io::{BufWriter, Write};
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
    csv: FloatCsv<AtomicFile>,
}

impl NavCsvWriter {
    /// Start writing `path`.
    pub fn create(path: &Path) -> Result<Self, ReplayError> {
        Ok(NavCsvWriter { csv: FloatCsv::create(AtomicFile::create(path)?, path, NAV_HEADER, "NaN")? })
    }

    /// Append one state ([`nav_row`]).
    pub fn write(&mut self, s: &NavState) -> Result<(), ReplayError> {
        self.csv.push(&nav_row(s))
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.csv.rows()
    }

    /// Complete the file under its final name.
    pub fn finish(self) -> Result<(), ReplayError> {
        self.csv.finish()?.commit()
    }
}

/// Writes an IMU log in the form [`crate::ImuCsvReader`] reads.
#[derive(Debug)]
pub struct ImuCsvWriter {
    csv: FloatCsv<AtomicFile>,
}

impl ImuCsvWriter {
    /// Start writing `path` in the given form.
    pub fn create(path: &Path, form: ImuForm) -> Result<Self, ReplayError> {
        let header = form.columns().join(",");
        Ok(ImuCsvWriter { csv: FloatCsv::create(AtomicFile::create(path)?, path, &header, "NaN")? })
    }

    /// Append one row: the time and the two triads (rate/accel or theta/dv).
    pub fn write(&mut self, time_s: f64, a: &Vector3<f64>, b: &Vector3<f64>) -> Result<(), ReplayError> {
        self.csv.push(&[time_s, a.x, a.y, a.z, b.x, b.y, b.z])
    }

    /// Complete the file under its final name.
    pub fn finish(self) -> Result<(), ReplayError> {
        self.csv.finish()?.commit()
    }
}

/// An output file that can be told to start writing its data to disk
/// without waiting ([`crate::start_write_back`]), so that a long file's
/// final sync waits for its tail only.
pub trait WriteBack: Write {
    /// Flush, and start writing what the file holds to disk.
    fn write_back(&mut self) -> std::io::Result<()>;
}

impl WriteBack for AtomicFile {
    fn write_back(&mut self) -> std::io::Result<()> {
        AtomicFile::write_back(self)
    }
}

impl WriteBack for BufWriter<File> {
    fn write_back(&mut self) -> std::io::Result<()> {
        self.flush()?;
        crate::start_write_back(self.get_ref());
        Ok(())
    }
}

/// Bytes of text gathered before they go to the file in one write.
const BLOCK_BYTES: usize = 64 * 1024;

/// Rows between starts of a file's write-back (10–20 MB of text).
const WRITE_BACK_ROWS: u64 = 1 << 16;

/// A CSV file of float rows: the navigation and IMU CSVs and the report's
/// `timeseries.csv`. The text is gathered into blocks of 64 KiB: a full
/// block goes to the file in one write, which a file's 8 KiB buffer hands
/// straight to the system (row by row, every byte was copied once more,
/// into that buffer). Every 65 536 rows the file's write-back starts.
///
/// The one float format of every CSV abins writes: the shortest text that
/// reads back to the same `f64` (serde_json's printer: `1.5`, `100.0`,
/// `-0.0`, `1e-7`, `4.973042830621006e-17`), `inf`, `-inf`, and NaN as the
/// writer chooses; what `str::parse`, numpy and pandas read back to the
/// same bits, and several times faster than `{}` (which also spells 5e-17
/// with 16 zeros).
#[derive(Debug)]
pub struct FloatCsv<W> {
    out: W,
    /// The file's name in errors (its final one).
    path: PathBuf,
    text: Vec<u8>,
    nan: &'static str,
    rows: u64,
}

impl<W: WriteBack> FloatCsv<W> {
    /// Start `out`, the file to be called `path`, with the `header` line;
    /// NaN is written as `nan` (`"NaN"`, or `""`: an empty field).
    pub fn create(mut out: W, path: &Path, header: &str, nan: &'static str) -> Result<Self, ReplayError> {
        writeln!(out, "{header}").map_err(write_err(path))?;
        Ok(FloatCsv { out, path: path.to_owned(), text: Vec::with_capacity(BLOCK_BYTES + 1024), nan, rows: 0 })
    }

    /// Append `values` as one row.
    pub fn push(&mut self, values: &[f64]) -> Result<(), ReplayError> {
        push_row(&mut self.text, values, self.nan);
        self.rows += 1;
        let err = write_err(&self.path);
        if self.text.len() >= BLOCK_BYTES {
            self.out.write_all(&self.text).map_err(&err)?;
            self.text.clear();
        }
        if self.rows.is_multiple_of(WRITE_BACK_ROWS) {
            self.out.write_back().map_err(&err)?;
        }
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Write the rest and flush; the file comes back (to be committed).
    pub fn finish(mut self) -> Result<W, ReplayError> {
        let err = write_err(&self.path);
        self.out.write_all(&self.text).and_then(|_| self.out.flush()).map_err(err)?;
        Ok(self.out)
    }
}

fn write_err(path: &Path) -> impl Fn(std::io::Error) -> ReplayError + '_ {
    move |error| ReplayError::Io { path: path.to_owned(), error }
}

/// `values` as one `\n`-terminated CSV row appended to `text`, in
/// [`FloatCsv`]'s float format, NaN spelled `nan`.
fn push_row(text: &mut Vec<u8>, values: &[f64], nan: &str) {
    for (k, &x) in values.iter().enumerate() {
        if k > 0 {
            text.push(b',');
        }
        if x.is_finite() {
            // Writing to a Vec cannot fail.
            let _ = serde_json::to_writer(&mut *text, &x);
        } else {
            let word = if x.is_nan() {
                nan
            } else if x > 0.0 {
                "inf"
            } else {
                "-inf"
            };
            text.extend_from_slice(word.as_bytes());
        }
    }
    text.push(b'\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ImuCsvReader, ImuRecord};
    use nalgebra::UnitQuaternion;

    /// Rows across many blocks and a part-filled last one all reach the
    /// file, in order, each value to its bits: the navigation file against
    /// [`nav_row`], the IMU file through [`ImuCsvReader`].
    #[test]
    fn regress_every_row_reaches_the_file_across_blocks() {
        let dir = tempfile::tempdir().unwrap();
        let n = 3 * BLOCK_BYTES / 100 + 17; // rows are about 180 and 120 bytes
        let state = |k: usize| {
            let t = k as f64 * 0.01;
            NavState {
                time_s: t,
                lat_rad: (55.0 + 1e-6 * t).to_radians(),
                lon_rad: (37.0 - 2e-6 * t).to_radians(),
                alt_m: 1500.0 + t.sin(),
                v_n: Vector3::new(5.0, -3.0 * t.cos(), 0.2),
                q_nb: UnitQuaternion::from_euler_angles(0.01 * t, 0.02, -0.5 + 0.001 * t),
            }
        };
        let nav = dir.path().join("nav.csv");
        let mut w = NavCsvWriter::create(&nav).unwrap();
        (0..n).for_each(|k| w.write(&state(k)).unwrap());
        w.finish().unwrap();
        let text = std::fs::read_to_string(&nav).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(NAV_HEADER));
        for k in 0..n {
            let line = lines.next().unwrap_or_else(|| panic!("{n} rows written, file ends at row {k}"));
            let got: Vec<u64> = line.split(',').map(|x| x.parse::<f64>().unwrap().to_bits()).collect();
            let want: Vec<u64> = nav_row(&state(k)).iter().map(|x| x.to_bits()).collect();
            assert_eq!(got, want, "row {k}");
        }
        assert_eq!(lines.next(), None);

        let imu = dir.path().join("imu.csv");
        let mut w = ImuCsvWriter::create(&imu, ImuForm::Rates).unwrap();
        let triads = |k: usize| (Vector3::new(k as f64, 0.5, -1e-9), Vector3::new(0.1, -9.81, k as f64 * 1e-3));
        for k in 0..n {
            let (a, b) = triads(k);
            w.write(k as f64 * 0.01, &a, &b).unwrap();
        }
        w.finish().unwrap();
        let mut r = ImuCsvReader::open(&imu).unwrap();
        for k in 0..n {
            let Some(ImuRecord::Rate(s)) = r.next_record().unwrap() else { panic!("row {k}: no rate record") };
            let (a, b) = triads(k);
            assert_eq!((s.time_s, s.omega_ib_b, s.f_b), (k as f64 * 0.01, a, b), "row {k}");
        }
        assert_eq!(r.next_record().unwrap(), None);
    }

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
            push_row(&mut out, &[x], "NaN");
            let text = std::str::from_utf8(&out).unwrap().trim_end_matches('\n');
            let back: f64 = text.parse().unwrap_or_else(|_| panic!("{text:?} does not parse"));
            assert!(back.to_bits() == x.to_bits() || (x.is_nan() && back.is_nan()), "{x:?} printed {text:?}");
            out.clear();
        }
        // NaN as the writer spells it: an empty field.
        push_row(&mut out, &[1.5, f64::NAN, -f64::INFINITY], "");
        assert_eq!(out, b"1.5,,-inf\n");
    }
}
