//! Where a replay's results go: the output MCAP ([`McapSink`]), the report
//! directory ([`crate::ReportWriter`]), both staged and committed together
//! ([`Outputs`]), and [`replay_log`], the whole of `abins replay` on a file.

use crate::replay::{ReplaySetup, Sink, Solved};
use crate::{Log, PipelineError, Replay, ReplayConfig, ReportWriter, Summary};
use abins_calibration::Calibration;
use abins_navigation::NavState;
use abins_replay::names::CALIBRATION_METADATA;
use abins_replay::ros2::{
    Header, NavSatFix, NavSatStatus, Odometry, QuaternionStamped, RosMessage, TfMessage, TransformStamped,
    TwistStamped, Vector3Stamped,
};
use abins_replay::{ChannelId, GeometryFile, McapOut, Staged};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How the local-level outputs (odometry, `/tf`) name and orient their
/// frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrameConvention {
    /// REP 103/105: the local level frame `odom` east-north-up, the body
    /// `base_link` forward-left-up (what Foxglove and RViz show by default).
    #[default]
    Enu,
    /// The navigation's own axes: `odom_ned` north-east-down, the body
    /// `base_link_frd` forward-right-down (REP 103's suffixes).
    Ned,
}

impl FrameConvention {
    /// The local level frame's name.
    pub fn level_frame(self) -> &'static str {
        match self {
            FrameConvention::Enu => "odom",
            FrameConvention::Ned => "odom_ned",
        }
    }

    /// The body frame of `chain` (`accel`, `gyro`, `truth`, or another
    /// name).
    pub fn body_frame(self, chain: &str) -> Cow<'static, str> {
        match (self, chain) {
            (FrameConvention::Enu, "accel") => "abins_accel/base_link".into(),
            (FrameConvention::Enu, "gyro") => "abins_gyro/base_link".into(),
            (FrameConvention::Enu, "truth") => "abins_truth/base_link".into(),
            (FrameConvention::Ned, "accel") => "abins_accel/base_link_frd".into(),
            (FrameConvention::Ned, "gyro") => "abins_gyro/base_link_frd".into(),
            (FrameConvention::Ned, "truth") => "abins_truth/base_link_frd".into(),
            (FrameConvention::Enu, _) => format!("abins_{chain}/base_link").into(),
            (FrameConvention::Ned, _) => format!("abins_{chain}/base_link_frd").into(),
        }
    }

    /// A local NED vector in this convention's level axes.
    fn level(self, v_n: Vector3<f64>) -> Vector3<f64> {
        match self {
            FrameConvention::Enu => Vector3::new(v_n.y, v_n.x, -v_n.z),
            FrameConvention::Ned => v_n,
        }
    }

    /// A body (forward-right-down, the array's axes) vector in this
    /// convention's body axes.
    fn body(self, v_b: Vector3<f64>) -> Vector3<f64> {
        match self {
            FrameConvention::Enu => Vector3::new(v_b.x, -v_b.y, -v_b.z),
            FrameConvention::Ned => v_b,
        }
    }

    /// The body-to-level rotation in this convention's axes, from `q_nb`.
    fn attitude(self, q_nb: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        match self {
            FrameConvention::Enu => {
                let h = std::f64::consts::FRAC_1_SQRT_2;
                // NED -> ENU: 180° about (1, 1, 0)/√2; FLU -> FRD: 180° about x.
                let enu_from_ned = UnitQuaternion::new_unchecked(Quaternion::new(0.0, h, h, 0.0));
                let frd_from_flu = UnitQuaternion::new_unchecked(Quaternion::new(0.0, 1.0, 0.0, 0.0));
                enu_from_ned * q_nb * frd_from_flu
            }
            FrameConvention::Ned => *q_nb,
        }
    }

    /// A body-axes covariance in this convention's body axes.
    fn body_covariance(self, c: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            FrameConvention::Enu => {
                let d = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
                d * c * d
            }
            FrameConvention::Ned => *c,
        }
    }
}

