//! The exact measurement equation (SPEC §2, paper eq. 1).

use crate::geometry::ArrayGeometry;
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

/// Ideal (error-free) readings `A_i = <f_i, e_i>` with
/// `f_i = w_O + ε × r_i + ω × (ω × r_i)` (SPEC §2), written into `out`
/// (one per element, in geometry order). `out.len()` must equal `geometry.len()`.
pub fn ideal_readings(geometry: &ArrayGeometry, k: &ArrayKinematics, out: &mut [f64]) {
    assert_eq!(out.len(), geometry.len(), "reading buffer length");
    for (a, el) in out.iter_mut().zip(geometry.elements()) {
        let r = &el.position_m;
        let f_i = k.f_o_b + k.epsilon_b.cross(r) + k.omega_ib_b.cross(&k.omega_ib_b.cross(r));
        *a = f_i.dot(&el.axis);
    }
}
