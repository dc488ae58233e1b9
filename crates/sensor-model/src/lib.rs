//! Accelerometer-array sensor model (see README).
pub mod geometry;
pub mod measurement;
pub use geometry::{ArrayGeometry, GeometryError, SensingElement};
pub use measurement::{ArrayKinematics, ideal_readings};
