//! SPEC §8: sign resolution on analytic spinning and tumbling motions with
//! white reading noise, after initialisation from a prior (truth at t = 0).

mod common;

use abins_angular_rate::{ClosedFormSixRadial, LeastSquares, RateSolver, Recursive};
use abins_sensor_model::ArrayGeometry;
use common::*;
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

const DT: f64 = 1e-3;
const N: usize = 10_000;
const SIGMA: f64 = 1e-3;
/// A component's sign is only scored where |ω_k| exceeds this: the
/// per-component limit of effective use of the six-radial array
/// (SPEC §4, eq. 6 with Δ = 3σ, ρ = 0.1 m: sqrt(9e-3/0.1) = 0.3 rad/s).
/// Below it the magnitude itself is not resolved, so neither is a sign.
const COMPONENT_LIMIT: f64 = 0.3;

struct Score {
    scored: usize,
    components_ok: usize,
    global_ok: usize,
    flagged: usize,
}

fn run(solver: &mut dyn RateSolver, g: &ArrayGeometry, truth: impl Fn(f64) -> Truth, seed: u64) -> Score {
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, SIGMA).unwrap();
    solver.set_rate_prior(truth(0.0).w);
    let mut sc = Score { scored: 0, components_ok: 0, global_ok: 0, flagged: 0 };
    for k in 0..N {
        let t = k as f64 * DT;
        let tr = truth(t);
        let mut a = readings(g, &tr.f, &tr.w, &tr.eps);
        for x in &mut a {
            *x += noise.sample(&mut rng);
        }
        let sol = solver.step(&a, DT).unwrap();
        let w = sol.omega_ib_b;
        sc.scored += 1;
        let comp_ok = (0..3).all(|i| tr.w[i].abs() < COMPONENT_LIMIT || w[i].signum() == tr.w[i].signum());
        sc.components_ok += comp_ok as usize;
        sc.global_ok += ((w - tr.w).norm() < (w + tr.w).norm()) as usize;
        sc.flagged += sol.quality.flags.sign_ambiguous as usize;
    }
    sc
}

fn report(name: &str, s: &Score) -> f64 {
    let pc = 100.0 * s.components_ok as f64 / s.scored as f64;
    let pg = 100.0 * s.global_ok as f64 / s.scored as f64;
    println!(
        "{name}: components {pc:.3} %, global {pg:.3} % of {} samples ({} flagged ambiguous)",
        s.scored, s.flagged
    );
    pc
}

fn projectile() -> Projectile {
    // 5 rev/s spin; 3 rad/s precession at 0.5 rad coning: ω_y, ω_z swing
    // through zero at the spin rate with amplitude 2.6 rad/s.
    Projectile { spin: 10.0 * std::f64::consts::PI, precession: 3.0, theta0: 0.5 }
}

fn tumble() -> Tumble {
    Tumble { a: 8.0, b: 5.0, c: 3.0 }
}

#[test]
fn val_sign_closed_form_six_radial() {
    let g = six_radial(0.1);
    let mut s = ClosedFormSixRadial::builder(&g).reading_sigma(SIGMA).build().unwrap();
    let p = projectile();
    let pc = report("closed form, projectile", &run(&mut s, &g, |t| p.truth(t), 1));
    assert!(pc >= 99.9);
    let tb = tumble();
    let pc = report("closed form, tumble", &run(&mut s, &g, |t| tb.truth(t), 2));
    assert!(pc >= 99.9);
}

