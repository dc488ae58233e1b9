//! The chips' sample clocks (SPEC §9) end to end: an eight-IMU array log
//! simulated with per-chip clocks, the accelerometers 1.45 ms behind the
//! gyros and an aliased vibration (`abins simulate --timing mimu4444`),
//! then `abins calibrate` and `abins replay` with default flags.
//!
//! - calibrate recovers every chip's clock rate and phase from the gyros;
//! - replay's phases, found from the accelerometers alone, match them;
//! - with the clock term modelled, the readings scatter about the rigid
//!   body by the simulated white noise and nothing more, and the
//!   per-sample maximum-likelihood rate is efficient: its median error is
//!   what the Cramér–Rao bound under the clock model allows, far below the
//!   error without the model.

mod common;

use common::{abins, arg, replay_ok, scratch, simulate, stderr};

/// A fast tumble, 300–1500 °/s: the bands of the report, a minute long.
const FAST_TUMBLE: &str = "kind = \"tumbling\"\nroll_rate_dps = 900.0\npitch_rate_dps = 150.0\n\
                           heading_rate_dps = -700.0\nwobble_amplitude_deg = 20.0\nwobble_frequency_hz = 0.7\n\
                           duration_s = 60.0\n";
/// White accelerometer noise, (m/s²)/√Hz; σ = 0.032 m/s² at 62.5 Hz.
const NOISE_DENSITY: f64 = 0.004;
const RATE_HZ: f64 = 62.5;

#[test]
fn val_clock_model_end_to_end() {
    let dir = scratch("clock-model");
    let errors = dir.join("errors.toml");
    std::fs::write(&errors, format!("noise_density_mps2_per_sqrt_hz = {NOISE_DENSITY}\n")).unwrap();
    let log = dir.join("log.mcap");
    simulate(
        &dir,
        FAST_TUMBLE,
        "mimu4444.toml",
        &RATE_HZ.to_string(),
        &["--errors", arg(&errors), "--timing", "mimu4444", "--seed", "7"],
        &log,
    );
    // The truth the log embeds.
    let info = abins_replay::mcap_info(&log).unwrap();
    let timing: toml::Value = toml::from_str(&info.metadata["abins_timing"]["toml"]).unwrap();
    let true_clocks = timing["clocks"].as_array().unwrap();
    assert_eq!(true_clocks.len(), 8);

    // Calibrate (no static pose in this log: the clocks, delay and
    // estimator only), default flags.
    let cal = dir.join("cal.toml");
    let o = abins(&["calibrate", arg(&log), "-o", arg(&cal)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let file: toml::Value = toml::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    let clock = &file["clock"];
    // The simulation's phases refer to its first sample, as calibrate's do.
    assert_eq!(clock["reference_epoch_s"].as_float(), Some(0.0));
    for (i, (got, want)) in clock["chips"].as_array().unwrap().iter().zip(true_clocks).enumerate() {
        let f = |v: &toml::Value, k: &str| v[k].as_float().unwrap();
        // A rate error δy shifts the phase by 1000·δy cycles a second: 2e-7
        // is 0.01 cycles over the minute.
        let dy = f(got, "frequency_offset") - f(want, "frequency_offset");
        assert!(dy.abs() < 2e-7, "chip {}: offset off by {dy}", i + 1);
        let dphi = (f(got, "phase_cycles") - f(want, "phase_cycles") + 0.5).rem_euclid(1.0) - 0.5;
        assert!(dphi.abs() < 0.01, "chip {}: phase off by {dphi} cycles", i + 1);
    }
    let delay = file["accel_delay_s"].as_float().expect("a delay");
    assert!((delay - 1.45e-3).abs() < 0.05 * 1.45e-3, "delay {delay} s");
    let estimator = &file["estimator"];
    assert_eq!(estimator["clock_model"].as_bool(), Some(true));

    // Replay with the file: the estimator it records, the clock model on.
    let (_, smoothed) = replay_ok(&log, &dir.join("default"), &["--calibration", arg(&cal)]);
    assert_eq!(smoothed["estimator"]["from_calibration"].as_bool(), Some(true));
    assert_eq!(smoothed["estimator"]["solver"].as_str(), Some("recursive"));
    assert!(smoothed["estimator"]["smoother_lag_samples"].as_u64().is_some());
    let clock = &smoothed["clock"];
    // Phases from the accelerometers alone, against the true ones: within
    // 1 % of the 1 ms period (measured 1.7 µs).
    let age_error = clock["age_error_rms_s"].as_f64().unwrap();
    assert!(age_error < 1e-5, "tracked ages off by {age_error} s RMS");
    assert_eq!(clock["samples_with_ages"], smoothed["samples_read"]);

    // Per sample: the maximum-likelihood solver with and without the model.
    let (_, ml) = replay_ok(&log, &dir.join("ml"), &["--calibration", arg(&cal), "--solver", "ml"]);
    let (_, ml_off) =
        replay_ok(&log, &dir.join("ml-off"), &["--calibration", arg(&cal), "--solver", "ml", "--no-clock-model"]);
    let sigma = NOISE_DENSITY * RATE_HZ.sqrt();
    let bands = ml["rate_bands"].as_array().unwrap();
    let bands_off = ml_off["rate_bands"].as_array().unwrap();
    for (b, off) in bands.iter().zip(bands_off) {
        let g = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
        assert!(g(b, "samples") > 300.0, "{b}");
        // Without the model the readings scatter by the clock term (about
        // 6σ); with it by the white noise alone: per sample σ·√(χ²₉/9) for
        // 24 readings and 15 unknowns, whose median is 0.96 σ.
        let scatter = g(b, "median_residual_sigma_clock_mps2");
        assert!((scatter / sigma - 1.0).abs() < 0.1, "scatter {scatter} m/s² vs σ {sigma}: {b}");
        assert!(g(b, "median_residual_sigma_mps2") > 4.0 * sigma, "{b}");
        // An efficient estimator's median error norm is about 0.89 √trace
        // CRB (an isotropic Gaussian in three dimensions): within 20 %.
        let ratio = g(b, "median_rel_error") / g(b, "median_rel_sqrt_crb_clock_at_residual");
        assert!((ratio / 0.888 - 1.0).abs() < 0.2, "median error / sqrt(CRB) = {ratio}: {b}");
        assert!(g(off, "median_rel_error") > 3.0 * g(b, "median_rel_error"), "{off} vs {b}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
