//! The replay entry point on whole MCAP byte strings: `mcap_info` (which
//! `abins info` prints and which finds an embedded geometry), then the
//! streaming `ArrayLogReader` with the embedded geometry and with both
//! fixtures (array-message and eight-IMU topics), and every sample it
//! returns through the angular-rate solver and the strapdown chain, as
//! `abins replay` does, and through the recursive estimator's fixed-lag
//! smoother (`abins replay --smooth`).
//!
//! Properties: nothing panics; the reader never returns more samples than
//! messages it read, and counts what it returned; readings it returns are
//! finite; a solver or strapdown step that succeeds gives finite output
//! (bad numbers are errors or flagged quality, never NaN downstream); the
//! smoother returns one finite solution for every sample it took, in the
//! end.
#![no_main]

use abins_angular_rate::{ClosedFormSixRadial, FixedLagSmoother, LeastSquares, RateSolver, Recursive};
use abins_attitude::{RateAlgorithm, RateSample};
use abins_fuzz::{mimu4444, scratch_file, six_radial};
use abins_navigation::{EarthModel, ImuInput, NavState, Strapdown};
use abins_replay::{ArrayLogReader, ArraySample, GeometryFile, ReaderOptions, mcap_info};
use libfuzzer_sys::fuzz_target;
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;

fn solver_for(geometry: &GeometryFile) -> Option<Box<dyn RateSolver>> {
    let g = geometry.geometry();
    if let Ok(s) = ClosedFormSixRadial::builder(g).reading_sigma(0.01).build() {
        return Some(Box::new(s));
    }
    LeastSquares::builder(g).reading_sigma(0.01).build().ok().map(|s| Box::new(s) as Box<dyn RateSolver>)
}

fn replay(path: &Path, geometry: &GeometryFile) {
    let Ok(mut reader) = ArrayLogReader::open(path, geometry, ReaderOptions::for_geometry(geometry)) else { return };
    let mut solver = solver_for(geometry);
    // A short lag, so that blocks are released often.
    let mut smoother = Recursive::builder(geometry.geometry())
        .reading_sigma(0.01)
        .with_initial_rate(Vector3::new(1.0, 2.0, 3.0))
        .build()
        .ok()
        .map(|f| FixedLagSmoother::new(f, 3).expect("lag 3 is valid"));
    let (mut smoother_took, mut smoother_gave) = (0u64, 0u64);
    let initial = NavState {
        time_s: 0.0,
        lat_rad: 0.8,
        lon_rad: 0.3,
        alt_m: 100.0,
        v_n: Vector3::zeros(),
        q_nb: UnitQuaternion::identity(),
    };
    let earth = EarthModel::Wgs84 { gravity: Default::default() };
    let mut ins: Option<Strapdown> = None;
    let mut sample = ArraySample::default();
    let mut last_time = None;
    let mut returned = 0u64;
    while let Ok(true) = reader.next_sample_into(&mut sample) {
        returned += 1;
        assert_eq!(sample.readings_mps2.len(), geometry.geometry().len());
        assert!(sample.readings_mps2.iter().all(|x| x.is_finite()), "non-finite reading returned");
        assert!(last_time.is_none_or(|t| sample.time_s > t), "time does not increase");
        let dt = last_time.map_or(1e-3, |t| sample.time_s - t);
        last_time = Some(sample.time_s);
        if let Some(sm) = smoother.as_mut() {
            if sm.push(&sample.readings_mps2, dt).is_ok() {
                smoother_took += 1;
            }
            while let Some(sol) = sm.pop() {
                smoother_gave += 1;
                assert!(sol.omega_ib_b.iter().all(|x| x.is_finite()), "non-finite smoothed solution {sol:?}");
            }
        }
        let Some(solver) = solver.as_mut() else { continue };
        let Ok(sol) = solver.step(&sample.readings_mps2, dt) else { continue };
        assert!(sol.omega_ib_b.iter().chain(sol.f_o_b.iter()).all(|x| x.is_finite()), "non-finite solution {sol:?}");
        let ins = ins.get_or_insert_with(|| {
            Strapdown::try_new(
                NavState { time_s: sample.time_s, ..initial },
                earth,
                ImuInput::Rates(RateAlgorithm::Linear),
            )
            .expect("valid initial state")
        });
        let rate = RateSample { time_s: sample.time_s, omega_ib_b: sol.omega_ib_b, f_b: sol.f_o_b };
        if let Ok(state) = ins.push_rate(&rate) {
            let finite =
                [state.lat_rad, state.lon_rad, state.alt_m].iter().chain(state.v_n.iter()).all(|x| x.is_finite())
                    && state.q_nb.coords.iter().all(|x| x.is_finite());
            assert!(finite, "non-finite navigation state {state:?}");
        }
    }
    if let Some(sm) = smoother.as_mut() {
        // A non-finite backward pass is an error (and stops the replay);
        // otherwise every sample taken comes out.
        if sm.finish().is_ok() {
            while let Some(sol) = sm.pop() {
                smoother_gave += 1;
                assert!(sol.omega_ib_b.iter().all(|x| x.is_finite()), "non-finite smoothed solution {sol:?}");
            }
            assert_eq!(smoother_gave, smoother_took, "the smoother lost samples");
        }
    }
    let stats = reader.stats();
    assert_eq!(stats.samples_read, returned);
    assert!(stats.samples_read <= stats.messages_read);
}

fuzz_target!(|data: &[u8]| {
    let path = scratch_file("mcap", data);
    let embedded = mcap_info(&path).ok().and_then(|s| s.geometry);
    if let Some(g) = &embedded {
        replay(&path, g);
    }
    replay(&path, six_radial());
    replay(&path, mimu4444());
});
