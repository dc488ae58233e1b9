//! The fixed-lag RTS smoother against an independent oracle (the batch
//! maximum a posteriori estimate of the whole trajectory, by dense
//! Gauss–Newton) and against analytic truth.

mod common;

use abins_angular_rate::{FixedLagSmoother, RateSolution, RateSolver, Recursive};
use common::*;
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

const SIGMA: f64 = 0.05;
const DT: f64 = 0.01;
const Q_EPS: f64 = 300.0;
const Q_F: f64 = 1e3;

fn motion() -> Tumble {
    Tumble { a: 6.0, b: 4.0, c: 9.0 }
}

/// Noisy readings of the tumbling motion on a 4 cm box of triads.
fn log(n: usize, seed: u64) -> (abins_sensor_model::ArrayGeometry, Vec<Vec<f64>>, Vec<Truth>) {
    let g = triads(&box_corners(0.02, 0.02, 0.02));
    let noise = Normal::new(0.0, SIGMA).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let m = motion();
    let truth: Vec<Truth> = (0..n).map(|k| m.truth(k as f64 * DT)).collect();
    let reads = truth
        .iter()
        .map(|x| readings(&g, &x.f, &x.w, &x.eps).into_iter().map(|a| a + noise.sample(&mut rng)).collect())
        .collect();
    (g, reads, truth)
}

fn filter(g: &abins_sensor_model::ArrayGeometry, w0: Vector3<f64>) -> Recursive {
    Recursive::builder(g)
        .reading_sigma(SIGMA)
        .angular_accel_noise(Q_EPS)
        .specific_force_noise(Q_F)
        .iterations(3)
        .with_initial_rate(w0)
        .build()
        .unwrap()
}

fn smooth(
    g: &abins_sensor_model::ArrayGeometry,
    w0: Vector3<f64>,
    reads: &[Vec<f64>],
    lag: usize,
) -> Vec<RateSolution> {
    let mut s = FixedLagSmoother::new(filter(g, w0), lag).unwrap();
    let mut out = Vec::new();
    for a in reads {
        s.push(a, DT).unwrap();
        assert!(s.pending() <= 2 * lag, "held {} samples with a lag of {lag}", s.pending());
        while let Some(x) = s.pop() {
            out.push(x);
        }
    }
    s.finish().unwrap();
    while let Some(x) = s.pop() {
        out.push(x);
    }
    out
}

