//! Line charts rendered to PNG: plotters draws the geometry, the built-in
//! pixel font ([`crate::font`]) the text.

use crate::font;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// What can go wrong writing a chart.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// No finite point to draw, or a non-positive value on a log axis.
    #[error("{path}: nothing to plot ({why})")]
    Empty {
        /// The chart file.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// Drawing or encoding failed.
    #[error("{path}: {message}")]
    Draw {
        /// The chart file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// Renaming the finished file failed.
    #[error("{path}: {error}")]
    Io {
        /// The chart file.
        path: PathBuf,
        /// The cause (shown in the message, not chained again as a source).
        error: std::io::Error,
    },
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// Connected line.
    Line,
    /// Dots (scatter).
    Dots,
}

/// One named data series.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// `(x, y)` points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// Line or dots.
    pub mark: Mark,
}

/// A 2-D chart with axis titles, optional log axes and a legend.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// X-axis title (with unit).
    pub x_label: String,
    /// Y-axis title (with unit).
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The data.
    pub series: Vec<Series>,
}

/// Ten distinguishable colours (a chart with more series repeats them).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

/// Legend rows above the plot: which series go on each row so that no row
/// is wider than `width` pixels.
fn legend_rows(names: &[&str], width: u32) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut used = 0;
    for (k, name) in names.iter().enumerate() {
        let w = legend_item_width(name);
        match rows.last_mut() {
            Some(row) if used + w <= width => row.push(k),
            _ => {
                rows.push(vec![k]);
                used = 0;
            }
        }
        used += w;
    }
    rows
}

/// A legend item: swatch, gap, text, space before the next.
fn legend_item_width(name: &str) -> u32 {
    24 + 8 + font::text_width(name, SCALE) + 24
}

const LEGEND_ROW_PX: u32 = 20;
const TEXT: RGBColor = RGBColor(20, 20, 20);
const GRID: RGBColor = RGBColor(225, 225, 225);
const SCALE: u32 = 2;

/// "Nice" tick positions covering `[lo, hi]`.
fn ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    if log {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let per_decade: &[f64] = if b - a <= 3 { &[1.0, 2.0, 5.0] } else { &[1.0] };
        let mut out = Vec::new();
        for e in a..=b {
            for m in per_decade {
                let v = m * 10f64.powi(e);
                if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
                    out.push(v);
                }
            }
        }
        return out;
    }
    let span = hi - lo;
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= 8.0).unwrap_or(10.0 * mag);
    let mut v = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while v <= hi + 1e-9 * span {
        out.push(if v.abs() < 1e-12 * step { 0.0 } else { v });
        v += step;
    }
    out
}

fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

fn text(area: &DrawingArea<BitMapBackend<'_>, Shift>, s: &str, x: i32, y: i32, vertical: bool) {
    font::rasterize(s, x, y, SCALE, vertical, |px, py| {
        let _ = area.draw_pixel((px, py), &TEXT);
    });
}

