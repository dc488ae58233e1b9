//! Attitude on real data, scored by gravity: at every static pose the
//! array's specific force points up (`f = −g`), so the tilt of each chain's
//! attitude is known without any reference instrument. At each pose found
//! by the calibration's static detector (on the calibrated readings and the
//! IMUs' gyros) the tilt error of a chain is the angle between the mean of
//! its predicted up direction `C_nbᵀ (0, 0, −1)` and the mean measured
//! specific force direction `f̂_O` (the solver's, at the array origin).
//!
//! Streaming: the detector reports a pose after it ends, so the per-sample
//! sums are kept as a timeline of running totals (one entry per
//! [`TIMELINE_STEP_S`] of log time, about 100 B each) and a pose's means
//! are the difference of the totals at its ends.

use crate::PipelineError;
use abins_calibration::{Calibration, StaticDetectorConfig, StaticPoseDetector};
use abins_navigation::NavState;
use abins_sensor_model::{ArrayGeometry, ArraySample};
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::VecDeque;

/// Spacing of the timeline's entries, s of log time.
pub const TIMELINE_STEP_S: f64 = 0.01;

/// The tilt errors at one static pose.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PoseTilt {
    /// First sample of the pose, s.
    pub start_s: f64,
    /// Last sample of the pose, s.
    pub end_s: f64,
    /// The accelerometric chain's tilt error, deg (the fused chain's with
    /// `--solver fused`).
    pub accel_deg: f64,
    /// The gyro chain's, deg, where the log has gyros.
    pub gyro_deg: Option<f64>,
}

/// Running totals up to a sample.
#[derive(Debug, Clone, Copy, Default)]
struct Totals {
    time_s: f64,
    f: Vector3<f64>,
    up_accel: Vector3<f64>,
    up_gyro: Vector3<f64>,
    gyro_samples: u64,
}

/// Finds static poses and scores each chain's tilt at them.
pub(crate) struct TiltScore {
    detector: StaticPoseDetector,
    running: Totals,
    /// Totals at the ends of past intervals, oldest first (trimmed to what
    /// an open pose can still need).
    timeline: VecDeque<Totals>,
    poses: Vec<PoseTilt>,
}

fn up_b(s: &NavState) -> Vector3<f64> {
    s.q_nb.inverse() * Vector3::new(0.0, 0.0, -1.0)
}

impl TiltScore {
    /// For `geometry` (`None` without triads), with the calibration's gyro
    /// biases taken off before the detector's rate threshold.
    pub(crate) fn new(
        geometry: &ArrayGeometry,
        calibration: Option<&Calibration>,
    ) -> Result<Option<Self>, PipelineError> {
        if geometry.triads().is_empty() {
            return Ok(None);
        }
        let err = || PipelineError::sensor(|| "the static pose detector");
        let mut detector =
            StaticPoseDetector::try_new(StaticDetectorConfig::default(), geometry.triads().len()).map_err(err())?;
        if let Some(c) = calibration {
            let biases = c.triads.iter().map(|t| t.gyro_bias()).collect();
            detector = detector.with_gyro_bias(biases).map_err(err())?;
        }
        Ok(Some(TiltScore { detector, running: Totals::default(), timeline: VecDeque::new(), poses: Vec::new() }))
    }

    /// One solved sample (calibrated readings, in order).
    pub(crate) fn add(
        &mut self,
        geometry: &ArrayGeometry,
        s: &ArraySample,
        f_o_b: &Vector3<f64>,
        accel: &NavState,
        gyro: Option<&NavState>,
    ) -> Result<(), PipelineError> {
        let r = &mut self.running;
        r.time_s = s.time_s;
        // (A zero specific force, free fall, has no direction: it adds
        // nothing rather than NaN to every later pose's sum.)
        r.f += f_o_b.try_normalize(0.0).unwrap_or_else(Vector3::zeros);
        r.up_accel += up_b(accel);
        if let Some(g) = gyro {
            r.up_gyro += up_b(g);
            r.gyro_samples += 1;
        }
        if self.timeline.back().is_none_or(|b| s.time_s - b.time_s >= TIMELINE_STEP_S) {
            self.timeline.push_back(*r);
        }
        let pose = self
            .detector
            .push_sample(geometry, s)
            .map_err(PipelineError::sensor(|| format!("static pose detection at t = {} s", s.time_s)))?;
        if let Some(p) = pose {
            self.score(p.start_s, p.end_s);
        }
        // Ten minutes of timeline: a longer pose goes unscored.
        while self.timeline.len() > 2 && self.timeline[1].time_s < s.time_s - 600.0 {
            self.timeline.pop_front();
        }
        Ok(())
    }

