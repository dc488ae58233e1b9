//! The streaming replay through its public API, on simulated sources (no
//! files): every sample reaches the sink once and in order whatever holds
//! samples back (the smoother, the clock stage); with ideal sensors the
//! accelerometric chain follows the analytic truth; settings resolve in the
//! documented order; gaps are counted and refused beyond the limit.

use abins_calibration::{Calibration, ClockCalibration, EstimatorSettings};
use abins_pipeline::replay::EstimatorUsed;
use abins_pipeline::{PipelineError, Replay, ReplayConfig, ReplaySetup, Solved, SolverChoice, Summary};
use abins_sensor_model::{ArrayGeometry, ArraySample, SampleSource};
use abins_simulation::{ErrorSpec, GyroErrorSpec, Simulation, mimu4444_like_timing};
use abins_trajectory::{Scenario, Trajectory};

fn tumbling(duration_s: f64) -> Trajectory {
    let scenario = Scenario::from_toml_str(&format!("kind = \"tumbling\"\nduration_s = {duration_s}")).unwrap();
    Trajectory::try_new(&scenario).unwrap()
}

fn ideal(geometry: &ArrayGeometry, duration_s: f64, rate_hz: f64) -> Simulation {
    Simulation::try_new(
        tumbling(duration_s),
        geometry.clone(),
        &ErrorSpec::ideal(),
        &GyroErrorSpec::ideal(),
        rate_hz,
        1,
    )
    .unwrap()
}

fn setup(geometry: &ArrayGeometry, truth: Trajectory, calibration: Option<Calibration>) -> ReplaySetup {
    ReplaySetup {
        name: "simulated".into(),
        geometry: geometry.clone(),
        calibration,
        truth: Some(truth),
        timing: None,
        initial: None,
        gyro_range_rad_s: None,
    }
}

/// Runs `source` and checks the drain: one call per sample, stamps
/// increasing, the sink's count equal to the samples read.
fn run_checked(replay: Replay, source: &mut impl SampleSource) -> Summary {
    let mut stamps = Vec::new();
    let mut sink = |s: &Solved<'_>| -> Result<(), PipelineError> {
        stamps.push(s.sample.stamp_ns);
        Ok(())
    };
    let summary = replay.run(source, &mut sink, |_| {}).unwrap();
    assert_eq!(stamps.len() as u64, summary.samples_read);
    assert!(stamps.windows(2).all(|w| w[0] < w[1]), "samples out of order");
    summary
}

#[test]
fn every_sample_reaches_the_sink_in_order_for_each_rate_stage() {
    let geometry = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    for (solver, lag) in
        [(SolverChoice::Lsq, None), (SolverChoice::Recursive, None), (SolverChoice::Recursive, Some(7))]
    {
        let config = ReplayConfig {
            solver: Some(solver),
            smooth: Some(lag.is_some()),
            smooth_lag_samples: lag,
            ..ReplayConfig::default()
        };
        let mut sim = ideal(&geometry, 2.0, 200.0);
        let expected = sim.len() as u64;
        let replay = Replay::new(&config, setup(&geometry, tumbling(2.0), None)).unwrap();
        let summary = run_checked(replay, &mut sim);
        assert_eq!(summary.samples_read, expected, "{solver:?} {lag:?}");
        assert_eq!(summary.smoother_lag_samples, lag);
    }
}

/// Ideal sensors: the accelerometric rate is the analytic one to the
/// solver's numerical precision, and both chains stay on the truth.
#[test]
fn val_ideal_sensors_reproduce_the_analytic_rate() {
    let geometry = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    let config = ReplayConfig { solver: Some(SolverChoice::Lsq), ..ReplayConfig::default() };
    let mut sim = ideal(&geometry, 3.0, 500.0);
    let replay = Replay::new(&config, setup(&geometry, tumbling(3.0), None)).unwrap();
    let summary = run_checked(replay, &mut sim);
    let vs_truth = summary.comparison.accel_vs_truth.unwrap();
    assert!(vs_truth.rate_dps.max < 1e-6, "{:?}", vs_truth.rate_dps);
    assert!(vs_truth.attitude_deg.max < 1e-3, "{:?}", vs_truth.attitude_deg);
    let gyro = summary.comparison.gyro_vs_truth.unwrap();
    assert!(gyro.rate_dps.max < 1e-9, "{:?}", gyro.rate_dps);
}

