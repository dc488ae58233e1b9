//! Rotation vectors and quaternions: the exact exponential map, with a
//! series where the angle is small (the common case at high sample rates).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

// The series multiply by reciprocal constants (folded at compile time):
// a division by 48.0 is a real division, ten times slower than a multiply.

/// Below this angle (rad) the exponential map uses its Taylor series; the
/// first omitted terms are `x⁶/46080` and `x⁶/645120`, below 2.2e-17 here,
/// so the series is exact in double precision and avoids `sin_cos`.
const SERIES_ANGLE_RAD: f64 = 1e-2;

/// Unit quaternion of the rotation by the rotation vector `phi` (rad): the
/// rotation by `|phi|` about `phi / |phi|`. Exact for any angle.
#[inline]
pub fn quat_from_rotation_vector(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    let x2 = phi.norm_squared();
    let (w, k) = if x2 < SERIES_ANGLE_RAD * SERIES_ANGLE_RAD {
        // cos(x/2) and sin(x/2)/x to the x⁴ term.
        let x4 = x2 * x2;
        (1.0 - x2 * (1.0 / 8.0) + x4 * (1.0 / 384.0), 0.5 - x2 * (1.0 / 48.0) + x4 * (1.0 / 3840.0))
    } else {
        let x = x2.sqrt();
        let (s, c) = (0.5 * x).sin_cos();
        (c, s / x)
    };
    UnitQuaternion::new_unchecked(Quaternion::new(w, k * phi.x, k * phi.y, k * phi.z))
}

/// `K(θ) v = ∫₀¹ exp(u [θ×]) v du = v + a θ × v + b θ × (θ × v)` with
/// `a = (1 − cos|θ|)/|θ|²`, `b = (|θ| − sin|θ|)/|θ|³`: the mean of `v` seen
/// from a frame turning uniformly through `θ`. It turns a velocity
/// increment measured in a uniformly rotating frame into the start frame
/// exactly (to all orders in `|θ|`, where the usual `Δv + ½ Δθ × Δv` stops
/// at the first; the difference matters at spin rates where `|θ|` per
/// sample reaches tenths of a radian).
#[inline]
pub fn rotation_mean(theta: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let x2 = theta.norm_squared();
    let (a, b) = if x2 < SERIES_ANGLE_RAD * SERIES_ANGLE_RAD {
        // Omitted terms x⁶/40320 and x⁶/362880: below 3e-17 here.
        let x4 = x2 * x2;
        (0.5 - x2 * (1.0 / 24.0) + x4 * (1.0 / 720.0), 1.0 / 6.0 - x2 * (1.0 / 120.0) + x4 * (1.0 / 5040.0))
    } else {
        let x = x2.sqrt();
        let (s, c) = x.sin_cos();
        ((1.0 - c) / x2, (x - s) / (x2 * x))
    };
    let tv = theta.cross(v);
    v + tv * a + theta.cross(&tv) * b
}

/// Rotation vector of a unit quaternion (the inverse of
/// [`quat_from_rotation_vector`]), angle in `[0, π]`.
pub fn rotation_vector_from_quat(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    // Choose the hemisphere with w >= 0 so the angle is at most π.
    let (w, v) = if q.w < 0.0 { (-q.w, -q.imag()) } else { (q.w, q.imag()) };
    let s = v.norm();
    if s < 1e-8 {
        // 2 atan2(s, w) / s -> 2/w (1 - s²/(3w²)) for small s.
        v * (2.0 / w) * (1.0 - s * s / (3.0 * w * w))
    } else {
        v * (2.0 * s.atan2(w) / s)
    }
}

/// Renormalise a quaternion that is unit to first order, by one Newton step
/// of `|q| = 1` (no square root): `q (3 − |q|²) / 2`. Applied after every
/// update, it keeps `|q| − 1` at the rounding level indefinitely.
#[inline]
pub fn renormalize(q: Quaternion<f64>) -> UnitQuaternion<f64> {
    let n2 = q.norm_squared();
    UnitQuaternion::new_unchecked(q * (0.5 * (3.0 - n2)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn val_exponential_matches_axis_angle_on_both_sides_of_the_series_switch() {
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        for angle in [0.0, 1e-12, 1e-6, 0.9e-2, 1.1e-2, 0.3, 2.0, 3.1] {
            let q = quat_from_rotation_vector(&(axis * angle));
            let reference = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
            assert_relative_eq!(q.coords, reference.coords, epsilon = 2e-16);
            assert_relative_eq!(q.norm(), 1.0, epsilon = 2e-16);
            assert_relative_eq!(rotation_vector_from_quat(&q), axis * angle, epsilon = 1e-15);
        }
    }

    #[test]
    fn val_rotation_mean_is_the_average_of_the_rotated_vector() {
        // Against a 2000-panel Simpson rule of exp(u θ×) v (error ~1e-15).
        let v = Vector3::new(0.3, -9.8, 1.2);
        for theta in [Vector3::new(1e-4, 2e-4, -1e-4), Vector3::new(0.2, -0.1, 0.3), Vector3::new(1.5, 2.0, -0.5)] {
            let n = 2000;
            let f = |u: f64| quat_from_rotation_vector(&(theta * u)).transform_vector(&v);
            let mut sum = f(0.0) + f(1.0);
            for i in 1..n {
                sum += f(i as f64 / n as f64) * if i % 2 == 1 { 4.0 } else { 2.0 };
            }
            assert_relative_eq!(rotation_mean(&theta, &v), sum / (3.0 * n as f64), epsilon = 1e-13);
        }
    }

    #[test]
    fn val_renormalize_restores_unit_norm() {
        let q = Quaternion::new(0.6, 0.8, 0.0, 0.0) * (1.0 + 1e-9);
        assert_relative_eq!(renormalize(q).norm(), 1.0, epsilon = 1e-16);
    }
}
