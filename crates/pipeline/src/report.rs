//! The replay report: `summary.json`, `timeseries.csv` and PNG plots, in one
//! directory. Memory stays bounded however long the log: the CSV is
//! streamed and the plots keep a decimated copy of each series.

use crate::replay::{Sink, Solved};
use crate::{BandSummary, PipelineError, Summary, WriteBehind};
use abins_navigation::{NavState, StateDifference};
use abins_replay::{FloatCsv, ReplayError, Staged, StagedDir};
use abins_report::{Chart, Mark, Series};
use std::io::Write;
use std::path::Path;

/// At most this many points per plotted series (then every other one is dropped).
const MAX_PLOT_POINTS: usize = 4000;

/// A series thinned to at most [`MAX_PLOT_POINTS`] by halving its density
/// whenever it fills up (memory independent of the log length).
#[derive(Debug, Default)]
struct Thinned {
    points: Vec<(f64, f64)>,
    stride: u64,
    seen: u64,
}

impl Thinned {
    fn push(&mut self, x: f64, y: f64) {
        if self.stride == 0 {
            self.stride = 1;
        }
        if self.seen.is_multiple_of(self.stride) {
            self.points.push((x, y));
            if self.points.len() >= MAX_PLOT_POINTS {
                self.points = self.points.iter().step_by(2).copied().collect();
                self.stride *= 2;
            }
        }
        self.seen += 1;
    }
}

/// Seconds of log shown at full resolution around the largest rate.
const ZOOM_S: f64 = 5.0;

/// One instant of the zoomed plot: time, accelerometric and gyro ω, deg/s.
#[derive(Debug, Clone, Copy)]
struct ZoomPoint {
    t: f64,
    accel_dps: [f64; 3],
    gyro_dps: Option<[f64; 3]>,
}

/// The [`ZOOM_S`] seconds around the largest |ω| of the log (the gyro's
/// where there is one), kept while streaming: a ring of the last `ZOOM_S`
/// seconds (at most [`MAX_PLOT_POINTS`] points), copied out once a peak
/// has `ZOOM_S / 2` seconds after it with nothing larger, so a dense
/// dynamic phase in a long log can be seen cycle by cycle.
#[derive(Debug, Default)]
struct PeakWindow {
    ring: std::collections::VecDeque<ZoomPoint>,
    /// Keep every `stride`-th sample (set from the first interval).
    stride: u64,
    seen: u64,
    first_t: Option<f64>,
    /// The largest |ω| so far, deg/s, and when.
    peak: Option<(f64, f64)>,
    /// The window around a peak, once it is complete, and that peak's time.
    settled: Option<(f64, Vec<ZoomPoint>)>,
}

impl PeakWindow {
    fn push(&mut self, p: ZoomPoint) {
        let mag = |w: [f64; 3]| (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let m = mag(p.gyro_dps.unwrap_or(p.accel_dps));
        if m.is_finite() && self.peak.is_none_or(|(best, _)| m > best) {
            self.peak = Some((m, p.t));
        }
        let kept = match (self.stride, self.first_t) {
            (0, None) => {
                self.first_t = Some(p.t);
                true
            }
            (0, Some(t0)) if p.t > t0 => {
                // The first interval sets the stride.
                let per_window = ZOOM_S / (p.t - t0);
                self.stride = (per_window / MAX_PLOT_POINTS as f64).ceil().max(1.0) as u64;
                true
            }
            (0, Some(_)) => false,
            (stride, _) => self.seen.is_multiple_of(stride),
        };
        self.seen += 1;
        if kept {
            self.keep(p);
        }
        if let Some((_, tp)) = self.peak {
            let complete = p.t - tp >= ZOOM_S / 2.0;
            if complete && self.settled.as_ref().is_none_or(|(t, _)| *t != tp) {
                self.settled = Some((tp, self.window(tp)));
            }
        }
    }

    fn keep(&mut self, p: ZoomPoint) {
        self.ring.push_back(p);
        while self.ring.front().is_some_and(|q| p.t - q.t > ZOOM_S) {
            self.ring.pop_front();
        }
    }

    fn window(&self, tp: f64) -> Vec<ZoomPoint> {
        self.ring.iter().filter(|q| (q.t - tp).abs() <= ZOOM_S / 2.0).copied().collect()
    }

    /// The window and its peak time; `None` before any sample.
    fn finish(&self) -> Option<(f64, Vec<ZoomPoint>)> {
        let (_, tp) = self.peak?;
        // A peak in the last ZOOM_S / 2 s has a window cut at the log's end.
        let w = match &self.settled {
            Some((t, w)) if *t == tp => w.clone(),
            _ => self.window(tp),
        };
        Some((tp, w))
    }
}

/// Errors of one sample for the report (NaN where a reference is absent).
#[derive(Debug, Clone, Copy)]
struct Row {
    /// Time, s.
    time_s: f64,
    /// Accelerometric ω, rad/s.
    omega_accel: nalgebra::Vector3<f64>,
    /// Gyro ω, rad/s.
    omega_gyro: Option<nalgebra::Vector3<f64>>,
    /// True ω, rad/s.
    omega_truth: Option<nalgebra::Vector3<f64>>,
    /// Accelerometric navigation state.
    accel: NavState,
    /// Gyro-based navigation state.
    gyro: Option<NavState>,
    /// True state.
    truth: Option<NavState>,
    /// The accelerometric chain less the gyro chain.
    vs_gyro: Option<StateDifference>,
    /// The accelerometric chain less the truth.
    vs_truth: Option<StateDifference>,
}

impl Row {
    fn of(s: &Solved<'_>) -> Row {
        Row {
            time_s: s.sample.time_s,
            omega_accel: s.step.solution.omega_ib_b,
            omega_gyro: s.gyro_rate_b,
            omega_truth: s.truth.map(|x| x.omega_ib_b),
            accel: s.step.accel,
            gyro: s.step.gyro,
            truth: s.truth.map(|x| x.nav_state()),
            vs_gyro: s.accel_vs_gyro,
            vs_truth: s.accel_vs_truth,
        }
    }

