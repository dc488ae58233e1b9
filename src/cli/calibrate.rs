//! `abins calibrate`: static poses found in a log → per-triad accelerometer
//! calibration (bias, scale, non-orthogonality) and gyro bias → a
//! calibration file for `abins replay --calibration`.

use abins_replay::{ArrayLogReader, GeometryFile, ReaderOptions, save_calibration};
use abins_sensor_model::{
    Calibration, CalibrationConfig, StaticDetectorConfig, StaticPose, StaticPoseDetector, calibrate,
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
    /// Do not estimate the accelerometer-to-gyro delay from the dynamic part.
    #[arg(long)]
    pub no_delay: bool,
    /// Delay estimation: reading noise σ the recursive solver assumes, m/s².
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
    own_gyro_means(&a.input, &geometry, &mut poses)?;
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
    if !a.no_delay {
        cal.accel_delay_s = accel_delay(&a, &geometry, &cal)?;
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

/// Estimate the accelerometers' delay behind the gyros (see
/// `abins_angular_rate::delay`) on the log's dynamic part: the recursive
/// solver runs over the calibrated readings exactly as `abins replay
/// --solver recursive` would (gyros used for the sign at the first sample
/// only), and its ω̂, ε̂ are compared with the calibrated gyro mean on the
/// samples in the rate bands of the report, gyros unsaturated. Prints the
/// estimate and what it gains on this log; `None` without enough motion.
fn accel_delay(a: &Args, geometry: &GeometryFile, cal: &Calibration) -> anyhow::Result<Option<f64>> {
    use crate::pipeline::{RATE_BANDS_DPS, SolverChoice, build_solver};
    let g = geometry.geometry();
    let mut solver = build_solver(SolverChoice::Recursive, g, a.sigma, None, &a.tuning)?;
    let gyro_bias_b = cal.mean_gyro_bias_b(g);
    let mut reader = ArrayLogReader::open(&a.input, geometry, ReaderOptions::for_geometry(geometry))?;
    let mut fit = abins_angular_rate::delay::DelayFit::new();
    let mut used = Vec::new();
    let (mut last, mut anchored) = (None, false);
    while let Some(mut s) = reader.next_sample()? {
        let Some(w_gyro) = s.gyro_truth_b.map(|w| w - gyro_bias_b) else { return Ok(None) };
        cal.correct_readings(g, &mut s.readings_mps2)?;
        if !anchored {
            solver.set_rate_prior(w_gyro);
            anchored = true;
        }
        let dt = last.map_or(0.016, |t| s.time_s - t);
        last = Some(s.time_s);
        let sol = solver
            .step(&s.readings_mps2, dt)
            .with_context(|| format!("{}: recursive solver at t = {} s", a.input.display(), s.time_s))?;
        let dps = w_gyro.norm().to_degrees();
        let in_bands = RATE_BANDS_DPS.iter().any(|(lo, hi)| dps >= *lo && dps < *hi);
        if let (true, false, Some(eps)) = (in_bands, s.gyro_saturated, sol.epsilon_b) {
            fit.add(&sol.omega_ib_b, &eps, &w_gyro);
            used.push((sol.omega_ib_b, eps, w_gyro));
        }
    }
    let Some(est) = fit.estimate() else {
        println!("  accelerometer delay: not estimated ({} samples in the rate bands)", fit.len());
        return Ok(None);
    };
    let median_rel = |d: f64| {
        let mut e: Vec<f64> = used
            .iter()
            .map(|(w, eps, wg)| (abins_angular_rate::delay::align_rate(w, eps, d) - wg).norm() / wg.norm())
            .collect();
        let mid = e.len() / 2;
        *e.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    println!(
        "  accelerometer delay behind the gyros: {:.3} ± {:.3} ms ({} samples at 300-2000 deg/s); \
         median |w_accel - w_gyro|/|w_gyro| on this log {:.1} % -> {:.1} % aligned",
        est.delay_s * 1e3,
        est.std_s * 1e3,
        est.samples,
        100.0 * median_rel(0.0),
        100.0 * median_rel(est.delay_s)
    );
    Ok(Some(est.delay_s))
}
