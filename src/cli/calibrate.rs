//! `abins calibrate`: static poses found in a log → per-triad accelerometer
//! calibration (bias, scale, non-orthogonality) and gyro bias; then, from
//! the log's fast rotations, each accelerometer's position and the
//! accelerometers' delay behind the gyros → a calibration file for `abins
//! replay --calibration`.

use abins_replay::{ArrayLogReader, ArraySample, GeometryFile, ReaderOptions, save_calibration};
use abins_sensor_model::{
    ArrayKinematics, Calibration, CalibrationConfig, PositionRefinement, StaticDetectorConfig, StaticPose,
    StaticPoseDetector, calibrate,
};
use anyhow::{Context, bail};
use nalgebra::Vector3;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The log (MCAP with one sensor_msgs/Imu topic per triad).
    pub input: PathBuf,
    /// Array geometry (TOML); optional when the MCAP embeds one.
    #[arg(long, value_name = "FILE")]
    pub geometry: Option<PathBuf>,
    /// Output calibration file (TOML).
    #[arg(short = 'o', long = "out", value_name = "CALIB.toml")]
    pub out: PathBuf,
    /// Local gravity magnitude, m/s² (sets the common scale of the fit).
    #[arg(long, default_value_t = 9.81)]
    pub gravity: f64,
    /// Static-pose detection: largest gyro magnitude, deg/s.
    #[arg(long, default_value_t = 0.05f64.to_degrees())]
    pub gyro_threshold_dps: f64,
    /// Static-pose detection: largest per-axis std of the specific force in a window, m/s².
    #[arg(long, default_value_t = 0.2)]
    pub accel_std_threshold: f64,
    /// Static-pose detection: shortest pose, s.
    #[arg(long, default_value_t = 5.0)]
    pub min_pose_s: f64,
    /// Only the static calibration: no element positions or accelerometer
    /// delay from the dynamic part of the log.
    #[arg(long)]
    pub static_only: bool,
    /// Dynamic part: reading noise σ the recursive solver assumes, m/s².
    #[arg(long, default_value_t = 0.05, value_name = "MPS2")]
    pub sigma: f64,
    #[command(flatten)]
    pub tuning: crate::pipeline::RecursiveTuning,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let geometry = match &a.geometry {
        Some(g) => GeometryFile::load(g)?,
        None => abins_replay::geometry_from_mcap(&a.input)?
            .with_context(|| format!("{}: no embedded geometry; give --geometry FILE", a.input.display()))?,
    };
    let g = geometry.geometry();
    let triads = g.triads();
    if triads.is_empty() {
        bail!("{}: the geometry has no triaxial IMUs to calibrate", a.input.display());
    }
    let config = StaticDetectorConfig {
        gyro_threshold_rad_s: a.gyro_threshold_dps.to_radians(),
        accel_std_threshold_mps2: a.accel_std_threshold,
        min_duration_s: a.min_pose_s,
        ..StaticDetectorConfig::default()
    };
    let mut detector = StaticPoseDetector::try_new(config, triads.len()).context("static-pose detector")?;
    let mut reader = ArrayLogReader::open(&a.input, &geometry, ReaderOptions::for_geometry(&geometry))?;
    let mut poses = Vec::new();
    let (mut f, mut w) = (vec![Vector3::zeros(); triads.len()], vec![Vector3::zeros(); triads.len()]);
    while let Some(s) = reader.next_sample()? {
        for (t, triad) in triads.iter().enumerate() {
            let r = triad.element_range();
            f[t] = Vector3::new(s.readings_mps2[r.start], s.readings_mps2[r.start + 1], s.readings_mps2[r.start + 2]);
            // Detection uses the mean of the rotated gyros (array axes), seen
            // in each triad's axes: the eight MIMU4444 gyros' own biases reach
            // 0.048 rad/s, at the detector's threshold, while their mean's is
            // 0.02. Each gyro's own bias is averaged over the poses below.
            if let Some(gb) = s.gyro_truth_b {
                w[t] = triad.imu.array_from_sensor.transpose() * gb;
            }
        }
        let gyro = s.gyro_truth_b.map(|_| w.as_slice());
        if let Some(p) =
            detector.push(s.time_s, &f, gyro).with_context(|| format!("{}: t = {} s", a.input.display(), s.time_s))?
        {
            poses.push(p);
        }
    }
    poses.extend(detector.finish());
    // With a reference gyro topic, that gyro is the truth the biases correct;
    // otherwise each IMU's own gyro.
    if geometry.reference_gyro_topic().is_none() {
        own_gyro_means(&a.input, &geometry, &mut poses)?;
    }
    println!("{}: {} static poses", a.input.display(), poses.len());
    for (i, p) in poses.iter().enumerate() {
        println!(
            "  pose {:>2}: {:>9.3} s .. {:>9.3} s ({:.1} s, {} samples)",
            i + 1,
            p.start_s,
            p.end_s,
            p.duration_s(),
            p.samples
        );
    }
    let mut cal = calibrate(g, &poses, &CalibrationConfig { gravity_mps2: a.gravity, ..CalibrationConfig::default() })
        .with_context(|| format!("{}: calibration from {} poses", a.input.display(), poses.len()))?;
    println!("  triad  | |y| - g| RMS before, m/s2  after, m/s2   bias, m/s2");
    for (t, c) in cal.triads.iter().enumerate() {
        println!(
            "  {:>5}  {:>24.4} {:>13.5}   [{:+.4}, {:+.4}, {:+.4}]",
            t + 1,
            c.residual_rms_before_mps2,
            c.residual_rms_after_mps2,
            c.accel_bias_mps2[0],
            c.accel_bias_mps2[1],
            c.accel_bias_mps2[2]
        );
    }
    if !a.static_only {
        dynamic_refinement(&a, &geometry, &mut cal)?;
        // A refinement that went wrong (offsets beyond 5 cm, a delay beyond
        // 0.1 s) must not produce a file replay refuses: keep the static part.
        if let Err(e) = cal.validate() {
            println!("  dynamic refinement discarded ({e}); the file holds the static calibration");
            cal.accel_delay_s = None;
            cal.triads.iter_mut().for_each(|t| t.element_offsets_m = None);
        }
    }
    save_calibration(&a.out, &cal, a.input.file_name().and_then(|n| n.to_str()))?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}