impl Chart {
    /// Render to a PNG of `width × height` pixels at `path` (written under a
    /// temporary name and renamed when complete).
    pub fn write_png(&self, path: &Path, width: u32, height: u32) -> Result<(), ReportError> {
        let empty = |why: &str| ReportError::Empty { path: path.to_owned(), why: why.to_owned() };
        let ok = |x: f64, log: bool| x.is_finite() && (!log || x > 0.0);
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|&(x, y)| ok(x, self.log_x) && ok(y, self.log_y))
            .collect();
        if pts.is_empty() {
            return Err(empty("no finite point (or none positive on a log axis)"));
        }
        let range = |v: &mut dyn Iterator<Item = f64>, log: bool| {
            let (mut lo, mut hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)));
            if log {
                if hi / lo < 10.0 {
                    let m = (hi * lo).sqrt();
                    lo = m / 3.2;
                    hi = m * 3.2;
                }
            } else {
                let pad = if hi > lo { 0.05 * (hi - lo) } else { lo.abs().max(1.0) * 0.5 };
                lo -= pad;
                hi += pad;
            }
            (lo, hi)
        };
        let (x0, x1) = range(&mut pts.iter().map(|p| p.0), self.log_x);
        let (y0, y1) = range(&mut pts.iter().map(|p| p.1), self.log_y);

        let mut temp = path.as_os_str().to_owned();
        temp.push(".partial.png");
        let temp = PathBuf::from(temp);
        let draw_err = |e: &dyn std::fmt::Display| ReportError::Draw { path: path.to_owned(), message: e.to_string() };
        {
            let root = BitMapBackend::new(&temp, (width, height)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| draw_err(&e))?;
            let (left, bottom, right) = (110u32, 70u32, 30u32);
            // The legend sits between the title and the plot, never on the data.
            let names: Vec<&str> = self.series.iter().map(|s| s.name.as_str()).collect();
            let rows = legend_rows(&names, width.saturating_sub(left + right));
            let legend_top = 40;
            let top = legend_top + rows.len() as u32 * LEGEND_ROW_PX + 14;
            let title_x = (width as i32 - font::text_width(&self.title, SCALE) as i32) / 2;
            text(&root, &self.title, title_x.max(4), 14, false);
            for (r, row) in rows.iter().enumerate() {
                let y = (legend_top + r as u32 * LEGEND_ROW_PX) as i32;
                let mut x = left as i32;
                for &k in row {
                    let color = PALETTE[k % PALETTE.len()];
                    root.draw(&Rectangle::new([(x, y + 4), (x + 24, y + 9)], color.filled()))
                        .map_err(|e| draw_err(&e))?;
                    text(&root, names[k], x + 32, y, false);
                    x += legend_item_width(names[k]) as i32;
                }
            }
            let xl_x =
                left as i32 + ((width - left - right) as i32 - font::text_width(&self.x_label, SCALE) as i32) / 2;
            text(&root, &self.x_label, xl_x, height as i32 - 26, false);
            let yl_y =
                top as i32 + ((height - top - bottom) as i32 + font::text_width(&self.y_label, SCALE) as i32) / 2;
            text(&root, &self.y_label, 10, yl_y, true);

            let area = root.margin(top, bottom, left, right);
            macro_rules! body {
                ($chart:expr) => {{
                    let mut chart = $chart;
                    let xt = ticks(x0, x1, self.log_x);
                    let yt = ticks(y0, y1, self.log_y);
                    for &x in &xt {
                        chart
                            .draw_series(std::iter::once(PathElement::new(vec![(x, y0), (x, y1)], GRID)))
                            .map_err(|e| draw_err(&e))?;
                    }
                    for &y in &yt {
                        chart
                            .draw_series(std::iter::once(PathElement::new(vec![(x0, y), (x1, y)], GRID)))
                            .map_err(|e| draw_err(&e))?;
                    }
                    let frame = vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)];
                    chart.draw_series(std::iter::once(PathElement::new(frame, BLACK))).map_err(|e| draw_err(&e))?;
                    for (k, s) in self.series.iter().enumerate() {
                        let color = PALETTE[k % PALETTE.len()];
                        let p: Vec<(f64, f64)> =
                            s.points.iter().copied().filter(|&(x, y)| ok(x, self.log_x) && ok(y, self.log_y)).collect();
                        match s.mark {
                            Mark::Line => chart
                                // Width 1: plotters joins thicker polylines with miters, which
                                // spike far out of the frame on noisy data.
                                .draw_series(LineSeries::new(p, color.stroke_width(1)))
                                .map(|_| ())
                                .map_err(|e| draw_err(&e))?,
                            Mark::Dots => chart
                                .draw_series(p.into_iter().map(|q| Circle::new(q, 1, color.filled())))
                                .map(|_| ())
                                .map_err(|e| draw_err(&e))?,
                        }
                    }
                    for &x in &xt {
                        let (px, py) = chart.backend_coord(&(x, y0));
                        let l = tick_label(x);
                        text(&root, &l, px - font::text_width(&l, SCALE) as i32 / 2, py + 8, false);
                    }
                    for &y in &yt {
                        let (px, py) = chart.backend_coord(&(x0, y));
                        let l = tick_label(y);
                        text(&root, &l, px - 8 - font::text_width(&l, SCALE) as i32, py - 7, false);
                    }
                }};
            }
            match (self.log_x, self.log_y) {
                (false, false) => {
                    body!(ChartBuilder::on(&area).build_cartesian_2d(x0..x1, y0..y1).map_err(|e| draw_err(&e))?)
                }
                (true, false) => body!(
                    ChartBuilder::on(&area)
                        .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                        .map_err(|e| draw_err(&e))?
                ),
                (false, true) => body!(
                    ChartBuilder::on(&area)
                        .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                        .map_err(|e| draw_err(&e))?
                ),
                (true, true) => body!(
                    ChartBuilder::on(&area)
                        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                        .map_err(|e| draw_err(&e))?
                ),
            }
            root.present().map_err(|e| draw_err(&e))?;
        }
        std::fs::rename(&temp, path).map_err(|source| ReportError::Io { path: path.to_owned(), error: source })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regress_ticks_are_nice_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0, false), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks(1e-4, 1e-1, true), vec![1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1]);
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(2e-5), "2e-5");
    }

    #[test]
    fn regress_legend_rows_wrap_and_keep_the_order() {
        let names = ["alpha", "bravo", "gamma", "delta"];
        let one = legend_item_width("alpha") + legend_item_width("bravo");
        assert_eq!(legend_rows(&names, 10_000), vec![vec![0, 1, 2, 3]]);
        assert_eq!(legend_rows(&names, one), vec![vec![0, 1], vec![2, 3]]);
        // An item wider than the row still gets a row of its own.
        assert_eq!(legend_rows(&names, 1), vec![vec![0], vec![1], vec![2], vec![3]]);
    }

    #[test]
    fn regress_writes_a_png_and_refuses_empty_data() {
        let dir = std::env::temp_dir().join(format!("abins-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("chart.png");
        let chart = Chart {
            title: "Test".into(),
            x_label: "x, s".into(),
            y_label: "y, m".into(),
            series: vec![Series {
                name: "sin".into(),
                points: (0..100).map(|i| (i as f64, (i as f64 / 10.0).sin())).collect(),
                mark: Mark::Line,
            }],
            ..Default::default()
        };
        chart.write_png(&path, 640, 400).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let bad = Chart { log_y: true, ..chart.clone() };
        let bad =
            Chart { series: vec![Series { name: "neg".into(), points: vec![(1.0, -1.0)], mark: Mark::Dots }], ..bad };
        assert!(matches!(bad.write_png(&dir.join("bad.png"), 100, 100), Err(ReportError::Empty { .. })));
        assert!(!dir.join("bad.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
