//! WGS-84 Earth model: ellipsoid, radii of curvature, normal gravity, Earth
//! rate and transport rate, all in the local-level NED frame.
//!
//! Formulas: NIMA TR8350.2 (WGS-84 definition) and Groves, *Principles of
//! GNSS, Inertial, and Multisensor Integrated Navigation Systems*, 2nd ed.,
//! §2.4 and §2.4.7.

use nalgebra::Vector3;

/// Semi-major axis `a`, m.
pub const A_M: f64 = 6_378_137.0;
/// Flattening `f`.
pub const FLATTENING: f64 = 1.0 / 298.257_223_563;
/// First eccentricity squared `e² = f (2 − f)`.
pub const E2: f64 = FLATTENING * (2.0 - FLATTENING);
/// Semi-minor axis `b = a (1 − f)`, m.
pub const B_M: f64 = A_M * (1.0 - FLATTENING);
/// Earth rotation rate `ω_ie`, rad/s.
pub const OMEGA_IE_RAD_S: f64 = 7.292_115e-5;
/// Earth gravitational constant `GM`, m³/s².
pub const GM_M3PS2: f64 = 3.986_004_418e14;
/// Normal gravity on the equator `γ_e`, m/s².
pub const GAMMA_EQUATOR_MPS2: f64 = 9.780_325_335_9;
/// Normal gravity at the poles `γ_p`, m/s².
pub const GAMMA_POLE_MPS2: f64 = 9.832_184_937_8;

/// Somigliana's constant `k = (b γ_p − a γ_e) / (a γ_e)`.
const SOMIGLIANA_K: f64 = (B_M * GAMMA_POLE_MPS2 - A_M * GAMMA_EQUATOR_MPS2) / (A_M * GAMMA_EQUATOR_MPS2);
/// `m = ω² a² b / GM`, the ratio of centrifugal to gravitational force on the equator.
const M_RATIO: f64 = OMEGA_IE_RAD_S * OMEGA_IE_RAD_S * A_M * A_M * B_M / GM_M3PS2;

/// How normal gravity varies with height above the ellipsoid.
///
/// Both start from Somigliana's closed formula on the ellipsoid surface,
/// `γ₀(L) = γ_e (1 + k sin²L) / √(1 − e² sin²L)`; they differ in the
/// free-air correction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GravityModel {
    /// WGS-84 second-order free-air correction (TR8350.2 eq. 4-3, Groves
    /// eq. 2.140): `γ = γ₀ [1 − 2/a (1 + f + m − 2f sin²L) h + 3 h²/a²]`.
    #[default]
    Wgs84,
    /// The linear correction `γ = γ₀ (1 − 2h/a)` used by the peer `pyins`.
    /// It differs from [`GravityModel::Wgs84`] by about 1e-5 m/s² at 1.5 km,
    /// which a free vertical channel turns into hundreds of metres in an
    /// hour, so data simulated with one model must be replayed with it.
    LinearHeight,
}

impl GravityModel {
    /// Magnitude of normal gravity (gravitation plus centrifugal), m/s², at
    /// geodetic latitude `lat_rad` and ellipsoidal height `alt_m`.
    pub fn gravity_mps2(self, lat_rad: f64, alt_m: f64) -> f64 {
        let sin2 = lat_rad.sin().powi(2);
        self.gravity_from_sin2(sin2, 1.0 / (1.0 - E2 * sin2).sqrt(), alt_m)
    }

    /// [`GravityModel::gravity_mps2`] from `sin²L` and `1/√(1 − e² sin²L)`,
    /// which the mechanization already has (saves a `sin` and a `sqrt` per step).
    #[inline]
    pub fn gravity_from_sin2(self, sin2: f64, inv_sqrt_x: f64, alt_m: f64) -> f64 {
        let surface = GAMMA_EQUATOR_MPS2 * (1.0 + SOMIGLIANA_K * sin2) * inv_sqrt_x;
        match self {
            GravityModel::Wgs84 => {
                let linear = 2.0 / A_M * (1.0 + FLATTENING + M_RATIO - 2.0 * FLATTENING * sin2);
                surface * (1.0 - linear * alt_m + alt_m * alt_m * (3.0 / (A_M * A_M)))
            }
            GravityModel::LinearHeight => surface * (1.0 - 2.0 * alt_m / A_M),
        }
    }

    /// Normal gravity vector `g_n` in NED, m/s². It is taken along the
    /// ellipsoid normal (the north component, below 1e-8 g per km of
    /// height, is neglected by both models).
    pub fn gravity_n(self, lat_rad: f64, alt_m: f64) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.gravity_mps2(lat_rad, alt_m))
    }
}

