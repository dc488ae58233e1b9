//! WGS-84 navigation (work in progress).
pub mod earth;