/// How outputs are written (not what is estimated).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputOptions {
    /// Frames of the odometry and `/tf` topics.
    pub frame_convention: FrameConvention,
    /// Write at most this many samples per second of log time to the MCAP
    /// and the report's time series (every sample still counts in the
    /// statistics). `None`: every sample.
    pub output_rate_hz: Option<f64>,
    /// At most this many samples per second of log time on the topics
    /// for a map or 3D view: `/tf`, the odometry and the NavSatFix
    /// position (at every sample they were 80 % of the bytes). `None`:
    /// every sample written at all.
    pub display_rate_hz: Option<f64>,
}

/// The default [`OutputOptions::display_rate_hz`]: above a screen's frame
/// rate, and what ROS odometry publishers typically offer.
pub const DEFAULT_DISPLAY_RATE_HZ: f64 = 100.0;

impl Default for OutputOptions {
    fn default() -> Self {
        OutputOptions {
            frame_convention: FrameConvention::default(),
            output_rate_hz: None,
            display_rate_hz: Some(DEFAULT_DISPLAY_RATE_HZ),
        }
    }
}

impl OutputOptions {
    /// `Err` naming a bad setting.
    pub fn validate(&self) -> Result<(), PipelineError> {
        for (flag, rate) in [("--output-rate", self.output_rate_hz), ("--display-rate", self.display_rate_hz)] {
            match rate {
                Some(r) if !(r > 0.0 && r.is_finite()) => {
                    return Err(PipelineError::Config(format!("{flag} must be a positive rate in Hz, got {r}")));
                }
                _ => {}
            }
        }
        Ok(())
    }
}

/// `--output-rate`: which samples an output writes (the first, then each
/// at least `1/rate` of log time after the last written).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Thinning {
    period_ns: Option<f64>,
    last_ns: Option<i64>,
}

impl Thinning {
    pub(crate) fn new(rate_hz: Option<f64>) -> Self {
        Thinning { period_ns: rate_hz.map(|r| 1e9 / r), last_ns: None }
    }

    /// Whether the sample stamped `ns` is written (and if so, remember it).
    pub(crate) fn due(&mut self, ns: i64) -> bool {
        let due = match (self.period_ns, self.last_ns) {
            (Some(period), Some(last)) => (ns - last) as f64 >= period,
            _ => true,
        };
        if due {
            self.last_ns = Some(ns);
        }
        due
    }
}

/// A covariance entry that says "not estimated" (`-1` on the diagonal, as
/// sensor_msgs does for its covariances).
const NOT_ESTIMATED: f64 = -1.0;

/// A 6×6 row-major covariance: `linear` in the first block (or not
/// estimated), `angular` in the last.
fn covariance6(linear: Option<&Matrix3<f64>>, angular: Option<&Matrix3<f64>>) -> [f64; 36] {
    let mut c = [0.0; 36];
    for (block, m) in [(0, linear), (3, angular)] {
        for i in 0..3 {
            match m {
                Some(m) => (0..3).for_each(|j| c[(block + i) * 6 + block + j] = m[(i, j)]),
                None => c[(block + i) * 6 + block + i] = NOT_ESTIMATED,
            }
        }
    }
    c
}

/// One chain's topics.
struct ChainTopics {
    /// The chain's body frame in `/tf` and its odometry.
    body_frame: Cow<'static, str>,
    attitude: ChannelId<QuaternionStamped>,
    fix: ChannelId<NavSatFix>,
    velocity: ChannelId<TwistStamped>,
    rate: ChannelId<Vector3Stamped>,
    odometry: ChannelId<Odometry>,
}

impl ChainTopics {
    fn create(mcap: &mut McapOut, name: &str, frames: FrameConvention) -> Result<Self, PipelineError> {
        let t = |what: &str| format!("/abins/{name}/{what}");
        Ok(ChainTopics {
            body_frame: frames.body_frame(name),
            attitude: mcap.channel(&t("attitude"))?,
            fix: mcap.channel(&t("navsat"))?,
            velocity: mcap.channel(&t("velocity"))?,
            rate: mcap.channel(&t("angular_velocity"))?,
            odometry: mcap.channel(&t("odometry"))?,
        })
    }
}

