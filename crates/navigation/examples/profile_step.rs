//! A fixed workload for instruction-level profiling of the strapdown step
//! (`valgrind --tool=callgrind target/release/examples/profile_step`).

use abins_attitude::{IncrementAlgorithm, IncrementSample};
use abins_navigation::{EarthModel, ImuInput, NavState, Strapdown};
use nalgebra::{UnitQuaternion, Vector3};

fn main() {
    let dt = 0.01;
    let initial = NavState {
        time_s: 0.0,
        lat_rad: 0.96,
        lon_rad: 0.65,
        alt_m: 1500.0,
        v_n: Vector3::new(5.0, -3.0, 0.2),
        q_nb: UnitQuaternion::from_euler_angles(0.01, 0.02, -0.5),
    };
    let mut ins =
        Strapdown::try_new(initial, EarthModel::default(), ImuInput::Increments(IncrementAlgorithm::ThreeSample))
            .expect("valid initial state");
    for k in 0..100_000 {
        let t = k as f64 * dt;
        let w = Vector3::new(0.1 * (3.0 * t).sin(), 0.05, 0.02);
        let f = Vector3::new(0.3, 0.1, -9.81);
        ins.push_increment(&IncrementSample { time_s: t, dtheta_b: w * dt, dv_b: f * dt }).expect("valid sample");
    }
    println!("{:?}", ins.state().v_n);
}
