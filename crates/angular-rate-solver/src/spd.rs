//! Small fixed-size symmetric positive-definite solves (Cholesky), written
//! out on plain arrays: the filter does two 9 × 9 inversions per sample, and
//! a profile of the first version showed nalgebra's generic `Cholesky` and
//! its `inverse` taking over half of the filter step. Replacing them (and
//! moving to the 12-dimensional measurement form) took the step from about
//! 0.4 to about 1.2 M samples/s (`benches/solvers.rs`).

// Index loops mirror the textbook recurrences (row i, column j, k).
#![allow(clippy::needless_range_loop)]

use crate::common::positive_gap;

/// Lower Cholesky factor of the symmetric `a` (only its lower triangle is
/// read), or `None` if `a` is not numerically positive definite.
#[inline(always)]
pub(crate) fn cholesky<const N: usize>(a: &[[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let mut l = [[0.0; N]; N];
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        // `!(d > 0)` also catches NaN.
        if !positive_gap(d, 0.0) {
            return None;
        }
        let ljj = d.sqrt();
        l[j][j] = ljj;
        let inv = 1.0 / ljj;
        for i in j + 1..N {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s * inv;
        }
    }
    Some(l)
}

/// Solve `L Lᵀ x = b`.
#[inline(always)]
pub(crate) fn solve<const N: usize>(l: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
    let mut y = *b;
    for i in 0..N {
        let mut s = y[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s -= l[k][i] * y[k];
        }
        y[i] = s / l[i][i];
    }
    y
}

/// `(L Lᵀ)⁻¹`, symmetric.
#[inline(always)]
pub(crate) fn inverse<const N: usize>(l: &[[f64; N]; N]) -> [[f64; N]; N] {
    // M = L⁻¹ (lower triangular), then A⁻¹ = Mᵀ M.
    let mut m = [[0.0; N]; N];
    for j in 0..N {
        m[j][j] = 1.0 / l[j][j];
        for i in j + 1..N {
            let mut s = 0.0;
            for k in j..i {
                s -= l[i][k] * m[k][j];
            }
            m[i][j] = s / l[i][i];
        }
    }
    let mut out = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let mut s = 0.0;
            for k in i..N {
                s += m[k][i] * m[k][j];
            }
            out[i][j] = s;
            out[j][i] = s;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_and_solve_round_trip() {
        let mut a = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] = 1.0 / (1.0 + i as f64 + j as f64) + if i == j { 1.0 } else { 0.0 };
            }
        }
        let l = cholesky(&a).unwrap();
        let inv = inverse(&l);
        for i in 0..4 {
            for j in 0..4 {
                let s: f64 = (0..4).map(|k| a[i][k] * inv[k][j]).sum();
                assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        let x = solve(&l, &[1.0, 2.0, 3.0, 4.0]);
        for i in 0..4 {
            let s: f64 = (0..4).map(|k| a[i][k] * x[k]).sum();
            assert!((s - (i + 1) as f64).abs() < 1e-12);
        }
        assert!(cholesky(&[[1.0, 2.0], [2.0, 1.0]]).is_none());
    }
}