/// The output MCAP: per chain (accelerometric and gyro-based) the body
/// rate, attitude, position, velocity and odometry, `/tf` with both
/// chains' bodies (and the truth's) in a local level frame, the specific
/// force, and the chains' differences; each stamped exactly as its input
/// sample (integer nanoseconds). Units and frames per topic: the table in
/// the workspace README ("Replaying an accelerometer-array log").
pub struct McapSink {
    mcap: McapOut,
    options: OutputOptions,
    accel: ChainTopics,
    gyro: ChainTopics,
    force: ChannelId<Vector3Stamped>,
    tf: ChannelId<TfMessage>,
    err_rate: ChannelId<Vector3Stamped>,
    err_attitude: ChannelId<Vector3Stamped>,
    err_position: ChannelId<Vector3Stamped>,
    /// The level frame's origin: the first sample's state.
    origin: Option<NavState>,
    thinning: Thinning,
    /// Which of the written samples also go to `/tf` and the odometry.
    display: Thinning,
    /// The truth's body frame in `/tf`.
    truth_frame: Cow<'static, str>,
}

impl McapSink {
    /// Stage `path` (it appears on [`Self::stage`] and commit) with
    /// `geometry` and, where there is one, the `calibration` applied
    /// embedded (together, the calibrated geometry).
    pub fn create(
        path: &Path,
        geometry: &GeometryFile,
        calibration: Option<&Calibration>,
        options: OutputOptions,
    ) -> Result<Self, PipelineError> {
        options.validate()?;
        let mut mcap = McapOut::create(path)?;
        mcap.geometry(geometry)?;
        if let Some(c) = calibration {
            let text = abins_calibration::calibration_text(c, None)
                .map_err(|e| PipelineError::Data(format!("the calibration as TOML: {e}")))?;
            mcap.metadata(CALIBRATION_METADATA, BTreeMap::from([("toml".to_owned(), text)]))?;
        }
        Ok(McapSink {
            tf: mcap.channel("/tf")?,
            accel: ChainTopics::create(&mut mcap, "accel", options.frame_convention)?,
            gyro: ChainTopics::create(&mut mcap, "gyro", options.frame_convention)?,
            force: mcap.channel("/abins/accel/specific_force")?,
            err_rate: mcap.channel("/abins/error/angular_velocity")?,
            err_attitude: mcap.channel("/abins/error/attitude")?,
            err_position: mcap.channel("/abins/error/position")?,
            mcap,
            options,
            origin: None,
            thinning: Thinning::new(options.output_rate_hz),
            display: Thinning::new(options.display_rate_hz),
            truth_frame: options.frame_convention.body_frame("truth"),
        })
    }

    /// Finish the file under its temporary name.
    pub fn stage(self) -> Result<Staged, PipelineError> {
        Ok(self.mcap.stage()?)
    }
}

/// Write one chain's state at `ns` to its topics, and with `display` its
/// position (NavSatFix) and odometry, returning its transform for `/tf`. `origin` is the level
/// frame's origin (set by the first call).
#[allow(clippy::too_many_arguments)]
fn write_chain(
    mcap: &mut McapOut,
    topics: &ChainTopics,
    (options, origin): (&OutputOptions, &mut Option<NavState>),
    ns: i64,
    s: &NavState,
    omega_b: Vector3<f64>,
    omega_cov: Option<&Matrix3<f64>>,
    display: bool,
) -> Result<Option<TransformStamped>, PipelineError> {
    let fc = options.frame_convention;
    let q = QuaternionStamped { header: header_ns(ns, "ned")?, quaternion: *s.q_nb.quaternion() };
    let twist = TwistStamped { header: header_ns(ns, "ned")?, linear: s.v_n, angular: Vector3::zeros() };
    let origin = *origin.get_or_insert(*s);
    put(mcap, &topics.attitude, ns, &q)?;
    put(mcap, &topics.velocity, ns, &twist)?;
    put(mcap, &topics.rate, ns, &vec3(ns, "array", omega_b)?)?;
    if !display {
        return Ok(None);
    }
    // NavSatFix has no status for dead reckoning: NO_FIX says that no
    // satellite fix stands behind the position.
    let fix = NavSatFix {
        header: header_ns(ns, "wgs84")?,
        status: NavSatStatus { status: NavSatStatus::STATUS_NO_FIX, service: 0 },
        latitude: s.lat_rad.to_degrees(),
        longitude: s.lon_rad.to_degrees(),
        altitude: s.alt_m,
        ..Default::default()
    };
    put(mcap, &topics.fix, ns, &fix)?;
    let d = s.difference(&origin);
    let position = fc.level(Vector3::new(d.north_m, d.east_m, d.down_m));
    let attitude = fc.attitude(&s.q_nb);
    let body = &topics.body_frame;
    let odometry = Odometry {
        header: header_ns(ns, fc.level_frame())?,
        child_frame_id: body.clone(),
        position,
        orientation: *attitude.quaternion(),
        pose_covariance: covariance6(None, None),
        linear: fc.body(s.q_nb.inverse() * s.v_n),
        angular: fc.body(omega_b),
        twist_covariance: covariance6(None, omega_cov.map(|c| fc.body_covariance(c)).as_ref()),
    };
    put(mcap, &topics.odometry, ns, &odometry)?;
    Ok(Some(TransformStamped {
        header: odometry.header,
        child_frame_id: body.clone(),
        translation: position,
        rotation: *attitude.quaternion(),
    }))
}

