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
