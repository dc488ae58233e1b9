//! Rank and conditioning of the linear measurement form (SPEC §2).
//!
//! A geometry "observes" `(w_O, ε, W = ω ωᵀ)` when the `n × 12` design
//! matrix of [`design_row`] has rank 12. To make the condition number
//! dimensionless and independent of the array size, the ε and `W` columns
//! (metres) are multiplied by `1 / L`, with `L` the largest element radius
//! (1 m if every element sits at `O`): the unknowns become `L ε` and `L W`,
//! both in m/s² like `w_O`.

use crate::error::SensorError;
use crate::geometry::ArrayGeometry;
use crate::measurement::design_row;
use nalgebra::DMatrix;

/// Rank and conditioning of one set of unknowns.
#[derive(Debug, Clone, PartialEq)]
pub struct RankReport {
    /// Number of unknowns (columns).
    pub unknowns: usize,
    /// Numerical rank: singular values above
    /// `max(n, unknowns) · ε_machine · σ_max`.
    pub rank: usize,
    /// `σ_max / σ_min` of the scaled matrix; infinite when `rank < unknowns`.
    pub condition_number: f64,
    /// Singular values of the scaled matrix, descending (`min(n, unknowns)` of them).
    pub singular_values: Vec<f64>,
}

impl RankReport {
    /// True when every unknown is observed.
    pub fn is_full_rank(&self) -> bool {
        self.rank == self.unknowns
    }
}

/// Observability of a geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Observability {
    /// The 12-unknown problem `(w_O, ε, W)` of SPEC §2.
    pub full: RankReport,
    /// The 6-unknown problem `(w_O, ε)` with `W` known (supplied by the
    /// solver, e.g. from integrated ε): the question for six-sensor arrays.
    pub f_and_epsilon: RankReport,
    /// The length scale `L` used to scale the ε and `W` columns, m.
    pub length_scale_m: f64,
}

impl Observability {
    /// True when all 12 unknowns are observed (rank 12).
    pub fn observes_all(&self) -> bool {
        self.full.is_full_rank()
    }
}

/// Rank and condition number of the linear form of SPEC §2 for `geometry`,
/// for all 12 unknowns and for `(w_O, ε)` alone.
///
/// Errors: `Numerical` if the SVD does not converge (not expected for finite
/// input; treat the geometry as unusable).
pub fn observability(geometry: &ArrayGeometry) -> Result<Observability, SensorError> {
    let n = geometry.len();
    let r_max = geometry.max_radius_m();
    let length_scale_m = if r_max > 0.0 { r_max } else { 1.0 };
    let m = DMatrix::from_fn(n, 12, |i, j| {
        let row = design_row(&geometry.elements()[i]);
        if j < 3 { row[j] } else { row[j] / length_scale_m }
    });
    let full = rank_report(m.clone())?;
    let f_and_epsilon = rank_report(m.columns(0, 6).into_owned())?;
    Ok(Observability { full, f_and_epsilon, length_scale_m })
}