/// Write `msg` with log time `stamp_ns` (refused before 1970).
fn put<M: RosMessage>(mcap: &mut McapOut, channel: &ChannelId<M>, stamp_ns: i64, msg: &M) -> Result<(), PipelineError> {
    let log_time = u64::try_from(stamp_ns).map_err(|_| {
        PipelineError::Data(format!("stamp {stamp_ns} ns is before 1970: an MCAP log time cannot hold it"))
    })?;
    Ok(mcap.write_ns(channel, log_time, msg)?)
}

/// A navigation solution alone as MCAP (`abins strapdown -o NAV.mcap`): the
/// chain's attitude, position, velocity, body rate and odometry, and `/tf`,
/// with the same topics, frames and units as the gyro chain of a replay.
pub struct NavMcapWriter {
    mcap: McapOut,
    options: OutputOptions,
    chain: ChainTopics,
    tf: ChannelId<TfMessage>,
    origin: Option<NavState>,
    thinning: Thinning,
    display: Thinning,
}

impl NavMcapWriter {
    /// Stage `path`; the chain's topics are `/abins/{chain}/...`.
    pub fn create(path: &Path, chain: &'static str, options: OutputOptions) -> Result<Self, PipelineError> {
        options.validate()?;
        let mut mcap = McapOut::create(path)?;
        Ok(NavMcapWriter {
            tf: mcap.channel("/tf")?,
            chain: ChainTopics::create(&mut mcap, chain, options.frame_convention)?,
            mcap,
            options,
            origin: None,
            thinning: Thinning::new(options.output_rate_hz),
            display: Thinning::new(options.display_rate_hz),
        })
    }

    /// One state, stamped `stamp_ns`, with the body rate it was integrated
    /// from (rad/s, body axes).
    pub fn write(&mut self, stamp_ns: i64, s: &NavState, omega_b: Vector3<f64>) -> Result<(), PipelineError> {
        if !self.thinning.due(stamp_ns) {
            return Ok(());
        }
        let display = self.display.due(stamp_ns);
        let chain = (&self.options, &mut self.origin);
        if let Some(t) = write_chain(&mut self.mcap, &self.chain, chain, stamp_ns, s, omega_b, None, display)? {
            put(&mut self.mcap, &self.tf, stamp_ns, &TfMessage { transforms: vec![t] })?;
        }
        Ok(())
    }

    /// Finish and commit the file.
    pub fn finish(self) -> Result<(), PipelineError> {
        Ok(self.mcap.stage()?.commit()?)
    }
}

