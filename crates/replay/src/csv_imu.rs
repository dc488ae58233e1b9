//! IMU logs as CSV, in the column convention of the peer `pyins`:
//! `time` (s), then either rates `gyro_x,gyro_y,gyro_z` (rad/s) with
//! `accel_x,accel_y,accel_z` (m/s²) at the sample instants, or increments
//! `theta_x,theta_y,theta_z` (rad) with `dv_x,dv_y,dv_z` (m/s) over the
//! interval ending at `time`. Other columns are ignored; column order is free.

use crate::csv_rows::CsvRows;
use crate::error::ReplayError;
use abins_attitude::{IncrementSample, RateSample};
use nalgebra::Vector3;
use std::path::Path;

/// One row of an IMU log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ImuRecord {
    /// Rates at an instant.
    Rate(RateSample),
    /// Increments over the interval ending at the sample time.
    Increment(IncrementSample),
}

impl ImuRecord {
    /// The sample time, s.
    pub fn time_s(&self) -> f64 {
        match self {
            ImuRecord::Rate(s) => s.time_s,
            ImuRecord::Increment(s) => s.time_s,
        }
    }
}

/// Which form the log holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImuForm {
    /// `gyro_*` and `accel_*` columns.
    Rates,
    /// `theta_*` and `dv_*` columns.
    Increments,
}

impl ImuForm {
    /// The form's columns: `time`, then the rotation triad (x, y, z), then
    /// the specific-force triad.
    pub fn columns(self) -> [&'static str; 7] {
        match self {
            ImuForm::Rates => ["time", "gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"],
            ImuForm::Increments => ["time", "theta_x", "theta_y", "theta_z", "dv_x", "dv_y", "dv_z"],
        }
    }
}

/// Streaming reader of an IMU CSV log (constant memory).
#[derive(Debug)]
pub struct ImuCsvReader {
    rows: CsvRows,
    form: ImuForm,
    /// Column indices: time, then six value columns.
    columns: [usize; 7],
    previous_time_s: Option<f64>,
}

impl ImuCsvReader {
    /// Open `path` and read its header row.
    pub fn open(path: &Path) -> Result<Self, ReplayError> {
        let (rows, headers) = CsvRows::open(path)?;
        let header_err = |message: String| ReplayError::Header { path: path.to_owned(), message };
        let find = |name: &str| headers.iter().position(|h| h == name);
        let [_, rates @ ..] = ImuForm::Rates.columns();
        let [_, increments @ ..] = ImuForm::Increments.columns();
        let time = find("time").ok_or_else(|| header_err("no `time` column".into()))?;
        let pick = |names: &[&str; 6]| -> Option<[usize; 6]> {
            let mut out = [0; 6];
            for (o, n) in out.iter_mut().zip(names) {
                *o = find(n)?;
            }
            Some(out)
        };
        let (form, values) = match (pick(&rates), pick(&increments)) {
            (Some(r), None) => (ImuForm::Rates, r),
            (None, Some(i)) => (ImuForm::Increments, i),
            (Some(_), Some(_)) => {
                return Err(header_err(
                    "both rate (gyro_*, accel_*) and increment (theta_*, dv_*) columns; keep one set".into(),
                ));
            }
            (None, None) => {
                let (r, i) = (rates.join(","), increments.join(","));
                return Err(header_err(format!("need {r} (rates) or {i} (increments)")));
            }
        };
        let mut columns = [time; 7];
        columns[1..].copy_from_slice(&values);
        Ok(ImuCsvReader { rows, form, columns, previous_time_s: None })
    }

    /// Rates or increments.
    pub fn form(&self) -> ImuForm {
        self.form
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        self.rows.path()
    }

    /// The next record, `Ok(None)` at the end of the file. Rows whose time
    /// does not increase, with missing fields, or with non-numeric or
    /// non-finite values are errors naming the line.
    pub fn next_record(&mut self) -> Result<Option<ImuRecord>, ReplayError> {
        let names = self.form.columns();
        let Some(row) = self.rows.next()? else {
            return Ok(None);
        };
        let mut v = [0.0; 7];
        for ((&col, out), name) in self.columns.iter().zip(v.iter_mut()).zip(names) {
            *out = row.finite(col, name)?;
        }
        let time_s = v[0];
        if let Some(prev) = self.previous_time_s
            && time_s <= prev
        {
            return Err(row.error(format!("time {time_s} s does not increase (previous row: {prev} s)")));
        }
        self.previous_time_s = Some(time_s);
        let a = Vector3::new(v[1], v[2], v[3]);
        let b = Vector3::new(v[4], v[5], v[6]);
        Ok(Some(match self.form {
            ImuForm::Rates => ImuRecord::Rate(RateSample { time_s, omega_ib_b: a, f_b: b }),
            ImuForm::Increments => ImuRecord::Increment(IncrementSample { time_s, dtheta_b: a, dv_b: b }),
        }))
    }
}

impl Iterator for ImuCsvReader {
    type Item = Result<ImuRecord, ReplayError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.next_record().transpose()
    }
}
