//! Throughput of the gyro-based chain: compensation + attitude + velocity +
//! position per IMU sample, for increment and rate input.

use abins_attitude::{IncrementAlgorithm, IncrementSample, RateAlgorithm, RateSample};
use abins_navigation::{EarthModel, ImuInput, NavState, Strapdown};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::{UnitQuaternion, Vector3};
use std::hint::black_box;

const N: usize = 100_000;
const DT: f64 = 0.01;

fn initial() -> NavState {
    NavState {
        time_s: 0.0,
        lat_rad: 55f64.to_radians(),
        lon_rad: 37f64.to_radians(),
        alt_m: 1500.0,
        v_n: Vector3::new(5.0, -3.0, 0.2),
        q_nb: UnitQuaternion::from_euler_angles(0.01, 0.02, -0.5),
    }
}

/// A vehicle turning and vibrating: non-trivial rates and specific force.
fn motion(k: usize) -> (Vector3<f64>, Vector3<f64>) {
    let t = k as f64 * DT;
    let w = Vector3::new(0.1 * (3.0 * t).sin(), 0.05 * (2.0 * t).cos(), 0.02);
    let f = Vector3::new(0.3 * (0.5 * t).sin(), 0.1, -9.81 + 0.05 * (7.0 * t).sin());
    (w, f)
}

fn bench(c: &mut Criterion) {
    let increments: Vec<IncrementSample> = (0..N)
        .map(|k| {
            let (w, f) = motion(k);
            IncrementSample { time_s: k as f64 * DT, dtheta_b: w * DT, dv_b: f * DT }
        })
        .collect();
    let rates: Vec<RateSample> = (0..N)
        .map(|k| {
            let (w, f) = motion(k);
            RateSample { time_s: k as f64 * DT, omega_ib_b: w, f_b: f }
        })
        .collect();
    let mut g = c.benchmark_group("strapdown_step");
    g.throughput(Throughput::Elements(N as u64));
    for alg in [IncrementAlgorithm::TwoSample, IncrementAlgorithm::ThreeSample] {
        g.bench_with_input(BenchmarkId::new("increments", format!("{alg:?}")), &alg, |b, &alg| {
            b.iter(|| {
                let mut ins = Strapdown::try_new(initial(), EarthModel::default(), ImuInput::Increments(alg)).unwrap();
                for s in &increments {
                    ins.push_increment(s).unwrap();
                }
                black_box(*ins.state())
            })
        });
    }
    for alg in [RateAlgorithm::Linear, RateAlgorithm::Quadratic] {
        g.bench_with_input(BenchmarkId::new("rates", format!("{alg:?}")), &alg, |b, &alg| {
            b.iter(|| {
                let mut ins = Strapdown::try_new(initial(), EarthModel::default(), ImuInput::Rates(alg)).unwrap();
                for s in &rates {
                    ins.push_rate(s).unwrap();
                }
                black_box(*ins.state())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