impl Sink for McapSink {
    fn solved(&mut self, s: &Solved<'_>) -> Result<(), PipelineError> {
        let ns = s.sample.stamp_ns;
        if !self.thinning.due(ns) {
            return Ok(());
        }
        let display = self.display.due(ns);
        let step = s.step;
        let w = step.solution.omega_ib_b;
        let mut tf = TfMessage::default();
        let cov = Some(&step.solution.quality.omega_cov);
        let chain = (&self.options, &mut self.origin);
        tf.transforms.extend(write_chain(&mut self.mcap, &self.accel, chain, ns, &step.accel, w, cov, display)?);
        put(&mut self.mcap, &self.force, ns, &vec3(ns, "array", step.solution.f_o_b)?)?;
        if let (Some(g), Some(wg), Some(d)) = (&step.gyro, s.sample.gyro_b_rad_s, s.accel_vs_gyro) {
            let chain = (&self.options, &mut self.origin);
            tf.transforms.extend(write_chain(&mut self.mcap, &self.gyro, chain, ns, g, wg, None, display)?);
            put(&mut self.mcap, &self.err_rate, ns, &vec3(ns, "array", w - wg)?)?;
            put(&mut self.mcap, &self.err_attitude, ns, &vec3(ns, "ned", d.attitude_n_rad)?)?;
            let dp = Vector3::new(d.north_m, d.east_m, d.down_m);
            put(&mut self.mcap, &self.err_position, ns, &vec3(ns, "ned", dp)?)?;
        }
        if !display {
            return Ok(());
        }
        if let (Some(t), Some(origin)) = (s.truth, self.origin) {
            let fc = self.options.frame_convention;
            let tn = t.nav_state();
            let d = tn.difference(&origin);
            tf.transforms.push(TransformStamped {
                header: header_ns(ns, fc.level_frame())?,
                child_frame_id: self.truth_frame.clone(),
                translation: fc.level(Vector3::new(d.north_m, d.east_m, d.down_m)),
                rotation: *fc.attitude(&tn.q_nb).quaternion(),
            });
        }
        put(&mut self.mcap, &self.tf, ns, &tf)
    }
}

/// A header stamped `ns` exactly.
fn header_ns(ns: i64, frame: &'static str) -> Result<Header, PipelineError> {
    let stamp = abins_replay::ros2::Time::from_nanos(ns).ok_or_else(|| {
        PipelineError::Data(format!("stamp {ns} ns does not fit builtin_interfaces/Time (int32 seconds)"))
    })?;
    Ok(Header { stamp, frame_id: frame.into() })
}

fn vec3(ns: i64, frame: &'static str, v: Vector3<f64>) -> Result<Vector3Stamped, PipelineError> {
    Ok(Vector3Stamped { header: header_ns(ns, frame)?, vector: v })
}

/// The output MCAP and the report directory of one run, each optional:
/// staged as they are written, and on [`Outputs::commit`] they appear
/// together; on an error before that, none of them does.
#[derive(Default)]
pub struct Outputs {
    /// The output MCAP.
    pub mcap: Option<McapSink>,
    /// The report directory.
    pub report: Option<ReportWriter>,
}

impl Outputs {
    /// Stage the MCAP at `mcap` and the report at `report`, where given.
    pub fn create(
        mcap: Option<&Path>,
        report: Option<&Path>,
        geometry: &GeometryFile,
        calibration: Option<&Calibration>,
        options: OutputOptions,
    ) -> Result<Self, PipelineError> {
        options.validate()?;
        Ok(Outputs {
            mcap: mcap.map(|p| McapSink::create(p, geometry, calibration, options)).transpose()?,
            report: report.map(|d| ReportWriter::create(d, options.output_rate_hz)).transpose()?,
        })
    }

    /// Write the report's summary and plots, then make every output appear.
    pub fn commit(self, summary: &Summary) -> Result<(), PipelineError> {
        // The report first: its plots render while the MCAP's writer thread
        // compresses the chunks already queued (up to four; the open one is
        // sent when the MCAP is staged).
        let report = self.report.map(|r| r.finish(summary)).transpose()?;
        let mcap = self.mcap.map(McapSink::stage).transpose()?;
        Ok(abins_replay::commit_all(mcap.into_iter().chain(report).collect())?)
    }
}

impl Sink for Outputs {
    fn solved(&mut self, s: &Solved<'_>) -> Result<(), PipelineError> {
        if let Some(m) = &mut self.mcap {
            m.solved(s)?;
        }
        if let Some(r) = &mut self.report {
            r.solved(s)?;
        }
        Ok(())
    }
}

/// Paths of what [`replay_log`] reads besides the log, and writes.
#[derive(Debug, Clone, Default)]
pub struct ReplayFiles {
    /// The log (`.mcap`, else CSV).
    pub input: PathBuf,
    /// Geometry TOML; `None`: the MCAP's embedded one.
    pub geometry: Option<PathBuf>,
    /// Calibration file from `abins calibrate`.
    pub calibration: Option<PathBuf>,
    /// Output MCAP.
    pub out: Option<PathBuf>,
    /// Report directory.
    pub report: Option<PathBuf>,
    /// How the outputs are written.
    pub output: OutputOptions,
}

