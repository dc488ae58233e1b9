//! One instant of array data, and the trait every source of it implements.
//!
//! The MCAP reader, the CSV reader and the simulator all yield
//! [`ArraySample`]s through [`SampleSource`]; the pipeline consumes them
//! without knowing where they came from.

use nalgebra::Vector3;

/// One sampling instant of the whole array (`Default`: an empty buffer to
/// pass to [`SampleSource::next_into`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ArraySample {
    /// The stamp, s (absolute; for truth look-ups and messages).
    pub time_s: f64,
    /// The same stamp in integer nanoseconds, exact: output stamps,
    /// intervals and gaps are computed from it.
    pub stamp_ns: i64,
    /// One reading per sensing element, geometry order, m/s².
    pub readings_mps2: Vec<f64>,
    /// Per-element saturation flags (empty, or all false, where the source
    /// has none).
    pub saturated: Vec<bool>,
    /// Reference angular rate in the array frame, rad/s: a reference gyro,
    /// or the mean of the IMUs' gyros rotated into the array frame.
    pub gyro_b_rad_s: Option<Vector3<f64>>,
    /// Some component of the reference gyro reached its range.
    pub gyro_saturated: bool,
    /// Each IMU's own gyro reading in its sensor frame, rad/s, in triad
    /// order; empty for sources without per-IMU gyros.
    pub imu_gyros_sensor_rad_s: Vec<Vector3<f64>>,
    /// `gyro_b_rad_s` is the mean of `imu_gyros_sensor_rad_s` rotated into
    /// the array frame (the log has no reference gyro of its own).
    pub gyro_b_is_imu_mean: bool,
}

impl ArraySample {
    /// Some accelerometer reading is flagged saturated.
    pub fn any_saturated(&self) -> bool {
        self.saturated.contains(&true)
    }
}

/// A stream of [`ArraySample`]s in increasing time.
pub trait SampleSource {
    /// What reading can fail with.
    type Error: std::error::Error + Send + Sync + 'static;

    /// The next sample into `out`, reusing its buffers; `Ok(false)` at the
    /// end (then `out` is unspecified).
    fn next_into(&mut self, out: &mut ArraySample) -> Result<bool, Self::Error>;

    /// The next sample, `Ok(None)` at the end.
    fn next_sample(&mut self) -> Result<Option<ArraySample>, Self::Error> {
        let mut s = ArraySample::default();
        Ok(self.next_into(&mut s)?.then_some(s))
    }
}

impl<S: SampleSource + ?Sized> SampleSource for &mut S {
    type Error = S::Error;
    fn next_into(&mut self, out: &mut ArraySample) -> Result<bool, Self::Error> {
        (**self).next_into(out)
    }
}

impl<S: SampleSource + ?Sized> SampleSource for Box<S> {
    type Error = S::Error;
    fn next_into(&mut self, out: &mut ArraySample) -> Result<bool, Self::Error> {
        (**self).next_into(out)
    }
}
