//! Unit tests of the statistics (against direct computation on the same
//! values) and of the drain logic (every sample out once, in order).

use crate::bands::LogHistogram;
use crate::{ChainErrors, Chains, Direct, ErrorStat, RATE_BANDS_DPS, RateBands, RateStage, run_stage};
use abins_angular_rate::{FixedLagSmoother, LeastSquares, Recursive};
use abins_navigation::{EarthModel, NavState};
use abins_sensor_model::ArrayGeometry;
use nalgebra::{UnitQuaternion, Vector3};

/// A deterministic spread of values over four decades (no RNG needed).
fn spread(n: usize) -> Vec<f64> {
    (0..n).map(|k| 10f64.powf(-3.0 + 4.0 * ((k as f64 * 0.618_033_988_75) % 1.0))).collect()
}

#[test]
fn histogram_quantiles_agree_with_sorting_to_its_resolution() {
    let v = spread(10_001);
    let mut h = LogHistogram::new();
    for &x in &v {
        h.add(x);
    }
    let mut sorted = v.clone();
    sorted.sort_by(f64::total_cmp);
    for q in [0.01, 0.1, 0.5, 0.9, 0.99] {
        let exact = sorted[((q * v.len() as f64).ceil() as usize).max(1) - 1];
        let got = h.quantile(q).unwrap();
        // Bins are 10^(1/230) ≈ 1.0101 wide; the centre is within half a bin.
        assert!((got / exact).ln().abs() <= 0.5 * std::f64::consts::LN_10 / 230.0 + 1e-12, "q {q}: {got} vs {exact}");
    }
    assert_eq!(LogHistogram::new().quantile(0.5), None);
}

#[test]
fn error_stat_is_the_rms_and_the_max_and_nan_is_the_worst() {
    let v = spread(101);
    let mut s = ErrorStat::default();
    for &x in &v {
        s.add(x);
    }
    let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    assert_eq!(s.count, 101);
    assert!((s.rmse - rms).abs() <= 1e-12 * rms);
    assert_eq!(s.max, v.iter().copied().fold(0.0, f64::max));
    s.add(f64::NAN);
    assert_eq!(s.max, f64::INFINITY);
}

#[test]
fn rate_bands_sort_samples_by_reference_rate_and_skip_the_rest() {
    let g = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    let mut b = RateBands::new(&g, &vec![0.01; g.len()]);
    let readings = vec![0.0; g.len()];
    // 10 % error in the low band, 1 % in the high band, none counted below 300 °/s.
    for k in 0..50 {
        let w = Vector3::new((400.0 + k as f64).to_radians(), 0.0, 0.0);
        b.add(&(w * 1.1), &w, &readings, None);
        let w = Vector3::new(0.0, (1600.0 + k as f64).to_radians(), 0.0);
        b.add(&(w * 1.01), &w, &readings, None);
        let w = Vector3::new(0.0, 0.0, 100f64.to_radians());
        b.add(&(w * 2.0), &w, &readings, None);
    }
    let s = b.summary();
    assert_eq!(s.len(), RATE_BANDS_DPS.len());
    assert_eq!((s[0].samples, s[1].samples, s[2].samples), (50, 0, 50));
    assert!((s[0].median_rel_error.unwrap() / 0.1 - 1.0).abs() < 0.006);
    assert!((s[2].median_rel_error.unwrap() / 0.01 - 1.0).abs() < 0.006);
    assert_eq!(s[1].median_rel_error, None);
}

fn at_rest() -> (ArrayGeometry, Vec<f64>, NavState) {
    let g = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    let f = Vector3::new(0.0, 0.0, -9.81);
    let readings = g.elements().iter().map(|e| e.axis.dot(&f)).collect();
    let initial = NavState {
        time_s: 0.0,
        lat_rad: 0.5,
        lon_rad: 0.3,
        alt_m: 0.0,
        v_n: Vector3::zeros(),
        q_nb: UnitQuaternion::identity(),
    };
    (g, readings, initial)
}

/// Push `n` samples, advancing after each and draining at the end; the
/// times of the steps that came out, in order.
fn drain(mut chains: Chains, readings: &[f64], n: i64) -> Vec<f64> {
    let mut out = Vec::new();
    for k in 0..n {
        chains.push(k as f64 * 1e-3, k * 1_000_000, readings, None, None).unwrap();
        while let Some(step) = chains.advance(Some(Vector3::zeros())).unwrap() {
            out.push(step.accel.time_s);
            assert!(step.gyro.is_some());
        }
    }
    chains.finish().unwrap();
    while let Some(step) = chains.advance(Some(Vector3::zeros())).unwrap() {
        out.push(step.accel.time_s);
    }
    out
}

