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

/// Writes `time,lat,lon,alt,VN,VE,VD,roll,pitch,heading` rows (s, deg, deg,
/// m, m/s, deg) to a file that gets its final name on [`NavCsvWriter::finish`].
#[derive(Debug)]
pub struct NavCsvWriter {
    path: PathBuf,
    out: AtomicFile,
    rows: u64,
}

fn write_err(path: &Path) -> impl Fn(std::io::Error) -> ReplayError + '_ {
    move |source| ReplayError::Io { path: path.to_owned(), error: source }
}

impl NavCsvWriter {
    /// Start writing `path`.
    pub fn create(path: &Path) -> Result<Self, ReplayError> {
        let mut out = AtomicFile::create(path)?;
        writeln!(out, "{NAV_HEADER}").map_err(write_err(path))?;
        Ok(NavCsvWriter { path: path.to_owned(), out, rows: 0 })
    }

    /// Append one state. Heading is in (−180°, 180°].
    pub fn write(&mut self, s: &NavState) -> Result<(), ReplayError> {
        let (roll, pitch, heading) = euler_from_quat(&s.q_nb);
        writeln!(
            self.out,
            "{},{},{},{},{},{},{},{},{},{}",
            s.time_s,
            s.lat_rad.to_degrees(),
            s.lon_rad.to_degrees(),
            s.alt_m,
            s.v_n.x,
            s.v_n.y,
            s.v_n.z,
            roll.to_degrees(),
            pitch.to_degrees(),
            heading.to_degrees()
        )
        .map_err(write_err(&self.path))?;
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