/// The clock stage holds samples for a second in batch mode and releases
/// them with ages; none is lost, and the ages are scored against the
/// simulated timing.
#[test]
fn the_clock_stage_holds_and_releases_every_sample() {
    let geometry = ArrayGeometry::mimu4444().unwrap();
    let timing = mimu4444_like_timing(8, 5).unwrap();
    let rate_hz = 62.5;
    let mut sim =
        Simulation::try_new(tumbling(20.0), geometry.clone(), &ErrorSpec::ideal(), &GyroErrorSpec::ideal(), rate_hz, 2)
            .unwrap()
            .with_timing(timing.clone(), 2)
            .unwrap();
    let mut calibration = Calibration::identity(8);
    calibration.clock = Some(ClockCalibration {
        reference_epoch_s: 0.0,
        readout_period_s: 1.0 / rate_hz,
        disagreement_explained: 1.0,
        chips: timing.clocks.clone(),
    });
    let mut s = setup(&geometry, tumbling(20.0), Some(calibration));
    s.timing = Some(timing);
    let config = ReplayConfig { solver: Some(SolverChoice::Lsq), ..ReplayConfig::default() };
    let replay = Replay::new(&config, s).unwrap();
    assert!(replay.estimator().clock_model);
    let summary = run_checked(replay, &mut sim);
    let clock = summary.clock.expect("the clock model was on");
    assert!(clock.samples_with_ages > summary.samples_read / 2, "{clock:?}");
    assert!(clock.age_error_rms_s.is_some(), "{clock:?}");
}

#[test]
fn settings_resolve_from_the_config_then_the_calibration_then_the_defaults() {
    let geometry = ArrayGeometry::mimu4444().unwrap();
    let mut calibration = Calibration::identity(8);
    calibration.estimator = Some(EstimatorSettings {
        rest_sigma_mps2: 0.03,
        dynamic_sigma_mps2: 0.2,
        reading_sigma_mps2: 0.05,
        angular_accel_noise: 2000.0,
        iterations: 20,
        smooth_lag_samples: 16,
        clock_model: true,
    });
    // Defaults without a calibration: the smoothed recursive estimator for
    // an array of IMUs, σ 0.01, lag 32.
    let d = EstimatorUsed::resolve(&ReplayConfig::default(), &geometry, None).unwrap();
    assert_eq!((d.solver, d.reading_sigma_mps2, d.smoother_lag_samples), (SolverChoice::Recursive, 0.01, Some(32)));
    assert!(d.explicit.is_empty());
    // The calibration's settings where the config has none.
    let c = EstimatorUsed::resolve(&ReplayConfig::default(), &geometry, Some(&calibration)).unwrap();
    assert_eq!((c.reading_sigma_mps2, c.angular_accel_noise, c.smoother_lag_samples), (0.05, Some(2000.0), Some(16)));
    assert!(c.from_calibration);
    // The config over both.
    let config = ReplayConfig { reading_sigma_mps2: Some(0.02), smooth: Some(false), ..ReplayConfig::default() };
    let f = EstimatorUsed::resolve(&config, &geometry, Some(&calibration)).unwrap();
    assert_eq!((f.reading_sigma_mps2, f.smoother_lag_samples), (0.02, None));
    assert_eq!(f.explicit, ["reading_sigma_mps2", "smooth"]);
    // Smoothing another solver is refused, and so is a bad setting.
    let bad = ReplayConfig { solver: Some(SolverChoice::Lsq), smooth: Some(true), ..ReplayConfig::default() };
    assert!(EstimatorUsed::resolve(&bad, &geometry, None).is_err());
    let bad = ReplayConfig { max_gap_s: f64::NAN, ..ReplayConfig::default() };
    assert!(EstimatorUsed::resolve(&bad, &geometry, None).unwrap_err().to_string().contains("--max-gap"));
    // The closed form is the default for the paper's six radial accelerometers.
    let six = ArrayGeometry::six_radial(0.1).unwrap();
    let e = EstimatorUsed::resolve(&ReplayConfig::default(), &six, None).unwrap();
    assert_eq!((e.solver, e.smoother_lag_samples, e.clock_model), (SolverChoice::ClosedForm, None, false));
}

