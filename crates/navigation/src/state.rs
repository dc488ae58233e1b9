//! The navigation state and its initialisation.

use crate::error::NavError;
use nalgebra::{UnitQuaternion, Vector3};

/// Position, velocity and attitude at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    /// Time, s.
    pub time_s: f64,
    /// Geodetic latitude, rad.
    pub lat_rad: f64,
    /// Longitude, rad.
    pub lon_rad: f64,
    /// Height above the WGS-84 ellipsoid, m.
    pub alt_m: f64,
    /// Velocity relative to the Earth in NED, m/s.
    pub v_n: Vector3<f64>,
    /// Attitude, body (FRD) to NED.
    pub q_nb: UnitQuaternion<f64>,
}

/// How far a state is from a reference state, in the reference's NED axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateDifference {
    /// North position difference, m.
    pub north_m: f64,
    /// East position difference, m.
    pub east_m: f64,
    /// Down position difference, m.
    pub down_m: f64,
    /// Velocity difference (state − reference), NED, m/s.
    pub v_n_mps: Vector3<f64>,
    /// Small-angle attitude difference: the rotation vector of
    /// `q_nb · q_nb,refᵀ` in NED (roll/pitch tilt in x, y; heading in z), rad.
    pub attitude_n_rad: Vector3<f64>,
}

impl StateDifference {
    /// Horizontal position difference, m.
    pub fn horizontal_m(&self) -> f64 {
        self.north_m.hypot(self.east_m)
    }
    /// Total attitude difference angle, rad.
    pub fn attitude_angle_rad(&self) -> f64 {
        self.attitude_n_rad.norm()
    }
}

impl NavState {
    /// `self − reference`, with the position difference mapped to metres by
    /// the reference's radii of curvature (exact to first order in the
    /// difference, which is what errors of an INS are).
    pub fn difference(&self, reference: &NavState) -> StateDifference {
        let (north_m, east_m) = self.north_east_m(reference);
        StateDifference {
            north_m,
            east_m,
            down_m: reference.alt_m - self.alt_m,
            v_n_mps: self.v_n - reference.v_n,
            attitude_n_rad: abins_attitude::rotation::rotation_vector_from_quat(
                &(self.q_nb * reference.q_nb.inverse()),
            ),
        }
    }

    /// The north and east parts of [`NavState::difference`] alone, m (a
    /// track to plot needs no attitude difference).
    pub fn north_east_m(&self, reference: &NavState) -> (f64, f64) {
        let r = crate::earth::Radii::at(reference.lat_rad);
        let dlon = (self.lon_rad - reference.lon_rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        (
            (self.lat_rad - reference.lat_rad) * (r.meridian_m + reference.alt_m),
            dlon * (r.prime_vertical_m + reference.alt_m) * reference.lat_rad.cos(),
        )
    }
}

/// Highest |latitude| the NED mechanization accepts (the transport rate
/// grows as `tan L`; a wander-azimuth frame would be needed closer to a pole).
pub const MAX_ABS_LAT_RAD: f64 = 89.5 * std::f64::consts::PI / 180.0;

impl NavState {
    /// Check that every field is finite and the latitude usable.
    pub fn validate(&self) -> Result<(), NavError> {
        let t = self.time_s;
        let finite = |x: f64, quantity| {
            if x.is_finite() { Ok(()) } else { Err(NavError::NonFinite { quantity, time_s: t }) }
        };
        finite(t, "time_s")?;
        finite(self.lat_rad, "lat_rad")?;
        finite(self.lon_rad, "lon_rad")?;
        finite(self.alt_m, "alt_m")?;
        for x in self.v_n.iter() {
            finite(*x, "v_n")?;
        }
        for x in self.q_nb.coords.iter() {
            finite(*x, "q_nb")?;
        }
        if self.lat_rad.abs() > MAX_ABS_LAT_RAD {
            return Err(NavError::Latitude {
                lat_deg: self.lat_rad.to_degrees(),
                limit_deg: MAX_ABS_LAT_RAD.to_degrees(),
            });
        }
        Ok(())
    }
}

/// Roll and pitch (rad) of a body at rest from its mean specific force
/// `f_b` (m/s²): at rest `f^b = C_n^b (0, 0, −g)`, so
/// `roll = atan2(−f_y, −f_z)`, `pitch = atan2(f_x, √(f_y² + f_z²))`.
/// Heading is not observable from accelerometers.
pub fn level(mean_f_b: &Vector3<f64>) -> Result<(f64, f64), NavError> {
    let n = mean_f_b.norm();
    if !n.is_finite() || n < 1.0 {
        return Err(NavError::InvalidParameter { what: "mean specific force for levelling, m/s²", value: n });
    }
    let roll = (-mean_f_b.y).atan2(-mean_f_b.z);
    let pitch = mean_f_b.x.atan2(mean_f_b.y.hypot(mean_f_b.z));
    Ok((roll, pitch))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn val_difference_of_known_offsets() {
        let base = NavState {
            time_s: 0.0,
            lat_rad: 0.9,
            lon_rad: 3.1,
            alt_m: 100.0,
            v_n: Vector3::new(1.0, 2.0, 3.0),
            q_nb: UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
        };
        let r = crate::earth::Radii::at(0.9);
        let mut s = base;
        s.lat_rad += 1.0 / (r.meridian_m + 100.0);
        // The same longitude written 2 pi lower must not count as 40 000 km.
        s.lon_rad = base.lon_rad + 2.0 / ((r.prime_vertical_m + 100.0) * 0.9f64.cos()) - std::f64::consts::TAU;
        s.alt_m = 97.0;
        s.q_nb = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1e-3) * base.q_nb;
        let d = s.difference(&base);
        assert_relative_eq!(d.north_m, 1.0, epsilon = 1e-6);
        assert_relative_eq!(d.east_m, 2.0, epsilon = 1e-6);
        assert_relative_eq!(d.down_m, 3.0, epsilon = 1e-12);
        assert_relative_eq!(d.attitude_n_rad, Vector3::new(0.0, 0.0, 1e-3), epsilon = 1e-15);
    }

    #[test]
    fn val_levelling_inverts_the_static_specific_force() {
        for (r, p) in [(0.2, -0.3), (-2.5, 1.2), (3.0, 0.0)] {
            let q = UnitQuaternion::from_euler_angles(r, p, 1.0);
            let f_b = q.inverse_transform_vector(&Vector3::new(0.0, 0.0, -9.8));
            let (r2, p2) = level(&f_b).unwrap();
            assert_relative_eq!(r2, r, epsilon = 1e-14);
            assert_relative_eq!(p2, p, epsilon = 1e-14);
        }
        assert!(level(&Vector3::zeros()).is_err());
    }
}
