//! `abins simulate`: a truth trajectory seen through an accelerometer array
//! (and a reference gyro), written as an MCAP log with truth topics.

use super::errors::{accel_errors, gyro_errors};
use crate::simulate::{SampleTiming, SimSample, Simulation};
use abins_replay::ros2::{AccelerometerArray, Header, Imu, NavSatFix, QuaternionStamped, TwistStamped};
use abins_replay::{ChannelId, GeometryFile, McapOut};
use abins_trajectory::{Scenario, Trajectory};
use anyhow::Context;
use nalgebra::{Quaternion, Vector3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use abins_replay::names::{
    SCENARIO_METADATA, TIMING_METADATA, TRUTH_ATTITUDE_TOPIC, TRUTH_FIX_TOPIC, TRUTH_IMU_TOPIC, TRUTH_VELOCITY_TOPIC,
};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in scenario name (stationary, sine-velocity, spinning-projectile,
    /// coning, turning-vehicle, tumbling) or a scenario TOML file.
    #[arg(long)]
    pub scenario: String,
    /// Array geometry file (TOML, see fixtures/geometry/).
    #[arg(long, value_name = "FILE")]
    pub geometry: PathBuf,
    /// Output MCAP.
    #[arg(short = 'o', long = "out", value_name = "OUT.mcap")]
    pub out: PathBuf,
    /// Sample rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Accelerometer errors: ideal, mems, navigation, or a TOML file.
    #[arg(long, default_value = "mems")]
    pub errors: String,
    /// Reference gyro errors: ideal, mems, navigation, or a TOML file.
    #[arg(long, default_value = "ideal")]
    pub gyro_errors: String,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write only what a real recording would hold (the sensor topics and
    /// the reference gyro): no pose-truth topics, no embedded scenario.
    #[arg(long)]
    pub no_truth: bool,
    /// The IMUs' sample clocks (SPEC §9): `mimu4444` (clocks within ±0.3 %
    /// drawn from the seed, accelerometers 1.45 ms behind the gyros,
    /// 1500 m/s³ of jerk from a 40–100 Hz vibration) or a TOML file of `clocks`,
    /// `accel_delay_s`, `vibration_jerk_mps3`, `vibration_band_hz`.
    #[arg(long, value_name = "mimu4444|FILE")]
    pub timing: Option<String>,
}

/// The `--timing` choice for a geometry with `imus` IMUs.
pub fn load_timing(choice: &str, imus: usize, seed: u64) -> anyhow::Result<SampleTiming> {
    if imus == 0 {
        anyhow::bail!("--timing models the IMUs' sample clocks: the geometry has no IMUs");
    }
    let timing = if choice == "mimu4444" {
        SampleTiming::mimu4444_like(imus, seed)?
    } else {
        let text = abins_replay::bounded::read_text(
            Path::new(choice),
            abins_replay::bounded::MAX_CONFIG_BYTES,
            "a timing file",
        )
        .with_context(|| format!("--timing {choice}: neither `mimu4444` nor a readable timing file"))?;
        toml::from_str(&text).with_context(|| format!("{choice}: not a timing file"))?
    };
    timing.validate(imus).with_context(|| format!("--timing {choice}"))?;
    Ok(timing)
}

/// Load a scenario by name or from a TOML file.
pub fn load_scenario(name_or_path: &str) -> anyhow::Result<Scenario> {
    if let Some(s) = Scenario::named(name_or_path) {
        return Ok(s);
    }
    let text = abins_replay::bounded::read_text(
        Path::new(name_or_path),
        abins_replay::bounded::MAX_CONFIG_BYTES,
        "a scenario file",
    )
    .with_context(|| {
        format!("{name_or_path}: neither a built-in scenario ({}) nor a readable file", Scenario::names().join(", "))
    })?;
    Scenario::from_toml_str(&text).with_context(|| format!("{name_or_path}: not a valid scenario"))
}

struct Channels {
    array: Option<ChannelId<AccelerometerArray>>,
    imus: Vec<(ChannelId<Imu>, nalgebra::Matrix3<f64>, usize)>,
    truth_imu: ChannelId<Imu>,
    pose: Option<PoseTruth>,
}

struct PoseTruth {
    fix: ChannelId<NavSatFix>,
    attitude: ChannelId<QuaternionStamped>,
    velocity: ChannelId<TwistStamped>,
}

fn quat(q: &nalgebra::UnitQuaternion<f64>) -> Quaternion<f64> {
    *q.quaternion()
}

fn imu_message(time_s: f64, frame: &str, omega: Vector3<f64>, accel: Vector3<f64>) -> Imu {
    let mut m = Imu {
        header: Header::at(time_s, frame),
        angular_velocity: omega,
        linear_acceleration: accel,
        ..Default::default()
    };
    m.orientation_covariance[0] = -1.0; // no orientation estimate
    m
}

fn write_sample(out: &mut McapOut, ch: &Channels, geometry: &GeometryFile, s: &SimSample) -> anyhow::Result<()> {
    let t = s.time_s;
    let n_single = geometry.element_count();
    if let Some(c) = &ch.array {
        let msg = AccelerometerArray {
            header: Header::at(t, "array"),
            specific_force: s.readings.values_mps2[..n_single].to_vec(),
            saturated: s.readings.saturated[..n_single].to_vec(),
        };
        out.write(c, t, &msg)?;
    }
    for (j, (c, array_from_sensor, first)) in ch.imus.iter().enumerate() {
        let v = &s.readings.values_mps2;
        let accel = Vector3::new(v[*first], v[first + 1], v[first + 2]);
        // Each IMU's gyro reports the array's rate (at its own sample
        // instant, with a timing) in its own axes.
        let w_b = s.imu_gyros_b.as_ref().map_or(s.gyro.omega_ib_b, |g| g[j]);
        let omega = array_from_sensor.transpose() * w_b;
        out.write(c, t, &imu_message(t, c.topic(), omega, accel))?;
    }
    out.write(&ch.truth_imu, t, &imu_message(t, "array", s.gyro.omega_ib_b, s.truth.f_b))?;
    let Some(p) = &ch.pose else {
        return Ok(());
    };
    let fix = NavSatFix {
        header: Header::at(t, "truth"),
        latitude: s.truth.lat_rad.to_degrees(),
        longitude: s.truth.lon_rad.to_degrees(),
        altitude: s.truth.alt_m,
        ..Default::default()
    };
    out.write(&p.fix, t, &fix)?;
    out.write(&p.attitude, t, &QuaternionStamped { header: Header::at(t, "ned"), quaternion: quat(&s.truth.q_nb) })?;
    let vel = TwistStamped { header: Header::at(t, "ned"), linear: s.truth.v_n, angular: s.truth.omega_ib_b };
    out.write(&p.velocity, t, &vel)?;
    Ok(())
}

/// What to simulate.
pub struct SimulationSpec<'a> {
    pub scenario: &'a Scenario,
    pub geometry: &'a GeometryFile,
    pub accel: &'a abins_sensor_model::ErrorSpec,
    pub gyro: &'a abins_sensor_model::GyroErrorSpec,
    pub rate_hz: f64,
    pub seed: u64,
    /// Pose-truth topics and the embedded scenario.
    pub truth: bool,
    /// The IMUs' sample timing (SPEC §9), embedded as truth when `truth`.
    pub timing: Option<&'a SampleTiming>,
}

/// Simulate into `path`; returns the number of samples written.
pub fn simulate_to(spec: &SimulationSpec<'_>, path: &Path) -> anyhow::Result<u64> {
    let SimulationSpec { scenario, geometry, accel, gyro, rate_hz, seed, truth, timing } = *spec;
    let traj = Trajectory::try_new(scenario).context("scenario")?;
    let mut sim = Simulation::try_new(traj, geometry.geometry().clone(), accel, gyro, rate_hz, seed)?;
    if let Some(t) = timing {
        sim = sim.with_timing(t.clone(), seed)?;
    }
    let mut out = McapOut::create(path)?;
    let array = match geometry.array_topic() {
        Some(topic) => Some(out.channel::<AccelerometerArray>(topic)?),
        None => None,
    };
    let n_single = geometry.element_count();
    let mut imus = Vec::new();
    for (j, imu) in geometry.imus().iter().enumerate() {
        imus.push((out.channel::<Imu>(&imu.topic)?, imu.imu.array_from_sensor, n_single + 3 * j));
    }
    let ch = Channels {
        array,
        imus,
        truth_imu: out.channel(geometry.reference_gyro_topic().unwrap_or(TRUTH_IMU_TOPIC))?,
        pose: None,
    };
    let ch = if truth {
        let pose = PoseTruth {
            fix: out.channel(TRUTH_FIX_TOPIC)?,
            attitude: out.channel(TRUTH_ATTITUDE_TOPIC)?,
            velocity: out.channel(TRUTH_VELOCITY_TOPIC)?,
        };
        let mut meta = BTreeMap::new();
        meta.insert("toml".to_owned(), scenario.to_toml_string()?);
        meta.insert("rate_hz".to_owned(), rate_hz.to_string());
        meta.insert("seed".to_owned(), seed.to_string());
        out.metadata(SCENARIO_METADATA, meta)?;
        if let Some(t) = timing {
            let mut meta = BTreeMap::new();
            meta.insert("toml".to_owned(), toml::to_string(t).context("the timing as TOML")?);
            out.metadata(TIMING_METADATA, meta)?;
        }
        Channels { pose: Some(pose), ..ch }
    } else {
        ch
    };
    out.geometry(geometry)?;
    let mut n = 0;
    for s in sim {
        write_sample(&mut out, &ch, geometry, &s?)?;
        n += 1;
    }
    out.finish()?;
    Ok(n)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    // The inputs that are files: the geometry, a scenario, error or timing file.
    let named = [Some(a.scenario.as_str()), Some(a.errors.as_str()), Some(a.gyro_errors.as_str()), a.timing.as_deref()];
    let mut inputs: Vec<&Path> = named.into_iter().flatten().map(Path::new).filter(|p| p.is_file()).collect();
    inputs.push(&a.geometry);
    abins_replay::refuse_clobbering(&inputs, &[&a.out], &[])?;
    let scenario = load_scenario(&a.scenario)?;
    let geometry = GeometryFile::load(&a.geometry)?;
    let accel = accel_errors(&a.errors)?;
    let gyro = gyro_errors(&a.gyro_errors)?;
    let timing = match &a.timing {
        Some(t) => Some(load_timing(t, geometry.imus().len(), a.seed)?),
        None => None,
    };
    let spec = SimulationSpec {
        scenario: &scenario,
        geometry: &geometry,
        accel: &accel,
        gyro: &gyro,
        rate_hz: a.rate,
        seed: a.seed,
        truth: !a.no_truth,
        timing: timing.as_ref(),
    };
    let n = simulate_to(&spec, &a.out).with_context(|| format!("simulating into {}", a.out.display()))?;
    eprintln!("wrote {} ({n} array samples at {} Hz)", a.out.display(), a.rate);
    Ok(())
}