/// Batch MAP of `θ_k = (ω, ε, w_O)_k` over the whole log, written from the
/// model the recursive estimator documents: white angular jerk of density
/// `Q_EPS` (so `ε` a random walk and ω its integral), `w_O` a random walk
/// of density `Q_F`, SPEC §2 readings with white noise `SIGMA`; a loose
/// prior on the first state. Dense Gauss–Newton from the truth.
fn batch_map(g: &abins_sensor_model::ArrayGeometry, reads: &[Vec<f64>], truth: &[Truth]) -> Vec<SVector<f64, 9>> {
    type M9 = SMatrix<f64, 9, 9>;
    let n = reads.len();
    let mut f = M9::identity();
    f.fixed_view_mut::<3, 3>(0, 3).copy_from(&(Matrix3::identity() * DT));
    let mut q = M9::zeros();
    let (q2, f2) = (Q_EPS * Q_EPS, Q_F * Q_F);
    for k in 0..3 {
        q[(k, k)] = q2 * DT.powi(3) / 3.0;
        q[(k, k + 3)] = q2 * DT * DT / 2.0;
        q[(k + 3, k)] = q2 * DT * DT / 2.0;
        q[(k + 3, k + 3)] = q2 * DT;
        q[(k + 6, k + 6)] = f2 * DT;
    }
    let qi = q.try_inverse().unwrap();
    let prior_w = M9::from_diagonal(&SVector::<f64, 9>::from([1.0, 1.0, 1.0, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4]));
    let state = |x: &Truth| SVector::<f64, 9>::from_iterator(x.w.iter().chain(x.eps.iter()).chain(x.f.iter()).copied());
    let prior = state(&truth[0]);
    let mut th: Vec<SVector<f64, 9>> = truth.iter().map(state).collect();
    let els = g.elements();
    for _ in 0..8 {
        let mut h = DMatrix::<f64>::zeros(9 * n, 9 * n);
        let mut b = DVector::<f64>::zeros(9 * n);
        let add = |i: usize, j: usize, m: &M9, h: &mut DMatrix<f64>| {
            let mut v = h.view_mut((9 * i, 9 * j), (9, 9));
            v += m;
        };
        // Prior on θ_0.
        add(0, 0, &prior_w, &mut h);
        let r0 = prior_w * (th[0] - prior);
        b.rows_mut(0, 9).sub_assign(&r0);
        // Dynamics: r = θ_k − F θ_{k−1}.
        for k in 1..n {
            let r = th[k] - f * th[k - 1];
            add(k, k, &qi, &mut h);
            add(k - 1, k - 1, &(f.transpose() * qi * f), &mut h);
            add(k, k - 1, &(-qi * f), &mut h);
            add(k - 1, k, &(-f.transpose() * qi), &mut h);
            b.rows_mut(9 * k, 9).sub_assign(&(qi * r));
            b.rows_mut(9 * (k - 1), 9).add_assign(&(f.transpose() * qi * r));
        }
        // Readings: A_i = e·w_O + (r×e)·ε + (ω·r)(ω·e) − |ω|²(r·e).
        for k in 0..n {
            let (w, eps, fo) = (th[k].fixed_rows::<3>(0), th[k].fixed_rows::<3>(3), th[k].fixed_rows::<3>(6));
            let mut jtj = M9::zeros();
            let mut jtr = SVector::<f64, 9>::zeros();
            for (el, a) in els.iter().zip(&reads[k]) {
                let (r, e) = (el.position_m, el.axis);
                let pred = e.dot(&fo) + r.cross(&e).dot(&eps) + w.dot(&r) * w.dot(&e) - w.norm_squared() * r.dot(&e);
                let jw = r * w.dot(&e) + e * w.dot(&r) - 2.0 * r.dot(&e) * w;
                let row =
                    SVector::<f64, 9>::from_iterator(jw.iter().chain(r.cross(&e).iter()).chain(e.iter()).copied());
                jtj += row * row.transpose() / (SIGMA * SIGMA);
                jtr += row * (a - pred) / (SIGMA * SIGMA);
            }
            add(k, k, &jtj, &mut h);
            b.rows_mut(9 * k, 9).add_assign(&jtr);
        }
        let dx = h.cholesky().expect("batch normal equations").solve(&b);
        for (k, x) in th.iter_mut().enumerate() {
            *x += dx.rows(9 * k, 9);
        }
        if dx.amax() < 1e-12 {
            break;
        }
    }
    th
}

use std::ops::{AddAssign, SubAssign};

#[test]
fn val_smoother_is_the_batch_map_estimate() {
    let n = 150;
    let (g, reads, truth) = log(n, 7);
    let map = batch_map(&g, &reads, &truth);
    let smoothed = smooth(&g, truth[0].w, &reads, n);
    let mut f = filter(&g, truth[0].w);
    let filtered: Vec<RateSolution> = reads.iter().map(|a| f.step(a, DT).unwrap()).collect();
    // Away from the start, where the filter's initialisation and the
    // oracle's prior differ.
    let (mut diff, mut map_err, mut filt_err) = (0.0f64, 0.0f64, 0.0f64);
    for k in 30..n {
        let wm = Vector3::new(map[k][0], map[k][1], map[k][2]);
        diff = diff.max((smoothed[k].omega_ib_b - wm).norm());
        map_err += (wm - truth[k].w).norm_squared();
        filt_err += (filtered[k].omega_ib_b - truth[k].w).norm_squared();
    }
    let (map_rms, filt_rms) = ((map_err / (n - 30) as f64).sqrt(), (filt_err / (n - 30) as f64).sqrt());
    eprintln!("max |smoothed - MAP| {diff:.3e} rad/s, MAP rms error {map_rms:.3e}, filter rms error {filt_rms:.3e}");
    // The extended RTS smoother linearises the readings at the filtered
    // states, the oracle at its own optimum: they agree to a small fraction
    // of the estimation error, and the oracle beats the filter.
    assert!(diff < 0.05 * map_rms, "smoother differs from the MAP by {diff} rad/s (MAP rms error {map_rms})");
    assert!(map_rms < 0.9 * filt_rms, "MAP {map_rms} vs filter {filt_rms}");
}