#[test]
fn the_config_reads_from_toml_with_defaults_for_what_is_missing() {
    let text = "solver = \"lsq\"\nmax_gap_s = 5.0\n[earth]\nmodel = \"flat-local\"\ngravity_mps2 = 9.8\n";
    let c: ReplayConfig = toml::from_str(text).unwrap();
    assert_eq!(c.solver, Some(SolverChoice::Lsq));
    assert_eq!(c.max_gap_s, 5.0);
    assert_eq!(c.earth, abins_navigation::EarthModel::FlatLocal { gravity_mps2: 9.8 });
    assert_eq!(c.clock_model, ReplayConfig::default().clock_model);
    let back: ReplayConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
    assert!(toml::from_str::<ReplayConfig>("solvr = \"lsq\"").is_err(), "a typo must not fall back to a default");
}

/// Samples at 100 Hz with one hole: a 0.5 s hole is one gap counted (and
/// a warning); a 1.5 s hole beyond `max_gap_s` = 1 s is an error naming
/// the log and the time.
#[test]
fn gaps_are_counted_and_refused_beyond_the_limit() {
    let geometry = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    let samples = |hole_s: f64| -> Vec<ArraySample> {
        let mut sim = ideal(&geometry, 5.0, 100.0);
        let mut v = Vec::new();
        while let Some(s) = sim.next_with_truth().unwrap() {
            let t = s.sample.time_s;
            if !(t > 1.0 && t < 1.0 + hole_s) {
                v.push(s.sample);
            }
        }
        v
    };
    let config = ReplayConfig { solver: Some(SolverChoice::Lsq), max_gap_s: 1.0, ..ReplayConfig::default() };
    let mut replay = Replay::new(&config, setup(&geometry, tumbling(5.0), None)).unwrap();
    for s in samples(0.5) {
        replay.push(s, &mut ()).unwrap();
    }
    let summary = replay.finish(&mut ()).unwrap();
    assert_eq!(summary.gaps.count, 1);
    // Samples at 1.00 s and 1.50 s kept, those between dropped: one 0.5 s interval.
    assert!((summary.gaps.longest_s - 0.5).abs() < 1e-6, "{:?}", summary.gaps);
    assert_eq!(summary.warnings.len(), 1, "{:?}", summary.warnings);
    let mut replay = Replay::new(&config, setup(&geometry, tumbling(5.0), None)).unwrap();
    let err = samples(1.5).into_iter().try_for_each(|s| replay.push(s, &mut ())).unwrap_err().to_string();
    assert!(err.contains("simulated") && err.contains("longer than --max-gap 1 s"), "{err}");
}

#[test]
fn no_initial_state_and_no_truth_is_an_error() {
    let geometry = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    let s = ReplaySetup { truth: None, ..setup(&geometry, tumbling(1.0), None) };
    let mut replay = Replay::new(&ReplayConfig::default(), s).unwrap();
    let sample = ArraySample { readings_mps2: vec![0.0; geometry.len()], ..Default::default() };
    let err = replay.push(sample, &mut ()).unwrap_err().to_string();
    assert!(err.contains("no initial state"), "{err}");
    let empty = Replay::new(&ReplayConfig::default(), setup(&geometry, tumbling(1.0), None)).unwrap();
    assert!(empty.finish(&mut ()).unwrap_err().to_string().contains("no array samples"));
}