    /// The `timeseries.csv` values ([`TIMESERIES_COLUMNS`]).
    fn values(&self) -> [f64; 24] {
        let nan3 = nalgebra::Vector3::repeat(f64::NAN);
        let rate_err =
            |w: Option<nalgebra::Vector3<f64>>| w.map_or(f64::NAN, |w| (self.omega_accel - w).norm().to_degrees());
        let (dg, dt) = (self.vs_gyro, self.vs_truth);
        let att = |d: Option<StateDifference>| d.map_or(f64::NAN, |d| d.attitude_angle_rad().to_degrees());
        let hor = |d: Option<StateDifference>| d.map_or(f64::NAN, |d| d.horizontal_m());
        let ver = |d: Option<StateDifference>| d.map_or(f64::NAN, |d| d.down_m.abs());
        let wg = self.omega_gyro.unwrap_or(nan3);
        let wt = self.omega_truth.unwrap_or(nan3);
        let (lg, log, ag) = self
            .gyro
            .map_or((f64::NAN, f64::NAN, f64::NAN), |g| (g.lat_rad.to_degrees(), g.lon_rad.to_degrees(), g.alt_m));
        [
            self.time_s,
            self.omega_accel.x,
            self.omega_accel.y,
            self.omega_accel.z,
            wg.x,
            wg.y,
            wg.z,
            wt.x,
            wt.y,
            wt.z,
            rate_err(self.omega_gyro),
            rate_err(self.omega_truth),
            att(dg),
            att(dt),
            hor(dg),
            hor(dt),
            ver(dg),
            ver(dt),
            self.accel.lat_rad.to_degrees(),
            self.accel.lon_rad.to_degrees(),
            self.accel.alt_m,
            lg,
            log,
            ag,
        ]
    }
}

/// Collects rows and writes the report directory.
///
/// The directory is built under a temporary name next to its final one and
/// swapped in when the run commits its outputs (`abins_replay::output`):
/// a failed run leaves no report, a new report no stale file of an old one.
pub struct ReportWriter {
    /// `timeseries.csv`, formatted and written on a thread of its own
    /// (declared first: dropped unfinished, its thread is done with the
    /// file before the directory is removed).
    csv: WriteBehind<FloatCsv<std::io::BufWriter<std::fs::File>>, [f64; 24]>,
    dir: StagedDir,
    origin: Option<NavState>,
    /// Time of the first row: plots run from 0 (log stamps are often epoch
    /// times, whose tick labels would all read the same).
    t0_s: Option<f64>,
    plots: [Thinned; PLOTS],
    /// Which samples get a time-series row (`--output-rate`).
    thinning: crate::outputs::Thinning,
    /// The busiest seconds at full resolution.
    zoom: PeakWindow,
}

/// Plotted series: 0..8 errors (see `add`), 8..11 tracks, 11 |ω_accel|,
/// 12 |ω_gyro| over time, 13 relative rate error against |ω_gyro|.
const PLOTS: usize = 14;

/// Whether a log axis suits `series`: positive values spanning more than a
/// decade.
fn spans_decades(series: &[Series]) -> bool {
    let positive = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(|v| *v > 0.0 && v.is_finite());
    let (lo, hi) = positive.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    hi > 10.0 * lo
}

/// Below this gyro rate the relative error is not plotted (it diverges).
const MIN_SCATTER_RATE_DPS: f64 = 30.0;

/// The columns of the report's `timeseries.csv` ([`timeseries_values`]):
/// s, rad/s (ω of each chain and of the truth), deg/s and deg (errors of
/// the accelerometric chain against the gyro chain and the truth), m, and
/// deg, deg, m (each chain's position). NaN where a reference is absent.
pub const TIMESERIES_COLUMNS: [&str; 24] = [
    "time",
    "wx_accel",
    "wy_accel",
    "wz_accel",
    "wx_gyro",
    "wy_gyro",
    "wz_gyro",
    "wx_truth",
    "wy_truth",
    "wz_truth",
    "rate_err_vs_gyro_dps",
    "rate_err_vs_truth_dps",
    "att_err_vs_gyro_deg",
    "att_err_vs_truth_deg",
    "horiz_err_vs_gyro_m",
    "horiz_err_vs_truth_m",
    "vert_err_vs_gyro_m",
    "vert_err_vs_truth_m",
    "lat_accel",
    "lon_accel",
    "alt_accel",
    "lat_gyro",
    "lon_gyro",
    "alt_gyro",
];

/// One solved sample's `timeseries.csv` row, in [`TIMESERIES_COLUMNS`]'
/// order: what the report writes (and the Python bindings return).
pub fn timeseries_values(s: &Solved<'_>) -> [f64; 24] {
    Row::of(s).values()
}

impl ReportWriter {
    /// Stage the report directory `dir` and start `timeseries.csv` in it.
    /// `output_rate_hz` thins `timeseries.csv` (the plots and the summary
    /// see every sample).
    pub fn create(dir: &Path, output_rate_hz: Option<f64>) -> Result<Self, PipelineError> {
        let staged = StagedDir::create(dir)?;
        // An empty field for NaN, where a reference is absent.
        let file = staged.create_file("timeseries.csv")?;
        let path = staged.final_path().join("timeseries.csv");
        let csv = FloatCsv::create(file, &path, &TIMESERIES_COLUMNS.join(","), "")?;
        let csv = WriteBehind::start("report-writer", csv, |csv, row: &[f64; 24]| csv.push(row))?;
        Ok(ReportWriter {
            dir: staged,
            csv,
            origin: None,
            t0_s: None,
            plots: Default::default(),
            thinning: crate::outputs::Thinning::new(output_rate_hz),
            zoom: PeakWindow::default(),
        })
    }