/// Replace each pose's gyro statistics by those of each IMU's own gyro
/// (a second pass over the log), where the log has one gyro per IMU.
fn own_gyro_means(input: &std::path::Path, geometry: &GeometryFile, poses: &mut [StaticPose]) -> anyhow::Result<()> {
    let triads = geometry.imus().len();
    if poses.is_empty() || triads == 0 {
        return Ok(());
    }
    let mut reader = ArrayLogReader::open(input, geometry, ReaderOptions::for_geometry(geometry))?;
    let mut sums = vec![(0usize, vec![Vector3::zeros(); triads], vec![Vector3::zeros(); triads]); poses.len()];
    let mut p = 0;
    while let Some(s) = reader.next_sample()? {
        while p < poses.len() && s.time_s > poses[p].end_s {
            p += 1;
        }
        if p == poses.len() {
            break;
        }
        if s.time_s < poses[p].start_s || s.imu_gyros_rad_s.len() != triads {
            continue;
        }
        let (n, sum, sum_sq) = &mut sums[p];
        *n += 1;
        for (t, w) in s.imu_gyros_rad_s.iter().enumerate() {
            sum[t] += w;
            sum_sq[t] += w.component_mul(w);
        }
    }
    for (pose, (n, sum, sum_sq)) in poses.iter_mut().zip(&sums) {
        if *n < 2 {
            continue;
        }
        let n = *n as f64;
        for (t, stats) in pose.triads.iter_mut().enumerate() {
            let mean = sum[t] / n;
            let var = (sum_sq[t] - mean.component_mul(&mean) * n) / (n - 1.0);
            stats.mean_omega_sensor_rad_s = Some(mean);
            stats.std_omega_sensor_rad_s = Some(var.map(|v| v.max(0.0).sqrt()));
        }
    }
    Ok(())
}