impl ReplayFiles {
    /// The log at `input`, with the geometry at `geometry` or its own.
    pub fn open_log(&self) -> Result<Log, PipelineError> {
        Log::open(&self.input, self.geometry.as_deref())
    }
}

/// Mean specific force of an array of IMUs over the first `seconds` of the
/// log `files` names (calibrated with its calibration file, if any), m/s²,
/// array axes: the mean over samples of the mean triad vector, what
/// levelling at rest needs (`abins replay --level`).
pub fn mean_array_specific_force(files: &ReplayFiles, seconds: f64) -> Result<Vector3<f64>, PipelineError> {
    crate::initial::check_level_seconds(seconds)?;
    let Log { path, geometry, mut reader, .. } = files.open_log()?;
    let g = geometry.geometry();
    if g.triads().is_empty() {
        return Err(PipelineError::Config(format!(
            "{}: levelling (--level) averages the IMUs' triads, and the geometry has none",
            path.display()
        )));
    }
    let calibration = match &files.calibration {
        Some(p) => Some(abins_calibration::load_calibration(p, g.triads().len())?),
        None => None,
    };
    let mut s = abins_sensor_model::ArraySample::default();
    let mut triads = vec![Vector3::zeros(); g.triads().len()];
    let (mut sum, mut n, mut t0) = (Vector3::zeros(), 0usize, None);
    use abins_sensor_model::SampleSource;
    while reader.next_into(&mut s).map_err(PipelineError::from)? {
        if s.time_s - *t0.get_or_insert(s.time_s) > seconds {
            break;
        }
        if let Some(c) = &calibration {
            c.correct_readings(g, &mut s.readings_mps2)
                .map_err(PipelineError::sensor(|| "applying the calibration"))?;
        }
        g.triad_vectors(&s.readings_mps2, &mut triads).map_err(PipelineError::sensor(|| "levelling"))?;
        sum += triads.iter().sum::<Vector3<f64>>() / triads.len() as f64;
        n += 1;
    }
    if n == 0 {
        return Err(PipelineError::Data(format!("{}: no samples to level from", path.display())));
    }
    Ok(sum / n as f64)
}

/// `abins replay` as a function: replay `log` (opened from `files`, see
/// [`ReplayFiles::open_log`]) with the calibration `files` names through
/// both chains into the outputs, and commit them with the summary.
/// `initial`: the initial state, or `None` for a simulated log's truth.
/// `extra_inputs`: further files the outputs must not overwrite.
pub fn replay_log(
    config: &ReplayConfig,
    files: &ReplayFiles,
    log: Log,
    initial: Option<NavState>,
    extra_inputs: &[&Path],
    progress: impl FnMut(u64),
) -> Result<Summary, PipelineError> {
    replay_log_into(config, files, log, initial, extra_inputs, progress, &mut ())
}