    fn add(&mut self, r: &Row, stamp_ns: i64) -> Result<(), PipelineError> {
        let values = r.values();
        if self.thinning.due(stamp_ns) {
            self.csv.push(values)?;
        }

        // Plots: errors against time, and the track in local north/east metres.
        let origin = *self.origin.get_or_insert(r.truth.unwrap_or(r.accel));
        let t = r.time_s - *self.t0_s.get_or_insert(r.time_s);
        for (k, v) in [values[10], values[11], values[12], values[13], values[14], values[15], values[16], values[17]]
            .into_iter()
            .enumerate()
        {
            if v.is_finite() {
                self.plots[k].push(t, v);
            }
        }
        self.plots[11].push(t, r.omega_accel.norm().to_degrees());
        let dps = |w: nalgebra::Vector3<f64>| [w.x.to_degrees(), w.y.to_degrees(), w.z.to_degrees()];
        self.zoom.push(ZoomPoint { t, accel_dps: dps(r.omega_accel), gyro_dps: r.omega_gyro.map(dps) });
        if let Some(w) = r.omega_gyro {
            let dps = w.norm().to_degrees();
            self.plots[12].push(t, dps);
            if dps >= MIN_SCATTER_RATE_DPS {
                self.plots[13].push(dps, (r.omega_accel - w).norm() / w.norm());
            }
        }
        let ne = |s: &NavState| {
            let (north_m, east_m) = s.north_east_m(&origin);
            (east_m, north_m)
        };
        let (e, n) = ne(&r.accel);
        self.plots[8].push(e, n);
        if let Some(g) = &r.gyro {
            let (e, n) = ne(g);
            self.plots[9].push(e, n);
        }
        if let Some(tr) = &r.truth {
            let (e, n) = ne(tr);
            self.plots[10].push(e, n);
        }
        Ok(())
    }