/// Position updates of the dynamic refinement; each needs one run of the
/// solver over the log, and one more run measures the result and fits the
/// delay.
const POSITION_UPDATES: usize = 3;
/// Samples whose accelerometric rate is within this fraction of the gyros'
/// refine the positions.
const POSITION_GATE: f64 = 0.25;

/// The dynamic part of the calibration, on the log's samples in the rate
/// bands of the report with the gyros unsaturated: the recursive solver's
/// fixed-lag smoother runs over the calibrated readings as `abins replay
/// --solver recursive --smooth` does (gyros used for the sign at the first
/// sample only). Smoothed kinematics are the better regressors here, and
/// the delay comes out the same as with the filter (1.42 against 1.39 ms
/// on the MIMU4444 recordings). Each of the
/// first [`POSITION_UPDATES`] runs refines the elements' positions from the
/// solver's kinematics (`abins_sensor_model::refinement`); the last fits the
/// accelerometers' delay behind the gyros (`abins_angular_rate::delay`).
/// Writes both into `cal` and prints what each step gains on this log.
/// Too little motion leaves `cal` static, with a message, not an error.
fn dynamic_refinement(a: &Args, geometry: &GeometryFile, cal: &mut Calibration) -> anyhow::Result<()> {
    let g = geometry.geometry();
    let mut refined = g.clone();
    let mut updates = 0;
    for run in 0..=POSITION_UPDATES {
        let (positions, delay, used) = solver_pass(a, geometry, &refined, cal)?;
        let Some(est) = delay.estimate() else {
            println!("  dynamic refinement: not done ({} samples in the rate bands)", delay.len());
            cal.accel_delay_s = None;
            return Ok(());
        };
        let median_rel = |d: f64| {
            let mut e: Vec<f64> = used
                .iter()
                .map(|(w, eps, wg)| (abins_angular_rate::delay::align_rate(w, eps, d) - wg).norm() / wg.norm())
                .collect();
            let mid = e.len() / 2;
            *e.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let offsets = positions.solve(true);
        println!(
            "  run {run}: {} samples at 300-2000 deg/s ({} for the positions); median \
             |w_accel - w_gyro|/|w_gyro| {:.1} %, {:.1} % with the delay {:.3} ± {:.3} ms",
            est.samples,
            positions.samples(),
            100.0 * median_rel(0.0),
            100.0 * median_rel(est.delay_s),
            est.delay_s * 1e3,
            est.std_s * 1e3
        );
        cal.accel_delay_s = Some(est.delay_s);
        if run == POSITION_UPDATES {
            break;
        }
        let offsets = match offsets {
            Ok(o) => o,
            Err(e) => {
                println!("  element positions: not refined further ({e})");
                break;
            }
        };
        println!("         reading residual before this update {:.3} m/s2 RMS", offsets.residual_rms_before_mps2);
        let mut elements = refined.elements().to_vec();
        for (e, d) in elements.iter_mut().zip(&offsets.offsets_m) {
            e.position_m += d;
        }
        refined = g.with_elements(elements)?;
        updates += 1;
    }
    if updates == 0 {
        return Ok(());
    }
    // Offsets from the nominal geometry, per triad in its sensor frame.
    for (tc, triad) in cal.triads.iter_mut().zip(g.triads()) {
        let to_sensor = triad.imu.array_from_sensor.transpose();
        let mut rows = [[0.0; 3]; 3];
        for (j, i) in triad.element_range().enumerate() {
            rows[j] = (to_sensor * (refined.elements()[i].position_m - g.elements()[i].position_m)).into();
        }
        tc.element_offsets_m = Some(rows);
    }
    println!("  element offsets from the IMU position, sensor frame, mm (x, y, z accelerometer):");
    for (t, tc) in cal.triads.iter().enumerate() {
        let o = tc.element_offsets_m.expect("just set");
        let mm = |r: [f64; 3]| format!("[{:+.2}, {:+.2}, {:+.2}]", r[0] * 1e3, r[1] * 1e3, r[2] * 1e3);
        println!("  {:>5}  {}  {}  {}", t + 1, mm(o[0]), mm(o[1]), mm(o[2]));
    }
    Ok(())
}

/// One pass of the recursive estimator's fixed-lag smoother (the log is
/// all there: each sample's (ω̂, ε̂, ŵ_O) also uses the later ones) over the
/// log with `refined` positions: the position normal equations (on
/// `refined`), the delay fit, and the (ω̂, ε̂, ω_gyro) triples of the
/// samples used.
type Triples = Vec<(Vector3<f64>, Vector3<f64>, Vector3<f64>)>;
fn solver_pass(
    a: &Args,
    geometry: &GeometryFile,
    refined: &abins_sensor_model::ArrayGeometry,
    cal: &Calibration,
) -> anyhow::Result<(PositionRefinement, abins_angular_rate::delay::DelayFit, Triples)> {
    use crate::pipeline::{DEFAULT_SMOOTH_LAG_SAMPLES, RATE_BANDS_DPS, RateStage, SolverChoice, build_rate_stage};
    let g = geometry.geometry();
    let gyro_bias_b = cal.mean_gyro_bias_b(g);
    let mut reader = ArrayLogReader::open(&a.input, geometry, ReaderOptions::for_geometry(geometry))?;
    let mut positions = PositionRefinement::new(refined);
    let mut delay = abins_angular_rate::delay::DelayFit::new();
    let mut used = Vec::new();
    let mut fit = |s: &ArraySample, sol: &abins_angular_rate::RateSolution| -> anyhow::Result<()> {
        // A sample without its gyro reading steps the solver but fits nothing.
        let Some(w_gyro) = s.gyro_truth_b.map(|w| w - gyro_bias_b) else { return Ok(()) };
        let dps = w_gyro.norm().to_degrees();
        let in_bands = RATE_BANDS_DPS.iter().any(|(lo, hi)| dps >= *lo && dps < *hi);
        if let (true, false, Some(eps)) = (in_bands, s.gyro_saturated, sol.epsilon_b) {
            delay.add(&sol.omega_ib_b, &eps, &w_gyro);
            // Positions from the samples the solver got about right (the
            // gyros say which): a flipped sign or a transient is an outlier
            // that plain least squares would follow.
            if (sol.omega_ib_b - w_gyro).norm() < POSITION_GATE * w_gyro.norm() {
                let kin = ArrayKinematics { f_o_b: sol.f_o_b, omega_ib_b: sol.omega_ib_b, epsilon_b: eps };
                positions.add(&s.readings_mps2, &kin)?;
            }
            used.push((sol.omega_ib_b, eps, w_gyro));
        }
        Ok(())
    };
    let mut pending = std::collections::VecDeque::new();
    let mut drain = |stage: &mut RateStage, pending: &mut std::collections::VecDeque<ArraySample>| {
        while let Some(sol) = stage.pop() {
            let s = pending.pop_front().context("the smoother returned more solutions than samples")?;
            fit(&s, &sol)?;
        }
        anyhow::Ok(())
    };
    let (mut stage, mut last) = (None, None);
    while let Some(mut s) = reader.next_sample()? {
        cal.correct_readings(g, &mut s.readings_mps2)?;
        let stage = match &mut stage {
            Some(st) => st,
            // The sign is anchored by the first sample's gyro, as in replay.
            None => stage.insert(build_rate_stage(
                SolverChoice::Recursive,
                refined,
                a.sigma,
                s.gyro_truth_b.map(|w| w - gyro_bias_b),
                &a.tuning,
                Some(DEFAULT_SMOOTH_LAG_SAMPLES),
            )?),
        };
        // The same first interval as replay (`Chains`), which only matters
        // for the filter's first prediction.
        let dt = last.map_or(1e-3, |t| s.time_s - t);
        last = Some(s.time_s);
        stage
            .push(&s.readings_mps2, dt)
            .with_context(|| format!("{}: recursive solver at t = {} s", a.input.display(), s.time_s))?;
        pending.push_back(s);
        drain(stage, &mut pending)?;
    }
    if let Some(stage) = &mut stage {
        stage.finish().with_context(|| format!("{}: smoothing the last samples", a.input.display()))?;
        drain(stage, &mut pending)?;
    }
    Ok((positions, delay, used))
}
