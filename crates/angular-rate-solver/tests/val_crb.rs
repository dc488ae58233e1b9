//! SPEC §7 test vectors for the Cramér–Rao bound.

mod common;

use abins_angular_rate::SolverError;
use abins_angular_rate::crb::*;
use common::*;
use nalgebra::Vector3;

fn sqrt_diag(m: &Matrix9, k0: usize) -> [f64; 3] {
    [m[(k0, k0)].sqrt(), m[(k0 + 1, k0 + 1)].sqrt(), m[(k0 + 2, k0 + 2)].sqrt()]
}

#[test]
fn val_crb_cube_triads() {
    let pos = box_corners(0.01, 0.01, 0.01);
    for (deg, expect) in [(100.0, 7.107), (1000.0, 0.7107)] {
        let w = Vector3::new(1.0, 1.0, 1.0).normalize() * f64::to_radians(deg);
        let crb = crb_triads(&pos, 0.01, &w, &[]).unwrap();
        let single = crb_single_axis(&triads(&pos), &[0.01; 24], &w, &[]).unwrap();
        assert!((crb - single).norm() <= 1e-9 * crb.norm());
        for s in sqrt_diag(&crb, 0) {
            // SPEC gives 4 significant figures: half a unit of the last one.
            assert!((s.to_degrees() - expect).abs() <= 5e-4 * expect, "{deg}: {}", s.to_degrees());
        }
        for s in sqrt_diag(&crb, 3) {
            assert!((s - 0.25).abs() < 1e-9);
        }
    }
}

#[test]
fn val_crb_mimu4444() {
    let pos = box_corners(9.45e-3, 9.45e-3, 1e-3);
    let w = Vector3::new(0.0, 0.0, f64::to_radians(1000.0));
    let crb = crb_triads(&pos, 0.01, &w, &[]).unwrap();
    let got = sqrt_diag(&crb, 0).map(f64::to_degrees);
    for (g, e) in got.iter().zip([5.836, 5.836, 0.434]) {
        assert!((g - e).abs() <= 5e-4 * e + 5e-4, "{got:?}");
    }
}

#[test]
fn crb_singular_at_rest_without_gyros_and_finite_with() {
    let pos = box_corners(0.01, 0.01, 0.01);
    let zero = Vector3::zeros();
    assert_eq!(crb_triads(&pos, 0.01, &zero, &[]), Err(SolverError::Singular { what: "Fisher information" }));
    let crb = crb_triads(&pos, 0.01, &zero, &[0.001]).unwrap();
    assert!((crb[(0, 0)].sqrt() - 0.001).abs() < 1e-12);
}

/// `LeastSquares::residual_scale` measures the readings' scatter about the
/// best rigid-body field: white noise of 3σ on exact rigid-body readings
/// gives a mean square of 9 (χ² per degree of freedom), and moving one
/// element's readings off the rigid-body field raises it further.
#[test]
fn val_residual_scale_is_the_noise_about_the_rigid_body_field() {
    use abins_angular_rate::LeastSquares;
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, Normal};
    let g = triads(&box_corners(0.02, 0.02, 0.001));
    let sigma = 0.01;
    let lsq = LeastSquares::builder(&g).reading_sigma(sigma).build().unwrap();
    let noise = Normal::new(0.0, 3.0 * sigma).unwrap();
    let mut rng = StdRng::seed_from_u64(5);
    let m = Tumble { a: 20.0, b: -15.0, c: 30.0 };
    let n = 4000;
    let (mut mean_sq, mut mean_sq_bent) = (0.0, 0.0);
    for k in 0..n {
        let x = m.truth(k as f64 * 1e-3);
        let mut a = readings(&g, &x.f, &x.w, &x.eps);
        for v in a.iter_mut() {
            *v += noise.sample(&mut rng);
        }
        mean_sq += lsq.residual_scale(&a).unwrap().unwrap().powi(2) / n as f64;
        a[4] += 0.2;
        mean_sq_bent += lsq.residual_scale(&a).unwrap().unwrap().powi(2) / n as f64;
    }
    // χ²(12)/12 averaged over 4000 samples: standard error 0.41/√4000 × 9.
    assert!((mean_sq - 9.0).abs() < 0.3, "mean square {mean_sq}");
    assert!(mean_sq_bent > 20.0, "a 0.2 m/s² non-rigid reading gives {mean_sq_bent}");
    // No redundancy with 12 elements.
    let c = box_corners(0.02, 0.02, 0.02);
    let g12 = triads(&[c[0], c[3], c[5], c[6]]);
    let lsq12 = LeastSquares::builder(&g12).build().unwrap();
    let x = m.truth(0.1);
    assert_eq!(lsq12.residual_scale(&readings(&g12, &x.f, &x.w, &x.eps)).unwrap(), None);
}