/// Radii of curvature at a latitude, m (without height).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Radii {
    /// Meridian radius `R_N = a (1 − e²) / (1 − e² sin²L)^{3/2}` (north–south).
    pub meridian_m: f64,
    /// Prime-vertical radius `R_E = a / √(1 − e² sin²L)` (east–west).
    pub prime_vertical_m: f64,
}

impl Radii {
    /// Radii of curvature at geodetic latitude `lat_rad`.
    pub fn at(lat_rad: f64) -> Self {
        let x = 1.0 - E2 * lat_rad.sin().powi(2);
        let prime_vertical_m = A_M / x.sqrt();
        Radii { meridian_m: prime_vertical_m * (1.0 - E2) / x, prime_vertical_m }
    }
}

/// Earth rotation rate `ω_ie^n` resolved in NED at latitude `lat_rad`, rad/s.
pub fn earth_rate_n(lat_rad: f64) -> Vector3<f64> {
    Vector3::new(OMEGA_IE_RAD_S * lat_rad.cos(), 0.0, -OMEGA_IE_RAD_S * lat_rad.sin())
}

/// Transport rate `ω_en^n` (rotation of NED relative to the Earth caused by
/// moving over the curved surface), rad/s, for NED velocity `v_n` (m/s).
pub fn transport_rate_n(lat_rad: f64, alt_m: f64, v_n: &Vector3<f64>) -> Vector3<f64> {
    let r = Radii::at(lat_rad);
    let re_h = r.prime_vertical_m + alt_m;
    let rn_h = r.meridian_m + alt_m;
    Vector3::new(v_n.y / re_h, -v_n.x / rn_h, -v_n.y * lat_rad.tan() / re_h)
}

/// Earth-centred Earth-fixed position, m, of a geodetic point.
pub fn ecef_from_lla(lat_rad: f64, lon_rad: f64, alt_m: f64) -> Vector3<f64> {
    let re = Radii::at(lat_rad).prime_vertical_m;
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    Vector3::new((re + alt_m) * cl * co, (re + alt_m) * cl * so, (re * (1.0 - E2) + alt_m) * sl)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    // Validation against published WGS-84 values (TR8350.2 tables 3.1-3.4).
    #[test]
    fn val_wgs84_derived_constants() {
        assert_relative_eq!(B_M, 6_356_752.314_2, epsilon = 1e-4);
        assert_relative_eq!(E2, 6.694_379_990_14e-3, epsilon = 1e-14);
        // k is derived here from gamma_e and gamma_p, which TR8350.2 rounds to
        // 11 significant digits (5e-11 m/s²): k then agrees to about 1e-11.
        assert_relative_eq!(SOMIGLIANA_K, 0.001_931_852_652_41, epsilon = 1e-11);
        assert_relative_eq!(M_RATIO, 0.003_449_786_506_84, epsilon = 1e-13);
    }

    #[test]
    fn val_normal_gravity_on_the_ellipsoid() {
        for model in [GravityModel::Wgs84, GravityModel::LinearHeight] {
            assert_relative_eq!(model.gravity_mps2(0.0, 0.0), GAMMA_EQUATOR_MPS2, epsilon = 1e-12);
            let pole = std::f64::consts::FRAC_PI_2;
            assert_relative_eq!(model.gravity_mps2(pole, 0.0), GAMMA_POLE_MPS2, epsilon = 1e-12);
        }
        // Free-air gradient near the surface, about -3.086e-6 s^-2 at 45 deg.
        let lat = 45f64.to_radians();
        let g0 = GravityModel::Wgs84.gravity_mps2(lat, 0.0);
        let g1 = GravityModel::Wgs84.gravity_mps2(lat, 1.0);
        assert_relative_eq!(g1 - g0, -3.086e-6, epsilon = 2e-9);
    }

    #[test]
    fn val_radii_at_equator_and_pole() {
        let eq = Radii::at(0.0);
        assert_relative_eq!(eq.prime_vertical_m, A_M, epsilon = 1e-9);
        assert_relative_eq!(eq.meridian_m, A_M * (1.0 - E2), epsilon = 1e-9);
        let pole = Radii::at(std::f64::consts::FRAC_PI_2);
        // At the pole both equal a^2 / b.
        assert_relative_eq!(pole.prime_vertical_m, A_M * A_M / B_M, epsilon = 1e-6);
        assert_relative_eq!(pole.meridian_m, A_M * A_M / B_M, epsilon = 1e-6);
    }

    #[test]
    fn val_ecef_of_known_points() {
        let p = ecef_from_lla(0.0, 0.0, 0.0);
        assert_relative_eq!(p, Vector3::new(A_M, 0.0, 0.0), epsilon = 1e-9);
        let q = ecef_from_lla(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        assert_relative_eq!(q.z, B_M, epsilon = 1e-6);
    }
}