fn rank_report(m: DMatrix<f64>) -> Result<RankReport, SensorError> {
    let (rows, unknowns) = m.shape();
    // Singular values from the eigenvalues of the Gram matrix (nalgebra's
    // SVD is inaccurate when they cluster, as for symmetric arrays); they
    // resolve a condition number to about 1e8, far past the solvers' 1e6.
    let eig = (m.transpose() * &m)
        .try_symmetric_eigen(f64::EPSILON, 10_000)
        .ok_or(SensorError::Numerical { what: "eigenvalues of the design's Gram matrix did not converge" })?;
    let mut singular_values: Vec<f64> = eig.eigenvalues.iter().map(|l| l.max(0.0).sqrt()).collect();
    singular_values.sort_by(|a, b| b.total_cmp(a));
    let s_max = singular_values.first().copied().unwrap_or(0.0);
    // √ε relative: what the Gram matrix resolves.
    let tol = rows.max(unknowns) as f64 * f64::EPSILON.sqrt() * s_max;
    let rank = singular_values.iter().filter(|s| **s > tol).count();
    let condition_number = if rank == unknowns { s_max / singular_values[unknowns - 1] } else { f64::INFINITY };
    Ok(RankReport { unknowns, rank, condition_number, singular_values })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{FACE_DIAGONALS, SensingElement};
    use nalgebra::Vector3;

    #[test]
    fn val_six_radial_rank_six_w_diagonal_only() {
        // SPEC §3: r_i ∥ e_i, so ε drops out and only ω_k² (the diagonal of
        // W) enters: rank 6 = 3 (w_O) + 3 (W_xx, W_yy, W_zz) < 12.
        let g = ArrayGeometry::six_radial(0.1).unwrap();
        let o = observability(&g).unwrap();
        assert_eq!(o.full.rank, 6);
        assert!(!o.observes_all());
        assert!(o.full.condition_number.is_infinite());
        for el in g.elements() {
            let row = design_row(el);
            // ε columns and off-diagonal W columns are exactly zero.
            for j in [3, 4, 5, 9, 10, 11] {
                assert_eq!(row[j], 0.0);
            }
        }
        assert_eq!(o.f_and_epsilon.rank, 3);
    }

    #[test]
    fn val_triad_arrays_rank_twelve() {
        for (name, g) in [
            ("tetrahedron", ArrayGeometry::tetrahedron_triads(0.05).unwrap()),
            ("cube", ArrayGeometry::cube_corner_triads(0.01).unwrap()),
            ("mimu4444", ArrayGeometry::mimu4444().unwrap()),
        ] {
            let o = observability(&g).unwrap();
            assert_eq!(o.full.rank, 12, "{name}");
            assert!(o.observes_all());
            assert!(o.full.condition_number.is_finite(), "{name}");
            assert_eq!(o.f_and_epsilon.rank, 6, "{name}");
        }
        // The nearly planar MIMU4444 (±1 mm in z against ±9.45 mm in x, y)
        // is much worse conditioned than the cube: the z extent is what
        // separates W_xz, W_yz from ε_x, ε_y.
        let cube = observability(&ArrayGeometry::cube_corner_triads(0.01).unwrap()).unwrap();
        let mimu = observability(&ArrayGeometry::mimu4444().unwrap()).unwrap();
        assert!(mimu.full.condition_number > 5.0 * cube.full.condition_number);
    }

    #[test]
    fn val_four_coplanar_triads_rank_deficient() {
        // Triads in the plane z = 0 cannot separate W_xz, W_yz from ε_x, ε_y.
        let imus = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
            .iter()
            .map(|(x, y)| crate::geometry::ImuTriad::aligned(0.01 * Vector3::new(*x, *y, 0.0)))
            .collect();
        let o = observability(&ArrayGeometry::try_from_triads(imus).unwrap()).unwrap();
        assert!(o.full.rank < 12);
    }

    /// Condition number of the `(w_O, ε)` system for one choice of face
    /// diagonals (`signs[k]` picks the diagonal on face `k`).
    fn face_condition(signs: [f64; 6]) -> f64 {
        let normals = [Vector3::x(), Vector3::y(), Vector3::z(), -Vector3::x(), -Vector3::y(), -Vector3::z()];
        let elements = normals
            .iter()
            .zip(signs)
            .map(|(n, s)| {
                // The two in-face unit vectors, cyclically after the normal's axis.
                let k = n.iamax();
                let a = Vector3::ith((k + 1) % 3, 1.0);
                let b = Vector3::ith((k + 2) % 3, 1.0);
                SensingElement::try_new(0.02 * n, a + s * b).unwrap()
            })
            .collect();
        observability(&ArrayGeometry::try_new(elements).unwrap()).unwrap().f_and_epsilon.condition_number
    }

    #[test]
    fn val_face_diagonal_observes_epsilon_and_is_best_conditioned() {
        let g = ArrayGeometry::six_face_diagonal(0.02).unwrap();
        let o = observability(&g).unwrap();
        assert_eq!(o.f_and_epsilon.rank, 6);
        // The scaled 6 × 6 matrix has orthogonal columns of equal norm:
        // condition number 1, the best any geometry can have.
        assert!((o.f_and_epsilon.condition_number - 1.0).abs() < 1e-9, "{}", o.f_and_epsilon.condition_number);
        // Six sensors cannot observe all 12 unknowns.
        assert_eq!(o.full.rank, 6);
        // Enumerate all 2⁶ diagonal choices: none is better conditioned, and
        // every choice that uses the same diagonal on opposite faces is singular.
        let mut best = f64::INFINITY;
        for mask in 0..64u32 {
            let signs: [f64; 6] = std::array::from_fn(|k| if mask >> k & 1 == 1 { -1.0 } else { 1.0 });
            let c = face_condition(signs);
            best = best.min(c);
            if (0..3).all(|k| signs[k] == signs[k + 3]) {
                assert!(c.is_infinite(), "same diagonals {signs:?} gave {c}");
            }
        }
        assert!(o.f_and_epsilon.condition_number <= best * (1.0 + 1e-9), "best {best}");
        // FACE_DIAGONALS really are face diagonals of the listed faces.
        for (n, d) in FACE_DIAGONALS {
            let (n, d) = (Vector3::from(n), Vector3::from(d));
            assert_eq!(n.dot(&d), 0.0);
            assert_eq!(d.abs().sum(), 2.0);
        }
    }
}
