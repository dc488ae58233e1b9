//! The exact measurement equation (SPEC §2, paper eq. 1) and its linear form.

use crate::error::SensorError;
use crate::geometry::{ArrayGeometry, SensingElement};
use nalgebra::Vector3;

/// Rigid-body kinematics of the array at one instant, body (array) axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArrayKinematics {
    /// Specific force at the array origin `O` (the paper's `w_O`), m/s².
    pub f_o_b: Vector3<f64>,
    /// Inertial angular rate `ω_ib^b`, rad/s.
    pub omega_ib_b: Vector3<f64>,
    /// Angular acceleration `ε^b = d ω_ib^b / dt`, rad/s².
    pub epsilon_b: Vector3<f64>,
}

impl ArrayKinematics {
    /// `Err` if any component is NaN or infinite.
    pub fn check_finite(&self) -> Result<(), SensorError> {
        for (name, v) in [
            ("f_o_b (m/s²)", &self.f_o_b),
            ("omega_ib_b (rad/s)", &self.omega_ib_b),
            ("epsilon_b (rad/s²)", &self.epsilon_b),
        ] {
            if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
                return Err(SensorError::InvalidParameter { name, value: *bad, reason: "kinematics must be finite" });
            }
        }
        Ok(())
    }

    /// Specific force at the point `r_m` of the rigid body:
    /// `f(r) = w_O + ε × r + ω × (ω × r)` (SPEC §2).
    pub fn specific_force_at(&self, r_m: &Vector3<f64>) -> Vector3<f64> {
        self.f_o_b + self.epsilon_b.cross(r_m) + self.omega_ib_b.cross(&self.omega_ib_b.cross(r_m))
    }
}

/// Ideal reading of one element, `A = <f(r), e>` (SPEC §2, eq. 1 without ΔA).
pub fn ideal_reading(element: &SensingElement, k: &ArrayKinematics) -> f64 {
    k.specific_force_at(&element.position_m).dot(&element.axis)
}

/// Ideal (error-free) readings `A_i = <f_i, e_i>` with
/// `f_i = w_O + ε × r_i + ω × (ω × r_i)` (SPEC §2), written into `out`
/// (one per element, in geometry order).
///
/// Errors: `ReadingCount` if `out.len() != geometry.len()`, `InvalidParameter`
/// if the kinematics are not finite.
pub fn ideal_readings(geometry: &ArrayGeometry, k: &ArrayKinematics, out: &mut [f64]) -> Result<(), SensorError> {
    if out.len() != geometry.len() {
        return Err(SensorError::ReadingCount { what: "reading buffer", expected: geometry.len(), got: out.len() });
    }
    k.check_finite()?;
    for (a, el) in out.iter_mut().zip(geometry.elements()) {
        *a = ideal_reading(el, k);
    }
    Ok(())
}

/// Order of the 12 unknowns of the linear form (SPEC §2):
/// `w_O` (x, y, z), `ε` (x, y, z), then `W = ω ωᵀ` as
/// `W_xx, W_yy, W_zz, W_xy, W_xz, W_yz`.
pub const UNKNOWN_NAMES: [&str; 12] =
    ["w_Ox", "w_Oy", "w_Oz", "eps_x", "eps_y", "eps_z", "W_xx", "W_yy", "W_zz", "W_xy", "W_xz", "W_yz"];

/// Row of the linear measurement form of SPEC §2 for one element:
/// `A_i = e_iᵀ w_O + (r_i × e_i)ᵀ ε + e_iᵀ (W − tr(W)·I) r_i`, with the
/// unknowns ordered as in [`UNKNOWN_NAMES`]. Units: the `w_O` entries are
/// dimensionless, the ε and `W` entries are metres.
pub fn design_row(element: &SensingElement) -> [f64; 12] {
    let e = &element.axis;
    let r = &element.position_m;
    let c = r.cross(e);
    let er = e.dot(r);
    [
        e.x,
        e.y,
        e.z,
        c.x,
        c.y,
        c.z,
        e.x * r.x - er,
        e.y * r.y - er,
        e.z * r.z - er,
        e.x * r.y + e.y * r.x,
        e.x * r.z + e.z * r.x,
        e.y * r.z + e.z * r.y,
    ]
}