    /// Write the plots, complete the CSV and write `summary.json`; the
    /// report appears when the returned [`Staged`] is committed.
    pub fn finish(self, summary: &Summary) -> Result<Staged, PipelineError> {
        let write_err = |dir: &StagedDir| {
            let path = dir.final_path().to_owned();
            move |error| ReplayError::Io { path, error }
        };
        // The plots first: they render while the CSV's thread (and the
        // output MCAP's) write what is still queued.
        render(&self.dir, &self.charts(summary))?;
        self.csv.finish()?.finish()?;
        let json = serde_json::to_string_pretty(summary)
            .map_err(|e| PipelineError::Data(format!("the summary as JSON: {e}")))?;
        let mut f = self.dir.create_file("summary.json")?;
        f.write_all(json.as_bytes()).and_then(|_| f.flush()).map_err(write_err(&self.dir))?;
        Ok(self.dir.stage()?)
    }

    /// The report's plots: file name, chart, width and height in pixels.
    fn charts(&self, summary: &Summary) -> Vec<Plot> {
        let mut plots = Vec::new();
        let series = |name: &str, t: &Thinned| Series { name: name.into(), points: t.points.clone(), mark: Mark::Line };
        let p = &self.plots;
        let charts = [
            (
                "rate_error.png",
                "Angular-rate error of the accelerometric solution",
                "|ω_accel − ω_ref|, °/s",
                [(0, "against the gyros"), (1, "against the truth")],
            ),
            (
                "attitude_error.png",
                "Attitude error of the accelerometric chain",
                "attitude error, °",
                [(2, "against the gyro chain"), (3, "against the truth")],
            ),
            (
                "position_error.png",
                "Horizontal position error of the accelerometric chain",
                "horizontal error, m",
                [(4, "against the gyro chain"), (5, "against the truth")],
            ),
            (
                "vertical_error.png",
                "Vertical position error of the accelerometric chain",
                "vertical error, m",
                [(6, "against the gyro chain"), (7, "against the truth")],
            ),
        ];
        for (file, title, y_label, which) in charts {
            let s: Vec<Series> =
                which.iter().filter(|(k, _)| !p[*k].points.is_empty()).map(|(k, n)| series(n, &p[*k])).collect();
            if s.is_empty() {
                continue;
            }
            // Errors grow over decades: a log axis, where there is something
            // positive to put on it.
            let log_y = spans_decades(&s);
            let chart = Chart {
                title: title.into(),
                x_label: "time since the first sample, s".into(),
                y_label: y_label.into(),
                log_y,
                series: s,
                ..Default::default()
            };
            plots.push(Plot { file, chart, size_px: (1000, 560) });
        }
        // The accelerometric rate against the gyros: over time, zoomed on
        // the busiest seconds, and the relative error against the rate
        // with the Cramér–Rao bound (the real-array evaluation).
        if !p[12].points.is_empty() {
            let chart = Chart {
                title: "Angular rate magnitude: accelerometers alone and gyros".into(),
                x_label: "time since the first sample, s".into(),
                y_label: "|ω|, °/s".into(),
                series: vec![series("accelerometric", &p[11]), series("gyro", &p[12])],
                ..Default::default()
            };
            plots.push(Plot { file: "rate.png", chart, size_px: (1000, 560) });
        }
        if let Some((tp, window)) = self.zoom.finish().filter(|(_, w)| w.len() > 1) {
            let mut zoom = Vec::new();
            for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                let pick = |f: &dyn Fn(&ZoomPoint) -> Option<f64>| -> Vec<(f64, f64)> {
                    window.iter().filter_map(|q| f(q).map(|v| (q.t, v))).collect()
                };
                zoom.push(Series {
                    name: format!("ω{name} accelerometric"),
                    points: pick(&|q| Some(q.accel_dps[axis])),
                    mark: Mark::Line,
                });
                let gyro = pick(&|q| q.gyro_dps.map(|g| g[axis]));
                if !gyro.is_empty() {
                    zoom.push(Series { name: format!("ω{name} gyro"), points: gyro, mark: Mark::Line });
                }
            }
            let chart = Chart {
                title: format!("Angular rate around its largest magnitude ({ZOOM_S} s about t = {tp:.2} s)"),
                x_label: "time since the first sample, s".into(),
                y_label: "ω, °/s (array axes)".into(),
                series: zoom,
                ..Default::default()
            };
            plots.push(Plot { file: "rate_zoom.png", chart, size_px: (1000, 560) });
        }
        if !p[13].points.is_empty() {
            let mut s = vec![Series { name: "samples".into(), points: p[13].points.clone(), mark: Mark::Dots }];
            let bands = summary.rate_bands.as_deref().unwrap_or_default();
            let steps = |f: &dyn Fn(&BandSummary) -> Option<f64>| -> Vec<(f64, f64)> {
                bands.iter().filter_map(|b| f(b).map(|v| [(b.band_dps.0, v), (b.band_dps.1, v)])).flatten().collect()
            };
            let median = steps(&|b| b.median_rel_error);
            if !median.is_empty() {
                s.push(Series { name: "median per band".into(), points: median, mark: Mark::Line });
            }
            let crb = steps(&|b| b.median_rel_sqrt_crb_clock.or(b.median_rel_sqrt_crb));
            if !crb.is_empty() {
                s.push(Series {
                    name: "√CRB at the solver's σ (median per band)".into(),
                    points: crb,
                    mark: Mark::Line,
                });
            }
            let chart = Chart {
                title: "Relative rate error against the gyro rate".into(),
                x_label: "|ω_gyro|, °/s".into(),
                y_label: "|ω_accel − ω_gyro| / |ω_gyro|".into(),
                log_y: true,
                series: s,
                ..Default::default()
            };
            plots.push(Plot { file: "rate_error_vs_rate.png", chart, size_px: (1000, 560) });
        }
        // Attitude scored by gravity at the static poses.
        if !summary.static_poses.is_empty() {
            let poses = &summary.static_poses;
            // Finite values only: a chain that lost its attitude must not
            // cost the run its report.
            let pick = |f: &dyn Fn(&crate::PoseTilt) -> Option<f64>| -> Vec<(f64, f64)> {
                poses
                    .iter()
                    .enumerate()
                    .filter_map(|(k, p)| f(p).filter(|v| v.is_finite()).map(|v| ((k + 1) as f64, v)))
                    .collect()
            };
            let accel =
                if summary.solver == crate::SolverChoice::Fused { "fused chain" } else { "accelerometric chain" };
            let s: Vec<Series> = [(accel, pick(&|p| Some(p.accel_deg))), ("gyro chain", pick(&|p| p.gyro_deg))]
                .into_iter()
                .filter(|(_, points)| !points.is_empty())
                .map(|(name, points)| Series { name: name.into(), points, mark: Mark::Line })
                .collect();
            if !s.is_empty() {
                let chart = Chart {
                    title: "Tilt error at the static poses (attitude against the measured gravity)".into(),
                    x_label: "static pose number".into(),
                    y_label: "tilt error, °".into(),
                    log_y: spans_decades(&s),
                    series: s,
                    ..Default::default()
                };
                plots.push(Plot { file: "tilt_error.png", chart, size_px: (1000, 560) });
            }
        }
        let track: Vec<Series> = [(8, "accelerometric"), (9, "gyro-based"), (10, "truth")]
            .iter()
            .filter(|(k, _)| !p[*k].points.is_empty())
            .map(|(k, n)| series(n, &p[*k]))
            .collect();
        let chart = Chart {
            title: "Trajectory (local east/north from the start)".into(),
            x_label: "east, m".into(),
            y_label: "north, m".into(),
            series: track,
            ..Default::default()
        };
        plots.push(Plot { file: "trajectory.png", chart, size_px: (900, 800) });
        plots
    }
}

