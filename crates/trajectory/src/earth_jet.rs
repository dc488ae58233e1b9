//! Jet versions of the `abins_navigation::earth` formulas.
//!
//! These repeat the f64 formulas term for term (same constants, same
//! order of operations) so the values agree with the navigation crate to
//! rounding; `val_earth_jets_match_navigation` keeps the two in step.

use abins_navigation::earth::{
    A_M, B_M, E2, FLATTENING, GAMMA_EQUATOR_MPS2, GAMMA_POLE_MPS2, GM_M3PS2, GravityModel, OMEGA_IE_RAD_S,
};

use crate::jet::{JVec3, Jet};

// The navigation crate keeps these two private; the same constant
// expressions give bit-identical values.
const SOMIGLIANA_K: f64 = (B_M * GAMMA_POLE_MPS2 - A_M * GAMMA_EQUATOR_MPS2) / (A_M * GAMMA_EQUATOR_MPS2);
const M_RATIO: f64 = OMEGA_IE_RAD_S * OMEGA_IE_RAD_S * A_M * A_M * B_M / GM_M3PS2;

/// Meridian and prime-vertical radii `(R_N, R_E)` of a latitude jet.
#[inline]
pub(crate) fn radii(lat: Jet) -> (Jet, Jet) {
    let s = lat.sin();
    let x = Jet::constant(1.0) - s * s * E2;
    let prime_vertical = Jet::constant(A_M) / x.sqrt();
    let meridian = prime_vertical * (1.0 - E2) / x;
    (meridian, prime_vertical)
}

/// `ω_ie^n` for a latitude jet.
#[inline]
pub(crate) fn earth_rate_n(lat: Jet) -> JVec3 {
    let (s, c) = lat.sin_cos();
    [c * OMEGA_IE_RAD_S, Jet::constant(0.0), -(s * OMEGA_IE_RAD_S)]
}

/// `ω_en^n` for latitude, height and NED velocity jets, given the radii.
#[inline]
pub(crate) fn transport_rate_n(lat: Jet, alt: Jet, v_n: &JVec3, radii: (Jet, Jet)) -> JVec3 {
    let (rn, re) = radii;
    let re_h = re + alt;
    let rn_h = rn + alt;
    [v_n[1] / re_h, -(v_n[0] / rn_h), -(v_n[1] * lat.tan() / re_h)]
}

/// `g_n` (NED) for latitude and height jets.
#[inline]
pub(crate) fn gravity_n(model: GravityModel, lat: Jet, alt: Jet) -> JVec3 {
    let s = lat.sin();
    let sin2 = s * s;
    let surface = (sin2 * SOMIGLIANA_K + 1.0) * GAMMA_EQUATOR_MPS2 / (Jet::constant(1.0) - sin2 * E2).sqrt();
    let g = match model {
        GravityModel::Wgs84 => {
            let linear = (Jet::constant(1.0 + FLATTENING + M_RATIO) - sin2 * (2.0 * FLATTENING)) * (2.0 / A_M);
            surface * (Jet::constant(1.0) - linear * alt + alt * alt * 3.0 / (A_M * A_M))
        }
        GravityModel::LinearHeight => surface * (Jet::constant(1.0) - alt * 2.0 / A_M),
    };
    [Jet::constant(0.0), Jet::constant(0.0), g]
}

#[cfg(test)]
mod tests {
    use super::*;
    use abins_navigation::earth;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    // One source of truth: the jets' values must be the navigation crate's
    // f64 functions to rounding (a few ulps, far below 1e-15 relative... we
    // allow 1e-15 relative plus a tiny absolute floor for zero components).
    #[test]
    fn val_earth_jets_match_navigation() {
        let tol = 1e-15;
        for lat_deg in [-89.0, -60.0, -12.5, 0.0, 1e-3, 33.3, 58.0, 75.0, 89.5] {
            let lat = f64::to_radians(lat_deg);
            for alt in [-400.0, 0.0, 150.0, 12_000.0] {
                let lj = Jet::constant(lat);
                let hj = Jet::constant(alt);
                let (rn, re) = radii(lj);
                let r = earth::Radii::at(lat);
                assert_relative_eq!(rn.value(), r.meridian_m, max_relative = tol);
                assert_relative_eq!(re.value(), r.prime_vertical_m, max_relative = tol);

                let w = earth_rate_n(lj);
                let we = earth::earth_rate_n(lat);
                for i in 0..3 {
                    assert_relative_eq!(w[i].value(), we[i], max_relative = tol, epsilon = 1e-30);
                }

                let v = Vector3::new(12.0, -7.5, 0.8);
                let vj = [Jet::constant(v.x), Jet::constant(v.y), Jet::constant(v.z)];
                let t = transport_rate_n(lj, hj, &vj, (rn, re));
                let te = earth::transport_rate_n(lat, alt, &v);
                for i in 0..3 {
                    assert_relative_eq!(t[i].value(), te[i], max_relative = tol, epsilon = 1e-30);
                }

                for model in [GravityModel::Wgs84, GravityModel::LinearHeight] {
                    let g = gravity_n(model, lj, hj);
                    let ge = model.gravity_n(lat, alt);
                    assert_relative_eq!(g[2].value(), ge.z, max_relative = tol);
                    assert_eq!(g[0].value(), 0.0);
                    assert_eq!(g[1].value(), 0.0);
                }
            }
        }
    }

    // The derivatives of the jets against closed forms: dR_E/dL =
    // R_E e² sinL cosL / (1 − e² sin²L) and the free-air gradient.
    #[test]
    fn val_earth_jet_derivatives() {
        let lat = 0.9f64;
        let (_, re) = radii(Jet::variable(lat));
        let x = 1.0 - E2 * lat.sin().powi(2);
        let expected = re.value() * E2 * lat.sin() * lat.cos() / x;
        assert_relative_eq!(re.deriv(1), expected, max_relative = 1e-13);
        let g = gravity_n(GravityModel::LinearHeight, Jet::constant(lat), Jet::variable(0.0));
        let g0 = GravityModel::LinearHeight.gravity_mps2(lat, 0.0);
        assert_relative_eq!(g[2].deriv(1), -2.0 * g0 / A_M, max_relative = 1e-13);
    }
}