/// The 12 unknowns of [`design_row`] for given kinematics.
pub fn unknowns_of(k: &ArrayKinematics) -> [f64; 12] {
    let w = &k.omega_ib_b;
    let (f, eps) = (&k.f_o_b, &k.epsilon_b);
    [f.x, f.y, f.z, eps.x, eps.y, eps.z, w.x * w.x, w.y * w.y, w.z * w.z, w.x * w.y, w.x * w.z, w.y * w.z]
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn val_pure_rotation_about_z_six_radial() {
        // Hand computation: ω = (0, 0, w) on the paper's array. For the x and
        // y sensors ω × (ω × ρ e) = −w²ρ e, so A = −ρ w²; the z sensors see
        // no centripetal term.
        let rho = 0.05;
        let w = 7.0;
        let g = ArrayGeometry::six_radial(rho).unwrap();
        let k = ArrayKinematics { omega_ib_b: Vector3::new(0.0, 0.0, w), ..Default::default() };
        let mut a = [0.0; 6];
        ideal_readings(&g, &k, &mut a).unwrap();
        let expect = [-rho * w * w, -rho * w * w, 0.0, -rho * w * w, -rho * w * w, 0.0];
        for (x, y) in a.iter().zip(expect) {
            assert_relative_eq!(*x, y, epsilon = 1e-14);
        }
    }

    #[test]
    fn val_static_gravity_and_epsilon_hand_cases() {
        // At rest, FRD body level: specific force (0, 0, −g).
        let g = ArrayGeometry::six_radial(0.1).unwrap();
        let k = ArrayKinematics {
            f_o_b: Vector3::new(0.0, 0.0, -9.81),
            epsilon_b: Vector3::new(100.0, -50.0, 30.0),
            ..Default::default()
        };
        let mut a = [0.0; 6];
        ideal_readings(&g, &k, &mut a).unwrap();
        // ε does not enter the radial array (r ∥ e, SPEC §3).
        assert_eq!(a, [0.0, 0.0, -9.81, 0.0, 0.0, 9.81]);

        // One off-axis element: r = (0, 0.1, 0), e = x, ε = (0, 0, 10):
        // ε × r = (−1, 0, 0) → A = −1.
        let el = SensingElement { position_m: Vector3::new(0.0, 0.1, 0.0), axis: Vector3::x() };
        let k = ArrayKinematics { epsilon_b: Vector3::new(0.0, 0.0, 10.0), ..Default::default() };
        assert_relative_eq!(ideal_reading(&el, &k), -1.0, epsilon = 1e-15);
        // Same element, ω = (1, 1, 0) rad/s: <ω,r><ω,e> − |ω|²<r,e> = 0.1·1 − 0 = 0.1.
        let k = ArrayKinematics { omega_ib_b: Vector3::new(1.0, 1.0, 0.0), ..Default::default() };
        assert_relative_eq!(ideal_reading(&el, &k), 0.1, epsilon = 1e-15);
    }

    #[test]
    fn val_linear_form_matches_measurement_equation() {
        // SPEC §2's two forms, written independently, agree.
        let g = ArrayGeometry::mimu4444().unwrap();
        let k = ArrayKinematics {
            f_o_b: Vector3::new(1.0, -2.0, -9.0),
            omega_ib_b: Vector3::new(3.0, -20.0, 11.0),
            epsilon_b: Vector3::new(-300.0, 120.0, 45.0),
        };
        let u = unknowns_of(&k);
        let mut a = vec![0.0; g.len()];
        ideal_readings(&g, &k, &mut a).unwrap();
        for (el, ai) in g.elements().iter().zip(&a) {
            let lin: f64 = design_row(el).iter().zip(&u).map(|(x, y)| x * y).sum();
            assert_relative_eq!(lin, *ai, epsilon = 1e-12, max_relative = 1e-12);
        }
    }

    fn vec3(scale: f64) -> impl proptest::strategy::Strategy<Value = Vector3<f64>> {
        use proptest::prelude::*;
        (-scale..scale, -scale..scale, -scale..scale).prop_map(|(x, y, z)| Vector3::new(x, y, z))
    }

    proptest::proptest! {
        /// SPEC §2's linear form and eq. 1 agree for any element and motion;
        /// relative tolerance 1e-12 of the largest term (sums of a dozen
        /// products, each rounded to 1 ulp).
        #[test]
        fn val_linear_form_property(
            r in vec3(0.5),
            phi in -3.2..3.2f64,
            theta in 0.0..3.15f64,
            f in vec3(100.0),
            w in vec3(50.0),
            eps in vec3(5000.0),
        ) {
            let el = SensingElement::from_angles(r, phi, theta).unwrap();
            let k = ArrayKinematics { f_o_b: f, omega_ib_b: w, epsilon_b: eps };
            let lin: f64 = design_row(&el).iter().zip(&unknowns_of(&k)).map(|(x, y)| x * y).sum();
            let scale = f.norm() + r.norm() * (eps.norm() + w.norm_squared());
            proptest::prop_assert!((lin - ideal_reading(&el, &k)).abs() <= 1e-12 * scale.max(1.0));
        }
    }

    #[test]
    fn bad_input_is_err() {
        let g = ArrayGeometry::six_radial(0.1).unwrap();
        let mut a = [0.0; 5];
        assert_eq!(
            ideal_readings(&g, &ArrayKinematics::default(), &mut a),
            Err(SensorError::ReadingCount { what: "reading buffer", expected: 6, got: 5 })
        );
        let mut a = [0.0; 6];
        let k = ArrayKinematics { omega_ib_b: Vector3::new(f64::NAN, 0.0, 0.0), ..Default::default() };
        assert!(matches!(ideal_readings(&g, &k, &mut a), Err(SensorError::InvalidParameter { .. })));
    }
}
