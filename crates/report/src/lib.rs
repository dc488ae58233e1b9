//! Reports for abins: PNG line charts whose text is drawn with a built-in
//! 5 × 7 pixel font, so rendering needs no system fonts or libraries.
//!
//! ```no_run
//! use abins_report::{Chart, Mark, Series};
//! let chart = Chart {
//!     title: "Rate error".into(),
//!     x_label: "time, s".into(),
//!     y_label: "error, deg/s".into(),
//!     series: vec![Series { name: "lsq".into(), points: vec![(0.0, 1.0), (1.0, 0.5)], mark: Mark::Line }],
//!     ..Default::default()
//! };
//! chart.write_png(std::path::Path::new("rate_error.png"), 900, 500)?;
//! # Ok::<(), abins_report::ReportError>(())
//! ```
#![deny(missing_docs)]

mod chart;
pub mod font;

pub use chart::{Chart, Mark, ReportError, Series};
