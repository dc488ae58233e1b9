//! Accelerometer-array logs as CSV: `time` (s), then one column per
//! single-axis accelerometer in geometry order (m/s², any names), and
//! optionally `gyro_x,gyro_y,gyro_z` (rad/s, array axes) as the gyro-based
//! truth. Streamed row by row.

use crate::csv_rows::CsvRows;
use crate::error::ReplayError;
use abins_sensor_model::{ArraySample, SampleSource};
use nalgebra::Vector3;
use std::path::Path;

/// Streaming reader of an array CSV log.
pub struct CsvArrayReader {
    rows: CsvRows,
    time_col: usize,
    accel_cols: Vec<usize>,
    gyro_cols: Option<[usize; 3]>,
    previous_stamp_ns: Option<i64>,
    names: Vec<String>,
}

impl std::fmt::Debug for CsvArrayReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvArrayReader")
            .field("path", &self.rows.path())
            .field("accelerometers", &self.accel_cols.len())
            .finish()
    }
}

impl CsvArrayReader {
    /// Open `path`; it must have `time` and exactly `elements` accelerometer
    /// columns (every column that is not `time` or `gyro_*`).
    pub fn open(path: &Path, elements: usize) -> Result<Self, ReplayError> {
        let (rows, names) = CsvRows::open(path)?;
        let header_err = |message: String| ReplayError::Header { path: path.to_owned(), message };
        let time_col = names.iter().position(|h| h == "time").ok_or_else(|| header_err("no `time` column".into()))?;
        let gyro: Vec<Option<usize>> =
            ["gyro_x", "gyro_y", "gyro_z"].iter().map(|g| names.iter().position(|h| h == g)).collect();
        let gyro_cols = match gyro.as_slice() {
            [Some(x), Some(y), Some(z)] => Some([*x, *y, *z]),
            [None, None, None] => None,
            _ => return Err(header_err("gyro columns must be all of gyro_x, gyro_y, gyro_z or none".into())),
        };
        let accel_cols: Vec<usize> =
            (0..names.len()).filter(|&i| i != time_col && !names[i].starts_with("gyro_")).collect();
        if accel_cols.len() != elements {
            return Err(header_err(format!(
                "the geometry has {elements} accelerometers but the log has {} accelerometer columns",
                accel_cols.len()
            )));
        }
        Ok(CsvArrayReader { rows, time_col, accel_cols, gyro_cols, previous_stamp_ns: None, names })
    }

    /// Whether the log has gyro columns.
    pub fn has_gyro(&self) -> bool {
        self.gyro_cols.is_some()
    }

    /// The next row into `out`, `Ok(false)` at the end. Non-numeric,
    /// non-finite or missing fields and times that do not increase are
    /// errors naming the line.
    pub fn next_row_into(&mut self, out: &mut ArraySample) -> Result<bool, ReplayError> {
        let Some(row) = self.rows.next()? else {
            return Ok(false);
        };
        let names = &self.names;
        let field = |col: usize| row.finite(col, &names[col]);
        let time_s = field(self.time_col)?;
        let time_text = row.get(self.time_col).unwrap_or("");
        let stamp_ns = crate::bounded::parse_stamp_ns(time_text)
            .ok_or_else(|| row.error(format!("time {time_text:?} is not a time in seconds within ±292 years")))?;
        if let Some(prev) = self.previous_stamp_ns
            && stamp_ns <= prev
        {
            return Err(
                row.error(format!("time {time_text} s does not increase (previous row: {} s)", prev as f64 * 1e-9))
            );
        }
        out.readings_mps2.clear();
        for &c in &self.accel_cols {
            out.readings_mps2.push(field(c)?);
        }
        out.gyro_b_rad_s = match self.gyro_cols {
            Some([x, y, z]) => Some(Vector3::new(field(x)?, field(y)?, field(z)?)),
            None => None,
        };
        out.time_s = time_s;
        out.stamp_ns = stamp_ns;
        out.saturated.clear();
        out.gyro_saturated = false;
        out.imu_gyros_sensor_rad_s.clear();
        self.previous_stamp_ns = Some(stamp_ns);
        Ok(true)
    }
}

impl SampleSource for CsvArrayReader {
    type Error = ReplayError;
    fn next_into(&mut self, out: &mut ArraySample) -> Result<bool, ReplayError> {
        self.next_row_into(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, content: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("abins-csv-array-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, content).unwrap();
        p
    }

    #[test]
    fn regress_reads_rows_and_checks_the_column_count() {
        let p = temp("ok.csv", "time,a1,a2,gyro_x,gyro_y,gyro_z\n0,1,2,0.1,0.2,0.3\n0.01,3,4,0,0,0\n");
        let mut r = CsvArrayReader::open(&p, 2).unwrap();
        assert!(r.has_gyro());
        let row = r.next_sample().unwrap().unwrap();
        assert_eq!(row.readings_mps2, vec![1.0, 2.0]);
        assert_eq!(row.gyro_b_rad_s, Some(Vector3::new(0.1, 0.2, 0.3)));
        assert!(r.next_sample().unwrap().is_some());
        assert!(r.next_sample().unwrap().is_none());
        let msg = CsvArrayReader::open(&p, 6).unwrap_err().to_string();
        assert!(msg.contains("6 accelerometers") && msg.contains("2 accelerometer columns"), "{msg}");
        let p = temp("bad.csv", "time,a1,a2\n0,1,2\n0.01,inf,4\n");
        let mut r = CsvArrayReader::open(&p, 2).unwrap();
        r.next_sample().unwrap();
        let msg = r.next_sample().unwrap_err().to_string();
        assert!(msg.contains("line 3") && msg.contains("a1") && msg.contains("not finite"), "{msg}");
    }
}