/// `--solver fused` on a simulated array of IMUs with realistic errors and
/// the gyros clipped at half the trajectory's peak rate (`--gyro-range`):
/// it runs through the pipeline (the IMUs' own gyros, calibrated, each
/// axis dropped where clipped) and its rate error against the truth is
/// below the accelerometers' alone (the gyros' σ set to their error
/// model's bias and scale error).
#[test]
fn val_fused_through_clipped_gyros_beats_the_accelerometers_alone() {
    let geometry = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    let duration_s = 3.0;
    let peak = (0..3000).map(|k| tumbling(duration_s).state_at(k as f64 * 1e-3).omega_ib_b.amax()).fold(0.0, f64::max);
    let mut rms = Vec::new();
    for solver in [SolverChoice::Recursive, SolverChoice::Fused] {
        let mut sim = Simulation::try_new(
            tumbling(duration_s),
            geometry.clone(),
            &ErrorSpec::realistic(),
            &GyroErrorSpec::realistic(),
            500.0,
            3,
        )
        .unwrap();
        // The gyros' σ as their error model has them (0.5 °/s bias, 1 % scale).
        let config = ReplayConfig {
            solver: Some(solver),
            gyro_range_rad_s: Some(0.5 * peak),
            gyro_sigma_rad_s: Some(0.5f64.to_radians()),
            gyro_scale_sigma: Some(0.01),
            ..ReplayConfig::default()
        };
        let summary =
            run_checked(Replay::new(&config, setup(&geometry, tumbling(duration_s), None)).unwrap(), &mut sim);
        assert_eq!(summary.solver, solver);
        assert!(summary.gyro_saturated_samples > summary.samples_read / 10, "{}", summary.gyro_saturated_samples);
        rms.push(summary.comparison.accel_vs_truth.unwrap().rate_dps.rmse);
    }
    println!("rate RMSE against the truth: accelerometers {:.3} °/s, fused {:.3} °/s", rms[0], rms[1]);
    assert!(rms[1] < 0.95 * rms[0], "fused {} °/s, accelerometers alone {} °/s", rms[1], rms[0]);
}

/// `no_gyro` on a simulated array of IMUs: neither the gyros nor the truth
/// anchor the sign, the sign test decides it within the first samples, the
/// rate error against the truth is that of the gyro-anchored replay, and
/// the decision is in the summary.
#[test]
fn val_no_gyro_decides_the_sign_from_the_accelerometers() {
    let geometry = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    let run = |no_gyro: bool| {
        let mut sim = Simulation::try_new(
            tumbling(3.0),
            geometry.clone(),
            &ErrorSpec::realistic(),
            &GyroErrorSpec::realistic(),
            500.0,
            4,
        )
        .unwrap();
        let config = ReplayConfig { no_gyro, ..ReplayConfig::default() };
        run_checked(Replay::new(&config, setup(&geometry, tumbling(3.0), None)).unwrap(), &mut sim)
    };
    let (anchored, free) = (run(false), run(true));
    assert!(anchored.sign_decisions.is_empty());
    let first = free.sign_decisions.first().expect("a decision");
    let t0 = free.first_time_s.unwrap();
    println!("no-gyro decisions {:?}", free.sign_decisions);
    assert!(first.time_s - t0 < 0.05, "{first:?}");
    assert!(free.degraded.sign_ambiguous < 50, "{} samples flagged", free.degraded.sign_ambiguous);
    let rms = |s: &Summary| s.comparison.accel_vs_truth.unwrap().rate_dps.rmse;
    println!("rate RMSE: anchored {:.4} °/s, no gyro {:.4} °/s", rms(&anchored), rms(&free));
    assert!(rms(&free) < 1.05 * rms(&anchored), "{} against {}", rms(&free), rms(&anchored));
}

/// Tilt of `q_nb`'s up direction against the truth's, deg.
fn tilt_deg(q_nb: &nalgebra::UnitQuaternion<f64>, truth: &nalgebra::UnitQuaternion<f64>) -> f64 {
    let down = nalgebra::Vector3::z();
    (q_nb.inverse() * down).angle(&(truth.inverse() * down)).to_degrees()
}