/// [`replay_log`], every solved sample also handed to `sink` (after the
/// outputs have it): how the Python bindings collect the time series.
pub fn replay_log_into(
    config: &ReplayConfig,
    files: &ReplayFiles,
    log: Log,
    initial: Option<NavState>,
    extra_inputs: &[&Path],
    progress: impl FnMut(u64),
    sink: &mut dyn Sink,
) -> Result<Summary, PipelineError> {
    config.validate()?;
    // Before anything is opened for writing: no output may be an input.
    let mut inputs: Vec<&Path> = [Some(&files.input), files.geometry.as_ref(), files.calibration.as_ref()]
        .into_iter()
        .flatten()
        .map(PathBuf::as_path)
        .collect();
    inputs.extend_from_slice(extra_inputs);
    abins_replay::refuse_clobbering(&inputs, files.out.as_deref().as_slice(), files.report.as_deref().as_slice())?;
    let Log { path, geometry, truth, timing, reader, .. } = log;
    let calibration: Option<Calibration> = match &files.calibration {
        Some(p) => Some(abins_calibration::load_calibration(p, geometry.geometry().triads().len())?),
        None => None,
    };
    let name = path.display().to_string();
    let setup = ReplaySetup {
        name: name.clone(),
        geometry: geometry.geometry().clone(),
        calibration,
        truth,
        timing,
        initial,
        gyro_range_rad_s: geometry.gyro_range_rad_s(),
    };
    let mut outputs = Outputs::create(
        files.out.as_deref(),
        files.report.as_deref(),
        &geometry,
        setup.calibration.as_ref(),
        files.output,
    )?;
    let replay = Replay::new(config, setup)?;
    let mut both = |s: &crate::Solved<'_>| {
        outputs.solved(s)?;
        sink.solved(s)
    };
    let mut ahead = crate::read_ahead::samples_ahead("log-reader", reader)
        .map_err(|e| PipelineError::Data(format!("starting the log reading thread: {e}")))?;
    let mut summary = replay.run(&mut ahead, &mut both, progress)?;
    let stats = ahead.into_source().and_then(|reader| reader.stats());
    if summary.samples_read < 2 {
        let why = stats.map(|st| format!(" (skipped: {:?})", st.skipped)).unwrap_or_default();
        return Err(PipelineError::Data(format!(
            "{name}: only {} usable array sample: nothing to integrate{why}",
            summary.samples_read
        )));
    }
    if let Some(st) = &stats {
        let skipped: u64 = st.skipped.values().sum();
        if skipped as f64 > 1e-3 * st.messages_read.max(1) as f64 {
            summary.warnings.push(format!(
                "{name}: {skipped} of {} messages or samples skipped ({:.2} %): {:?}",
                st.messages_read,
                100.0 * skipped as f64 / st.messages_read.max(1) as f64,
                st.skipped
            ));
        }
    }
    summary.reader = stats;
    outputs.commit(&summary)?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// REP 103: a body heading north, level, is in ENU a base_link whose x
    /// (forward) points north = ENU y, y (left) west = −x, z up; and the
    /// NED/FRD convention leaves everything as it is.
    #[test]
    fn enu_frames_follow_rep_103() {
        let fc = FrameConvention::Enu;
        let q = fc.attitude(&UnitQuaternion::identity());
        for (flu, enu) in [(Vector3::x(), Vector3::y()), (Vector3::y(), -Vector3::x()), (Vector3::z(), Vector3::z())] {
            assert!((q * flu - enu).norm() < 1e-15, "{flu:?} -> {:?}", q * flu);
        }
        // Heading east (90° about down): forward = ENU x.
        let q_nb = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        assert!((fc.attitude(&q_nb) * Vector3::x() - Vector3::x()).norm() < 1e-15);
        // A body vector and its rotation agree: q_enu_flu · body(v) = level(q_nb · v).
        let q_nb = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let v = Vector3::new(0.4, -1.2, 2.0);
        assert!((fc.attitude(&q_nb) * fc.body(v) - fc.level(q_nb * v)).norm() < 1e-14);
        assert_eq!(fc.level(Vector3::new(1.0, 2.0, 3.0)), Vector3::new(2.0, 1.0, -3.0));
        let ned = FrameConvention::Ned;
        assert_eq!(ned.attitude(&q_nb), q_nb);
        assert_eq!((ned.level_frame(), &*ned.body_frame("gyro")), ("odom_ned", "abins_gyro/base_link_frd"));
        assert_eq!(fc.body_frame("other"), "abins_other/base_link");
        assert_eq!(ned.body_frame("other"), "abins_other/base_link_frd");
        // Covariance: the y and z signs flip, the variances stay.
        let c = Matrix3::new(1.0, 0.1, 0.2, 0.1, 2.0, 0.3, 0.2, 0.3, 3.0);
        let f = fc.body_covariance(&c);
        assert_eq!((f[(0, 1)], f[(0, 2)], f[(1, 2)], f[(2, 2)]), (-0.1, -0.2, 0.3, 3.0));
        // 6×6: linear block not estimated, angular block as given.
        let six = covariance6(None, Some(&c));
        assert_eq!((six[0], six[7], six[14], six[21], six[22], six[35]), (-1.0, -1.0, -1.0, 1.0, 0.1, 3.0));
    }
}
