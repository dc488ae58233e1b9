//! The replay entry point on whole MCAP byte strings: `mcap_info` (which
//! `abins info` prints and which finds an embedded geometry), then the
//! library replay `abins replay` runs (`abins_pipeline::Replay` over the
//! streaming `ArrayLogReader`), with the embedded geometry and with both
//! fixtures (array-message and eight-IMU topics), and three configurations:
//! the default solver for the geometry, least squares, and the recursive
//! estimator smoothed over a short lag (blocks released often).
//!
//! Properties: nothing panics; the reader never returns more samples than
//! messages it read, and counts what it returned; readings it returns are
//! finite and stamps increase; every solved sample that reaches the sink
//! is finite (bad numbers are errors, never NaN downstream) and in order;
//! a run that ends without an error has solved every sample it read.
#![no_main]

use abins_fuzz::{mimu4444, scratch_file, six_radial};
use abins_navigation::NavState;
use abins_pipeline::{PipelineError, Replay, ReplayConfig, ReplaySetup, Solved, SolverChoice};
use abins_replay::{ArrayLogReader, GeometryFile, ReaderOptions, ReplayError, mcap_info};
use abins_sensor_model::{ArraySample, SampleSource};
use libfuzzer_sys::fuzz_target;
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;

/// The reader, checking what it returns.
struct Checked {
    reader: ArrayLogReader,
    elements: usize,
    returned: u64,
    last_ns: Option<i64>,
}

impl SampleSource for Checked {
    type Error = ReplayError;
    fn next_into(&mut self, s: &mut ArraySample) -> Result<bool, ReplayError> {
        let more = self.reader.next_sample_into(s)?;
        if more {
            self.returned += 1;
            assert_eq!(s.readings_mps2.len(), self.elements);
            assert!(s.readings_mps2.iter().all(|x| x.is_finite()), "non-finite reading returned");
            assert!(self.last_ns.is_none_or(|t| s.stamp_ns > t), "stamps do not increase");
            self.last_ns = Some(s.stamp_ns);
        }
        Ok(more)
    }
}

fn replay(path: &Path, geometry: &GeometryFile, config: &ReplayConfig) {
    let Ok(reader) = ArrayLogReader::open(path, geometry, ReaderOptions::for_geometry(geometry)) else { return };
    let mut source = Checked { reader, elements: geometry.geometry().len(), returned: 0, last_ns: None };
    let setup = ReplaySetup {
        name: path.display().to_string(),
        geometry: geometry.geometry().clone(),
        calibration: None,
        truth: None,
        timing: None,
        gyro_range_rad_s: geometry.gyro_range_rad_s(),
        initial: Some(NavState {
            time_s: 0.0,
            lat_rad: 0.8,
            lon_rad: 0.3,
            alt_m: 100.0,
            v_n: Vector3::zeros(),
            q_nb: UnitQuaternion::identity(),
        }),
    };
    let Ok(replay) = Replay::new(config, setup) else { return };
    let mut solved = 0u64;
    let mut last_time_s: Option<f64> = None;
    let mut sink = |s: &Solved<'_>| -> Result<(), PipelineError> {
        let (a, sol) = (&s.step.accel, &s.step.solution);
        let finite = [a.lat_rad, a.lon_rad, a.alt_m].iter().chain(a.v_n.iter()).all(|x| x.is_finite())
            && a.q_nb.coords.iter().all(|x| x.is_finite())
            && sol.omega_ib_b.iter().chain(sol.f_o_b.iter()).all(|x| x.is_finite());
        assert!(finite, "non-finite step {:?}", s.step);
        assert!(last_time_s.is_none_or(|t| a.time_s > t), "steps out of order");
        last_time_s = Some(a.time_s);
        solved += 1;
        Ok(())
    };
    let result = replay.run(&mut source, &mut sink, |_| {});
    if let Ok(summary) = result {
        assert_eq!(summary.samples_read, source.returned);
        assert_eq!(solved, summary.samples_read, "the chains lost samples");
    }
    let stats = source.reader.stats();
    assert_eq!(stats.samples_read, source.returned);
    assert!(stats.samples_read <= stats.messages_read);
}

fuzz_target!(|data: &[u8]| {
    let path = scratch_file("mcap", data);
    let embedded = mcap_info(&path).ok().and_then(|s| s.geometry);
    let configs = [
        ReplayConfig::default(),
        ReplayConfig { solver: Some(SolverChoice::Lsq), ..ReplayConfig::default() },
        ReplayConfig { solver: Some(SolverChoice::Recursive), smooth_lag_samples: Some(3), ..ReplayConfig::default() },
        ReplayConfig { solver: Some(SolverChoice::Recursive), no_gyro: true, ..ReplayConfig::default() },
        ReplayConfig {
            solver: Some(SolverChoice::Fused),
            gyro_range_rad_s: Some(1.0),
            smooth_lag_samples: Some(3),
            ..ReplayConfig::default()
        },
    ];
    for config in &configs {
        if let Some(g) = &embedded {
            replay(&path, g, config);
        }
        replay(&path, six_radial(), config);
        replay(&path, mimu4444(), config);
    }
});