/// One PNG of the report.
struct Plot {
    file: &'static str,
    chart: Chart,
    size_px: (u32, u32),
}

/// Render `plots` into `dir`, on as many threads as there are cores (each
/// thread takes the next plot not yet started). A failed plot stops the
/// threads from starting others; the error of the first failed plot in
/// `plots`' order is returned, after every thread is joined.
fn render(dir: &StagedDir, plots: &[Plot]) -> Result<(), PipelineError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, plots.len().max(1));
    let work = || -> Option<(usize, abins_report::ReportError)> {
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            let p = plots.get(k)?;
            if let Err(e) = p.chart.write_png(&dir.path_of(p.file), p.size_px.0, p.size_px.1) {
                next.store(plots.len(), Ordering::Relaxed);
                return Some((k, e));
            }
        }
    };
    let failed = std::thread::scope(|s| {
        let helpers: Vec<_> = (1..threads).map(|_| s.spawn(work)).collect();
        let mine = work();
        let theirs = helpers.into_iter().map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        std::iter::once(mine).chain(theirs).flatten().min_by_key(|(k, _)| *k)
    });
    match failed {
        Some((_, e)) => Err(e.into()),
        None => Ok(()),
    }
}

impl Sink for ReportWriter {
    fn solved(&mut self, s: &Solved<'_>) -> Result<(), PipelineError> {
        self.add(&Row::of(s), s.sample.stamp_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every plot is written, on however many threads; a plot that cannot
    /// be drawn fails the render with an error naming it, never a panic or
    /// a silent gap.
    #[test]
    fn regress_render_writes_every_plot_and_returns_the_failed_ones_error() {
        let tmp = tempfile::tempdir().unwrap();
        let line = |name: &str, points: Vec<(f64, f64)>| Chart {
            title: name.into(),
            series: vec![Series { name: name.into(), points, mark: Mark::Line }],
            ..Default::default()
        };
        let plot = |file, chart| Plot { file, chart, size_px: (200, 120) };
        let good = |k: f64| line("good", vec![(0.0, k), (1.0, k + 1.0)]);
        let dir = StagedDir::create(&tmp.path().join("ok")).unwrap();
        let plots: Vec<Plot> = ["a.png", "b.png", "c.png", "d.png", "e.png"]
            .into_iter()
            .zip(0..)
            .map(|(f, k)| plot(f, good(k as f64)))
            .collect();
        render(&dir, &plots).unwrap();
        for p in &plots {
            let bytes = std::fs::read(dir.path_of(p.file)).unwrap();
            assert_eq!(&bytes[1..4], b"PNG", "{}", p.file);
        }

        let dir = StagedDir::create(&tmp.path().join("bad")).unwrap();
        let nan = || line("nan", vec![(0.0, f64::NAN)]);
        let plots =
            vec![plot("a.png", good(0.0)), plot("b.png", nan()), plot("c.png", good(1.0)), plot("d.png", nan())];
        match render(&dir, &plots) {
            Err(PipelineError::Plot(abins_report::ReportError::Empty { path, .. })) => {
                assert_eq!(path, dir.path_of("b.png"));
            }
            other => panic!("expected b.png's error, got {other:?}"),
        }
        assert!(dir.path_of("a.png").exists());
    }

    fn feed(w: &mut PeakWindow, rate_hz: f64, seconds: f64, magnitude: impl Fn(f64) -> f64) {
        for k in 0..(rate_hz * seconds) as usize {
            let t = k as f64 / rate_hz;
            w.push(ZoomPoint { t, accel_dps: [0.0; 3], gyro_dps: Some([magnitude(t), 0.0, 0.0]) });
        }
    }

    /// The window is the ZOOM_S seconds about the largest gyro rate, at most
    /// MAX_PLOT_POINTS points, wherever the peak falls; a peak near the end
    /// gets the part of the window the log has.
    #[test]
    fn regress_the_zoom_window_is_centred_on_the_largest_rate() {
        for (peak_s, want_span) in [(3.0, (0.5, 5.5)), (40.0, (37.5, 42.5)), (59.0, (56.5, 59.999))] {
            let mut w = PeakWindow::default();
            // 10 kHz, 60 s: a bump at `peak_s` on a slowly rising rate.
            feed(&mut w, 10_000.0, 60.0, |t| t + 500.0 * (-(t - peak_s).powi(2) * 4.0).exp());
            let (tp, win) = w.finish().unwrap();
            assert!((tp - peak_s).abs() < 0.01, "peak at {tp}, want {peak_s}");
            let (first, last) = (win[0].t, win[win.len() - 1].t);
            assert!((first - want_span.0).abs() < 0.01 && (last - want_span.1).abs() < 0.01, "{first}..{last}");
            assert!(win.len() <= MAX_PLOT_POINTS + 1, "{} points", win.len());
        }
        // Without gyros, the accelerometric rate picks the window.
        let mut w = PeakWindow::default();
        for k in 0..1000 {
            let t = k as f64 / 100.0;
            w.push(ZoomPoint { t, accel_dps: [0.0, 0.0, -(t - 7.0).abs()], gyro_dps: None });
        }
        assert_eq!(w.finish().unwrap().0, 0.0);
    }
}