#[test]
fn val_smoother_beats_the_filter_with_consistent_covariance() {
    let n = 3000;
    let (g, reads, truth) = log(n, 11);
    let smoothed = smooth(&g, truth[0].w, &reads, 32);
    assert_eq!(smoothed.len(), n);
    let mut f = filter(&g, truth[0].w);
    let (mut es, mut ef, mut nees) = (0.0, 0.0, 0.0);
    for (k, a) in reads.iter().enumerate() {
        let fs = f.step(a, DT).unwrap();
        if k < 50 {
            continue;
        }
        let (ds, df) = (smoothed[k].omega_ib_b - truth[k].w, fs.omega_ib_b - truth[k].w);
        es += ds.norm_squared();
        ef += df.norm_squared();
        nees += (ds.transpose() * smoothed[k].quality.omega_cov.try_inverse().unwrap() * ds)[0];
        assert!(smoothed[k].quality.omega_cov.trace() <= fs.quality.omega_cov.trace());
    }
    let m = (n - 50) as f64;
    let (rs, rf, nees) = ((es / m).sqrt(), (ef / m).sqrt(), nees / m);
    eprintln!("rms rate error: smoother {rs:.4e}, filter {rf:.4e} rad/s; smoother NEES {nees:.2} (3 expected)");
    // How much later samples can help is the batch MAP test's business
    // (the optimum, which the smoother must match, beats the filter there
    // by more than 10 %); here the smoother must simply be better.
    assert!(rs < rf, "smoother {rs} vs filter {rf}");
    // Normalised error of a 3-vector: mean 3 when the covariance is right.
    assert!((2.0..4.5).contains(&nees), "NEES {nees}");
}

#[test]
fn fixed_lag_matches_the_whole_log_smoother() {
    let n = 500;
    let (g, reads, truth) = log(n, 3);
    let whole = smooth(&g, truth[0].w, &reads, n);
    let mut last_filtered = None;
    let mut f = filter(&g, truth[0].w);
    for a in &reads {
        last_filtered = Some(f.step(a, DT).unwrap());
    }
    for lag in [1, 5, 32, 499] {
        let fixed = smooth(&g, truth[0].w, &reads, lag);
        assert_eq!(fixed.len(), n, "lag {lag}");
        // Every block boundary and the tail: the very last sample is the
        // filter's own estimate whatever the lag.
        assert_eq!(fixed[n - 1].omega_ib_b, last_filtered.unwrap().omega_ib_b);
        let worst = (0..n).map(|k| (fixed[k].omega_ib_b - whole[k].omega_ib_b).norm()).fold(0.0, f64::max);
        eprintln!("lag {lag}: max difference from the whole-log smoother {worst:.2e} rad/s");
        if lag >= 32 {
            assert!(worst < 1e-6, "lag {lag}: {worst}");
        }
    }
}

#[test]
fn val_a_new_prior_cuts_the_smoothing_there() {
    let n = 300;
    let cut = 170;
    let (g, reads, truth) = log(n, 9);
    // Reference: the first segment smoothed on its own, and the second
    // segment smoothed on its own from its prior.
    let first = smooth(&g, truth[0].w, &reads[..cut], cut);
    let second = smooth(&g, truth[cut].w, &reads[cut..], n);
    for lag in [4, 40] {
        let mut s = FixedLagSmoother::new(filter(&g, truth[0].w), lag).unwrap();
        let mut out = Vec::new();
        for (k, a) in reads.iter().enumerate() {
            if k == cut {
                s.set_rate_prior(truth[cut].w);
            }
            s.push(a, DT).unwrap();
            out.extend(std::iter::from_fn(|| s.pop()));
        }
        s.finish().unwrap();
        out.extend(std::iter::from_fn(|| s.pop()));
        assert_eq!(out.len(), n);
        let worst = |a: &[RateSolution], b: &[RateSolution]| {
            a.iter().zip(b).map(|(x, y)| (x.omega_ib_b - y.omega_ib_b).norm()).fold(0.0, f64::max)
        };
        // Whatever the lag, the last sample before the cut is the filter's
        // own estimate there: nothing after the cut reaches it.
        assert_eq!(out[cut - 1].omega_ib_b, first[cut - 1].omega_ib_b, "lag {lag}");
        // A lag longer than the filter's memory gives each segment's own
        // smoother (a short one sees less than the whole segment).
        if lag == 40 {
            assert!(worst(&out[..cut], &first) < 1e-9, "lag {lag}: {}", worst(&out[..cut], &first));
            assert!(worst(&out[cut..], &second) < 1e-9, "lag {lag}: {}", worst(&out[cut..], &second));
        }
    }
}
