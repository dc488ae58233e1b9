#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

mod chart;
pub mod font;

pub use chart::{Chart, Mark, ReportError, Series};
