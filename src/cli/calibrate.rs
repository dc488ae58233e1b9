//! `abins calibrate`: static poses found in a log → per-triad accelerometer
//! calibration (bias, scale, non-orthogonality) and gyro bias → a
//! calibration file for `abins replay --calibration`.

use abins_replay::{ArrayLogReader, GeometryFile, ReaderOptions, save_calibration};
use abins_sensor_model::{CalibrationConfig, StaticDetectorConfig, StaticPose, StaticPoseDetector, calibrate};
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
    let cal = calibrate(g, &poses, &CalibrationConfig { gravity_mps2: a.gravity, ..CalibrationConfig::default() })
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
