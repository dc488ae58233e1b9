//! The initial navigation state as users give it (degrees at this edge),
//! shared by the CLI's `replay` and `strapdown` and the Python bindings.

use crate::PipelineError;
use abins_attitude::quat_from_euler;
use abins_navigation::NavState;
use nalgebra::Vector3;

/// Initial values before roll and pitch may come from levelling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Initial {
    /// Geodetic latitude, deg.
    pub lat_deg: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Height above the WGS-84 ellipsoid, m.
    pub alt_m: f64,
    /// Roll, deg (`None`: levelled, else 0).
    pub roll_deg: Option<f64>,
    /// Pitch, deg (`None`: levelled, else 0).
    pub pitch_deg: Option<f64>,
    /// Heading, deg.
    pub heading_deg: f64,
    /// Velocity, NED, m/s.
    pub v_n: Vector3<f64>,
}

impl Initial {
    /// Roll and pitch not given, from the mean specific force `mean_f_b`
    /// (body axes, m/s²) of the log `input` at rest: returns the levelled
    /// (roll, pitch), rad, or `None` when both were given.
    pub fn level(&mut self, input: &str, mean_f_b: &Vector3<f64>) -> Result<Option<(f64, f64)>, PipelineError> {
        if self.roll_deg.is_some() && self.pitch_deg.is_some() {
            return Ok(None);
        }
        let (roll, pitch) = abins_navigation::level(mean_f_b)
            .map_err(|e| PipelineError::Data(format!("{input}: cannot level: {e}")))?;
        self.roll_deg.get_or_insert(roll.to_degrees());
        self.pitch_deg.get_or_insert(pitch.to_degrees());
        Ok(Some((roll, pitch)))
    }

    /// The navigation state at `time_s`, roll and pitch defaulting to zero.
    pub fn state(&self, time_s: f64) -> NavState {
        NavState {
            time_s,
            lat_rad: self.lat_deg.to_radians(),
            lon_rad: self.lon_deg.to_radians(),
            alt_m: self.alt_m,
            v_n: self.v_n,
            q_nb: quat_from_euler(
                self.roll_deg.unwrap_or(0.0).to_radians(),
                self.pitch_deg.unwrap_or(0.0).to_radians(),
                self.heading_deg.to_radians(),
            ),
        }
    }
}