/// At rest in a tilted pose on the rotating WGS-84 Earth: the tilt of the
/// fused chain and of the gyro chain against the truth at the last sample,
/// and the summary. `true_sigma`: the solver told the readings' σ, else
/// the default (0.01 m/s², half of what these accelerometers have).
fn fused_at_rest(
    gyros: &GyroErrorSpec,
    bias_walk: Option<f64>,
    duration_s: f64,
    true_sigma: bool,
) -> (f64, f64, nalgebra::Vector3<f64>, Summary) {
    let geometry = ArrayGeometry::cube_corner_triads(0.05).unwrap();
    let scenario = Scenario::from_toml_str(&format!(
        "kind = \"stationary\"\nroll_deg = 20.0\npitch_deg = -10.0\nheading_deg = 30.0\nduration_s = {duration_s}"
    ))
    .unwrap();
    let truth = || Trajectory::try_new(&scenario).unwrap();
    let mut sim = Simulation::try_new(truth(), geometry.clone(), &ErrorSpec::realistic(), gyros, 200.0, 7).unwrap();
    let config = ReplayConfig {
        solver: Some(SolverChoice::Fused),
        reading_sigma_mps2: true_sigma.then(|| ErrorSpec::realistic().noise_density_mps2_per_sqrt_hz * 200f64.sqrt()),
        gyro_bias_walk_rad_s_sqrt_s: bias_walk,
        ..ReplayConfig::default()
    };
    let mut last = (f64::NAN, f64::NAN, nalgebra::Vector3::zeros());
    let mut sink = |s: &Solved<'_>| -> Result<(), PipelineError> {
        let t = s.truth.unwrap().nav_state().q_nb;
        let down_b = t.inverse() * nalgebra::Vector3::z();
        last = (tilt_deg(&s.step.accel.q_nb, &t), tilt_deg(&s.step.gyro.unwrap().q_nb, &t), down_b);
        Ok(())
    };
    let summary =
        Replay::new(&config, setup(&geometry, truth(), None)).unwrap().run(&mut sim, &mut sink, |_| {}).unwrap();
    (last.0, last.1, last.2, summary)
}

/// `--solver fused` at rest with MEMS gyros (bias σ 0.5 °/s, no
/// calibration): the accelerometers see gravity stand still while the
/// gyros' bias would turn it, so the fused chain's tilt stays a small
/// fraction of the gyro chain's, which drifts with the bias; with the
/// observer off (`gyro_bias_walk 0`) the fused chain drifts like the gyro
/// chain. The same with the default reading σ, half the true one: the
/// observer measures the scatter while settling and is not driven off.
/// With ideal gyros on the rotating Earth the Earth's rate is not taken
/// for a bias: after 60 s the estimate across gravity is below a quarter
/// of the Earth rate's horizontal part (Ω cos 58° = 3.9e-5 rad/s, which an
/// Earth rate left out would put there in full); what the observer's own
/// noise costs a bias-free gyro then stays below 0.2° (measured 0.1°).
#[test]
fn val_fused_observes_the_gyro_bias_at_rest() {
    for true_sigma in [true, false] {
        let (fused, gyro, _, summary) = fused_at_rest(&GyroErrorSpec::realistic(), None, 20.0, true_sigma);
        let observed = summary.gyro_bias_observed.expect("the observer ran");
        println!("MEMS gyros, 20 s, true σ {true_sigma}: tilt fused {fused:.4}°, gyro chain {gyro:.4}°; {observed:?}");
        assert!(gyro > 1.0, "the gyro chain should drift with the bias: {gyro}°");
        assert!(fused < 0.15 * gyro, "fused {fused}° against the gyro chain's {gyro}°");
        assert!(observed.updates > 3000 && observed.restarts == 1, "{observed:?}");
        let (fused_off, gyro_off, _, summary) = fused_at_rest(&GyroErrorSpec::realistic(), Some(0.0), 20.0, true_sigma);
        assert!(summary.gyro_bias_observed.is_none());
        assert_eq!(gyro_off, gyro);
        assert!(fused_off > 0.7 * gyro, "without the observer fused {fused_off}°, gyro chain {gyro}°");
    }

    // A navigation-grade gyro's bias walk (1e-7 rad/s/√s).
    let (fused, gyro, down_b, summary) = fused_at_rest(&GyroErrorSpec::ideal(), Some(1e-7), 60.0, true);
    let b = nalgebra::Vector3::from(summary.gyro_bias_observed.unwrap().bias_b_rad_s);
    let across = (b - down_b * down_b.dot(&b)).norm();
    let earth_horizontal = 7.292115e-5 * 58f64.to_radians().cos();
    println!(
        "ideal gyros, 60 s: tilt fused {fused:.4}°, gyro chain {gyro:.4}°; bias across gravity {across:.2e} rad/s"
    );
    assert!(gyro < 1e-3, "{gyro}");
    assert!(fused < 0.2, "the observer's noise cost a bias-free gyro {fused}°");
    assert!(across < 0.25 * earth_horizontal, "{across:e} rad/s across gravity against Ω cos L {earth_horizontal:e}");
}
