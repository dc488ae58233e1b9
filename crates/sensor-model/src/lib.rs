#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

pub mod calibration;
mod channel;
pub mod clock;
pub mod clock_fit;
pub mod clock_tracking;
pub mod error;
pub mod geometry;
pub mod gyro;
pub mod installation;
pub mod measurement;
pub mod observability;
pub mod refinement;
pub mod simulator;

pub use calibration::{
    AccelFit, Calibration, CalibrationConfig, ClockCalibration, EstimatorSettings, ImuArraySample,
    StaticDetectorConfig, StaticPose, StaticPoseDetector, TriadCalibration, TriadPoseStats, calibrate,
    detect_static_poses, fit_accel_triad,
};
pub use clock::{MAX_FREQUENCY_OFFSET, SampleClock, draw_clocks, remove_clock_term};
pub use clock_fit::{ChipClockFit, ClockFit, GyroClockFit};
pub use clock_tracking::{ClockTrack, ClockTracker, ClockTrackerConfig, ClockTrackerStats};
pub use error::{GeometryError, SensorError};
pub use geometry::{
    ArrayGeometry, ArrayGeometryBuilder, ImuTriad, MAX_POSITION_M, SensingElement, Triad, angles_from_axis,
    axis_from_angles,
};
pub use gyro::{GyroAxisErrors, GyroErrorSpec, GyroReading, GyroTriadSimulator};
pub use installation::{
    InstallationCoefficients, InstallationEnvelope, axis_change_first_order, installation_deviation_exact,
    installation_deviation_first_order,
};
pub use measurement::{ArrayKinematics, design_row, ideal_reading, ideal_readings, unknowns_of};
pub use observability::{Observability, RankReport, observability};
pub use refinement::{PositionOffsets, PositionRefinement};
pub use simulator::{
    ArrayReadings, ElementErrors, ErrorSpec, SensorArraySimulator, TranslationalVibration, TriadErrorModel,
    white_noise_sigma,
};
