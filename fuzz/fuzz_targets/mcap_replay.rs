//! The replay entry point on whole MCAP byte strings: `mcap_info` (which
//! `abins info` prints and which finds an embedded geometry), then the
//! streaming `ArrayLogReader` with the embedded geometry and with both
//! fixtures (array-message and eight-IMU topics), and every sample it
//! returns through the library composition `abins replay` runs
//! (`abins_pipeline::Chains`): a solver sample by sample, and the
//! recursive estimator's fixed-lag smoother, each feeding the strapdown.
//!
//! Properties: nothing panics; the reader never returns more samples than
//! messages it read, and counts what it returned; readings it returns are
//! finite and stamps increase; a step that succeeds gives finite output
//! (bad numbers are errors, never NaN downstream); a run that ends without
//! an error has put out one step for every sample it took, in order.
#![no_main]

use abins_angular_rate::{ClosedFormSixRadial, FixedLagSmoother, LeastSquares, RateSolver, Recursive};
use abins_fuzz::{mimu4444, scratch_file, six_radial};
use abins_navigation::{EarthModel, NavState};
use abins_pipeline::{Chains, RateStage};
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

/// One chain set and what went through it; `None` once it failed (replay
/// stops there with the error).
struct Run {
    chains: Option<Chains>,
    pushed: u64,
    out: u64,
    last_time_s: Option<f64>,
}

impl Run {
    fn new(stage: RateStage, t0_s: f64) -> Self {
        let initial = NavState {
            time_s: t0_s,
            lat_rad: 0.8,
            lon_rad: 0.3,
            alt_m: 100.0,
            v_n: Vector3::zeros(),
            q_nb: UnitQuaternion::identity(),
        };
        let earth = EarthModel::Wgs84 { gravity: Default::default() };
        let chains =
            Chains::try_new(stage, initial, earth, Default::default(), true, abins_pipeline::FIRST_SAMPLE_DT_S)
                .expect("valid initial state");
        Run { chains: Some(chains), pushed: 0, out: 0, last_time_s: None }
    }

    fn drain(&mut self, gyro: Option<Vector3<f64>>) {
        let Some(chains) = self.chains.as_mut() else { return };
        loop {
            match chains.advance(gyro) {
                Ok(Some(step)) => {
                    let s = &step.accel;
                    let finite = [s.lat_rad, s.lon_rad, s.alt_m].iter().chain(s.v_n.iter()).all(|x| x.is_finite())
                        && s.q_nb.coords.iter().all(|x| x.is_finite())
                        && step.solution.omega_ib_b.iter().chain(step.solution.f_o_b.iter()).all(|x| x.is_finite());
                    assert!(finite, "non-finite step {step:?}");
                    assert!(self.last_time_s.is_none_or(|t| s.time_s > t), "steps out of order");
                    self.last_time_s = Some(s.time_s);
                    self.out += 1;
                }
                Ok(None) => return,
                Err(_) => {
                    self.chains = None;
                    return;
                }
            }
        }
    }

    fn push(&mut self, sample: &ArraySample) {
        let Some(chains) = self.chains.as_mut() else { return };
        if chains.push(sample.time_s, sample.stamp_ns, &sample.readings_mps2, None).is_err() {
            self.chains = None;
            return;
        }
        self.pushed += 1;
        self.drain(sample.gyro_truth_b);
    }

    fn finish(mut self) {
        let Some(chains) = self.chains.as_mut() else { return };
        if chains.finish().is_err() {
            return;
        }
        self.drain(None);
        if self.chains.is_some() {
            assert_eq!(self.out, self.pushed, "the chains lost samples");
        }
    }
}

fn replay(path: &Path, geometry: &GeometryFile) {
    let Ok(mut reader) = ArrayLogReader::open(path, geometry, ReaderOptions::for_geometry(geometry)) else { return };
    let mut runs: Vec<Run> = Vec::new();
    let mut sample = ArraySample::default();
    let mut last_ns = None;
    let mut returned = 0u64;
    while let Ok(true) = reader.next_sample_into(&mut sample) {
        returned += 1;
        assert_eq!(sample.readings_mps2.len(), geometry.geometry().len());
        assert!(sample.readings_mps2.iter().all(|x| x.is_finite()), "non-finite reading returned");
        assert!(last_ns.is_none_or(|t| sample.stamp_ns > t), "stamps do not increase");
        last_ns = Some(sample.stamp_ns);
        if returned == 1 {
            if let Some(s) = solver_for(geometry) {
                runs.push(Run::new(RateStage::direct(s), sample.time_s));
            }
            // A short lag, so that blocks are released often.
            let filter = Recursive::builder(geometry.geometry())
                .reading_sigma(0.01)
                .with_initial_rate(Vector3::new(1.0, 2.0, 3.0))
                .build();
            if let Ok(f) = filter {
                let smoother = FixedLagSmoother::new(f, 3).expect("lag 3 is valid");
                runs.push(Run::new(RateStage::Smoothed(Box::new(smoother)), sample.time_s));
            }
        }
        for r in &mut runs {
            r.push(&sample);
        }
    }
    for r in runs {
        r.finish();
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