#[test]
fn val_sign_closed_form_continuity_alone_loses_the_tumble() {
    // Continuity alone, without the specific-force cue: the projectile's
    // steady spin keeps every sign, but on the tumble a component whose
    // track goes wrong near zero is never brought back (70.7 % of the
    // samples right here, against 99.9 % or more with the cue above): why
    // the cue is on by default.
    let g = six_radial(0.1);
    let mut s = ClosedFormSixRadial::builder(&g).reading_sigma(SIGMA).specific_force_cue(false).build().unwrap();
    let p = projectile();
    let pc = report("closed form (no cue), projectile", &run(&mut s, &g, |t| p.truth(t), 1));
    assert!(pc >= 99.9, "{pc}");
    let tb = tumble();
    let pc = report("closed form (no cue), tumble", &run(&mut s, &g, |t| tb.truth(t), 2));
    assert!(pc < 90.0, "continuity alone kept {pc} % of the tumble's component signs");
}

#[test]
fn val_sign_least_squares_and_recursive_triads() {
    let g = triads(&box_corners(0.03, 0.03, 0.03));
    let p = projectile();
    let tb = tumble();
    let mut l = LeastSquares::builder(&g).reading_sigma(SIGMA).build().unwrap();
    let pc = report("least squares, projectile", &run(&mut l, &g, |t| p.truth(t), 3));
    assert!(pc >= 99.9);
    let pc = report("least squares, tumble", &run(&mut l, &g, |t| tb.truth(t), 4));
    assert!(pc >= 99.9);
    // Process noise sized for these motions: angular jerk up to ~3000 rad/s³.
    let mut r = Recursive::builder(&g).reading_sigma(SIGMA).angular_accel_noise(3000.0).build().unwrap();
    let pc = report("recursive, projectile", &run(&mut r, &g, |t| p.truth(t), 5));
    assert!(pc >= 99.9);
    let pc = report("recursive, tumble", &run(&mut r, &g, |t| tb.truth(t), 6));
    assert!(pc >= 99.9);
}

#[test]
fn val_sign_flags_without_prior() {
    let g = six_radial(0.1);
    let mut s = ClosedFormSixRadial::builder(&g).build().unwrap();
    let tr = projectile().truth(0.0);
    let sol = s.step(&readings(&g, &tr.f, &tr.w, &tr.eps), DT).unwrap();
    assert!(sol.quality.flags.sign_ambiguous);
    let g = triads(&box_corners(0.03, 0.03, 0.03));
    let mut r = Recursive::builder(&g).build().unwrap();
    let sol = r.step(&readings(&g, &tr.f, &tr.w, &tr.eps), DT).unwrap();
    assert!(sol.quality.flags.sign_ambiguous);
    r.set_rate_prior(tr.w);
    let sol = r.step(&readings(&g, &tr.f, &tr.w, &tr.eps), DT).unwrap();
    assert!(!sol.quality.flags.sign_ambiguous);
    let _ = Vector3::<f64>::zeros();
}

#[test]
fn val_sign_through_zero_rate() {
    // ω → 0 (all components at once) twice a period: below the limit of
    // effective use no sign exists, and after it the sign must come back
    // right. Arrays that observe ε carry it through (SPEC §8, last item).
    let sw = Swing { axis: Vector3::new(1.0, 2.0, 0.5), theta0: 1.0, nu: 12.0 };
    let g = triads(&box_corners(0.03, 0.03, 0.03));
    let mut l = LeastSquares::builder(&g).reading_sigma(SIGMA).build().unwrap();
    let pc = report("least squares, swing", &run(&mut l, &g, |t| sw.truth(t), 7));
    assert!(pc >= 99.9);
    let mut r = Recursive::builder(&g).reading_sigma(SIGMA).angular_accel_noise(3000.0).build().unwrap();
    let pc = report("recursive, swing", &run(&mut r, &g, |t| sw.truth(t), 8));
    assert!(pc >= 99.9);
    // The six-radial array sees no ε: its reference coasts on the slope of
    // earlier estimates through the crossing, and the cue confirms after.
    let g6 = six_radial(0.1);
    let mut c = ClosedFormSixRadial::builder(&g6).reading_sigma(SIGMA).build().unwrap();
    let pc = report("closed form, swing", &run(&mut c, &g6, |t| sw.truth(t), 9));
    assert!(pc >= 99.9);
}