    fn score(&mut self, start_s: f64, end_s: f64) {
        let at = |t: f64| self.timeline.iter().rev().find(|e| e.time_s <= t).copied();
        let (Some(a), Some(b)) = (at(start_s), at(end_s)) else { return };
        if b.time_s <= a.time_s {
            return;
        }
        let f = b.f - a.f;
        let angle = |u: Vector3<f64>| u.angle(&f).to_degrees();
        self.poses.push(PoseTilt {
            start_s,
            end_s,
            accel_deg: angle(b.up_accel - a.up_accel),
            gyro_deg: (b.gyro_samples > a.gyro_samples).then(|| angle(b.up_gyro - a.up_gyro)),
        });
    }

    /// End of the data: the pose still open, and every pose's tilt.
    pub(crate) fn finish(mut self) -> Vec<PoseTilt> {
        if let Some(p) = self.detector.finish() {
            self.score(p.start_s, p.end_s);
        }
        self.poses
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// An array at rest in a known tilted attitude for 8 s, a shake, and
    /// 8 s at rest again; the accelerometric chain's attitude is off by 2°
    /// about x, the gyro chain's by 0.5° about y. Each pose's tilt error is
    /// that angle (the detector finds both poses on the readings alone).
    #[test]
    fn val_tilt_at_rest_is_the_attitude_error_angle() {
        let geometry = ArrayGeometry::cube_corner_triads(0.05).unwrap();
        let mut score = TiltScore::new(&geometry, None).unwrap().unwrap();
        let truth = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let accel_err = UnitQuaternion::from_euler_angles(2f64.to_radians(), 0.0, 0.0);
        let gyro_err = UnitQuaternion::from_euler_angles(0.0, 0.5f64.to_radians(), 0.0);
        let nav = |q: UnitQuaternion<f64>| NavState {
            time_s: 0.0,
            lat_rad: 0.0,
            lon_rad: 0.0,
            alt_m: 0.0,
            v_n: Vector3::zeros(),
            q_nb: q,
        };
        let dt = 0.01;
        for k in 0..1800 {
            let t = k as f64 * dt;
            let moving = (800..1000).contains(&k);
            // At rest f = C_bn (0, 0, −g); while moving, a shake on top.
            let shake = if moving { Vector3::new(3.0 * (40.0 * t).sin(), 2.0, -1.0) } else { Vector3::zeros() };
            let f_b = truth.inverse() * Vector3::new(0.0, 0.0, -9.81) + shake;
            let mut s = ArraySample { time_s: t, stamp_ns: (t * 1e9) as i64, ..Default::default() };
            // Every triad reads f_b (rest: no rotation terms), sensor axes.
            for tr in geometry.triads() {
                s.readings_mps2.extend((tr.imu.array_from_sensor.transpose() * f_b).iter());
            }
            s.imu_gyros_sensor_rad_s = vec![Vector3::new(if moving { 1.0 } else { 0.0 }, 0.0, 0.0); 8];
            score.add(&geometry, &s, &f_b, &nav(accel_err * truth), Some(&nav(gyro_err * truth))).unwrap();
        }
        let poses = score.finish();
        assert_eq!(poses.len(), 2, "{poses:?}");
        for p in &poses {
            assert!((p.accel_deg - 2.0).abs() < 1e-6, "{p:?}");
            assert!((p.gyro_deg.unwrap() - 0.5).abs() < 1e-6, "{p:?}");
        }
        assert!(poses[0].end_s < 8.0 && poses[1].start_s >= 10.0 - 1e-9, "{poses:?}");
    }
}