#[test]
fn every_sample_comes_out_once_in_order_through_a_solver_or_the_smoother() {
    let (g, readings, initial) = at_rest();
    let earth = EarthModel::FlatLocal { gravity_mps2: 9.81 };
    let expect: Vec<f64> = (0..100).map(|k| k as f64 * 1e-3).collect();
    let lsq = LeastSquares::builder(&g).reading_sigma(0.01).build().unwrap();
    let direct = Chains::try_new(Box::new(Direct::new(Box::new(lsq))), initial, earth, Default::default(), true, 1e-3);
    assert_eq!(drain(direct.unwrap(), &readings, 100), expect);
    for lag in [1, 7, 32, 200] {
        let filter = Recursive::builder(&g).reading_sigma(0.01).build().unwrap();
        let stage: Box<dyn RateStage> = Box::new(FixedLagSmoother::new(filter, lag).unwrap());
        let smoothed = Chains::try_new(stage, initial, earth, Default::default(), true, 1e-3).unwrap();
        assert_eq!(drain(smoothed, &readings, 100), expect, "lag {lag}");
    }
}

#[test]
fn chain_errors_read_the_state_difference() {
    let (_, _, a) = at_rest();
    let mut b = a;
    b.lat_rad += 1e-6; // about 6.4 m north
    let mut e = ChainErrors::default();
    e.add(Some(0.1), &a.difference(&b));
    assert_eq!(e.rate_dps.count, 1);
    assert!((e.rate_dps.max - 0.1f64.to_degrees()).abs() < 1e-12);
    assert!((e.horizontal_m.max - 6.36).abs() < 0.05, "{}", e.horizontal_m.max);
    assert!(e.vertical_m.max < 1e-6);
}

#[test]
fn run_stage_releases_every_solution_in_order() {
    let (g, readings, _) = at_rest();
    for lag in [1, 5, 50] {
        let filter = Recursive::builder(&g).reading_sigma(0.01).build().unwrap();
        let mut stage = FixedLagSmoother::new(filter, lag).unwrap();
        let samples = (0..40i64).map(|k| (k as f64 * 1e-3, k * 1_000_000, &readings[..], None));
        let mut seen = Vec::new();
        run_stage(&mut stage, samples, crate::FIRST_SAMPLE_DT_S, |i, sol| {
            assert!(sol.f_o_b.iter().all(|x| x.is_finite()));
            seen.push(i);
        })
        .unwrap();
        assert_eq!(seen, (0..40).collect::<Vec<_>>(), "lag {lag}");
    }
}

/// A stage that never releases its last sample: `run_stage` says so
/// instead of returning with the tail unsolved (a caller filling
/// preallocated arrays would keep zeros that look like solutions).
#[test]
fn regress_run_stage_refuses_a_stage_that_loses_samples() {
    struct Losing(Direct<abins_angular_rate::LeastSquares>, usize);
    impl RateStage for Losing {
        fn push(&mut self, r: &[f64], a: Option<&[f64]>, dt: f64) -> Result<(), abins_angular_rate::SolverError> {
            self.1 += 1;
            if self.1 < 10 { self.0.push(r, a, dt) } else { Ok(()) }
        }
        fn push_fused(
            &mut self,
            r: &[f64],
            a: Option<&[f64]>,
            g: &abins_angular_rate::GyroInformation,
            dt: f64,
        ) -> Result<(), abins_angular_rate::SolverError> {
            self.0.push_fused(r, a, g, dt)
        }
        fn pop(&mut self) -> Option<abins_angular_rate::RateSolution> {
            self.0.pop()
        }
        fn finish(&mut self) -> Result<(), abins_angular_rate::SolverError> {
            self.0.finish()
        }
    }
    let (g, readings, _) = at_rest();
    let solver = abins_angular_rate::LeastSquares::builder(&g).reading_sigma(0.01).build().unwrap();
    let mut stage = Losing(Direct::new(Box::new(solver)), 0);
    let samples = (0..10i64).map(|k| (k as f64 * 1e-3, k * 1_000_000, &readings[..], None));
    let mut solved = 0;
    let err = run_stage(&mut stage, samples, crate::FIRST_SAMPLE_DT_S, |_, _| solved += 1).unwrap_err();
    assert_eq!(solved, 9);
    assert!(err.to_string().contains("solved 9 of 10 samples"), "{err}");
}
