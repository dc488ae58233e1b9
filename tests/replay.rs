//! End-to-end: `abins simulate` → `abins replay`, and replay of damaged logs.

mod common;

use common::{abins, arg as s, fixture, replay_ok, scratch, simulate, stderr, summary, write_array_log};
use std::path::Path;

const TUMBLE: &str = "kind = \"tumbling\"\nduration_s = 10.0\n";
const REST_12S: &str = "kind = \"stationary\"\nduration_s = 12.0\n";
const REST_5S: &str = "kind = \"stationary\"\nduration_s = 5.0\n";

/// Column `name` of a CSV with a header row (empty fields are NaN).
fn csv_columns(path: &Path, names: &[&str]) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let idx: Vec<usize> = names.iter().map(|n| header.iter().position(|h| h == n).unwrap()).collect();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            idx.iter().map(|&i| f[i].parse().unwrap_or(f64::NAN)).collect()
        })
        .collect()
}

/// The paper's six radial accelerometers with only the bounded error ±Δ_A
/// (SPEC §4) on a tumbling body: every rate component the closed form
/// returns must lie within the exact worst case of the error model,
/// `|ω_k| − √(ω_k² − q)` with `q = 3Δ/(2ρ)` (the bound on δ(ω_k²)), wherever
/// `ω_k² > q`; and the gyro-based chain with an ideal gyro must follow the
/// truth. This checks simulate and replay together: timestamps, geometry,
/// signs, frames.
#[test]
fn val_simulate_then_replay_stays_within_the_error_model() {
    let dir = scratch("bounded");
    let (delta, rho) = (1e-3, 0.1);
    let q = 3.0 * delta / (2.0 * rho);
    let errors = dir.join("errors.toml");
    std::fs::write(&errors, format!("bounded_mps2 = {delta}\n")).unwrap();
    let log = dir.join("log.mcap");
    simulate(&dir, TUMBLE, "six_radial_rho0.1.toml", "500", &["--errors", s(&errors), "--gyro-errors", "ideal"], &log);
    let report = dir.join("report");
    let o = abins(&[
        "replay",
        s(&log),
        "--sigma",
        "6e-4",
        "--quiet",
        "--report",
        s(&report),
        "-o",
        s(&dir.join("out.mcap")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));

    let rows = csv_columns(
        &report.join("timeseries.csv"),
        &["wx_accel", "wy_accel", "wz_accel", "wx_truth", "wy_truth", "wz_truth"],
    );
    assert_eq!(rows.len(), 5001);
    let mut checked = 0;
    for (k, r) in rows.iter().enumerate() {
        for c in 0..3 {
            let (est, truth) = (r[c], r[c + 3]);
            if truth * truth > 2.0 * q {
                let bound = truth.abs() - (truth * truth - q).sqrt();
                // 1e-9: rounding of the closed form and of the CSV round trip.
                assert!((est - truth).abs() <= bound + 1e-9, "sample {k} axis {c}: {est} vs {truth}, bound {bound}");
                checked += 1;
            }
        }
    }
    assert!(checked > 10_000, "only {checked} components checked");

    let summary = summary(&report);
    let gyro_att = summary["comparison"]["gyro_vs_truth"]["attitude_deg"]["max"].as_f64().unwrap();
    let gyro_pos = summary["comparison"]["gyro_vs_truth"]["horizontal_m"]["max"].as_f64().unwrap();
    // Ideal gyro at 500 Hz on a 300 deg/s tumble: the chain's own error is
    // ~1e-4 deg (second order, cf. crates/trajectory/tests/strapdown_validation.rs);
    // what reaches position comes from the bounded accelerometer error.
    assert!(gyro_att < 1e-2, "gyro chain attitude error {gyro_att} deg");
    assert!(gyro_pos < 5.0, "gyro chain position error {gyro_pos} m");
    assert_eq!(summary["samples_read"].as_u64(), Some(5001));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn replay_fails(log: &Path, dir: &Path, what: &[&str]) {
    let out = dir.join("out.mcap");
    let report = dir.join("report");
    let o = abins(&["replay", s(log), "--quiet", "--lat", "10", "--lon", "20", "-o", s(&out), "--report", s(&report)]);
    let err = stderr(&o);
    assert!(!o.status.success(), "replay of {} succeeded", log.display());
    assert!(err.contains(log.file_name().unwrap().to_str().unwrap()), "error does not name the file: {err}");
    for w in what {
        assert!(err.contains(w), "error lacks {w:?}: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "output MCAP left under its final name");
    assert!(!report.join("summary.json").exists() && !report.join("timeseries.csv").exists(), "report left behind");
    for e in std::fs::read_dir(dir).unwrap().chain(std::fs::read_dir(&report).into_iter().flatten()) {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.contains(".partial"), "temporary file {name} left behind");
    }
}

#[test]
fn regress_truncated_and_corrupt_logs_fail_cleanly() {
    let dir = scratch("damaged");
    let log = dir.join("good.mcap");
    write_array_log(&log, 3000, |_, _, _| {});
    let bytes = std::fs::read(&log).unwrap();
    let truncated = dir.join("truncated.mcap");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    replay_fails(&truncated, &dir, &[]);
    let corrupt = dir.join("corrupt.mcap");
    let mut b = bytes.clone();
    let mid = b.len() / 3;
    for x in &mut b[mid..mid + 16] {
        *x ^= 0x5a;
    }
    std::fs::write(&corrupt, &b).unwrap();
    replay_fails(&corrupt, &dir, &[]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn regress_backwards_time_and_wrong_length_name_topic_and_message() {
    let dir = scratch("bad-messages");
    let back = dir.join("backwards.mcap");
    write_array_log(&back, 100, |k, t, _| {
        if k == 50 {
            *t -= 5_000_000;
        }
    });
    replay_fails(&back, &dir, &["/accel_array", "50"]);
    let short = dir.join("short.mcap");
    write_array_log(&short, 100, |k, _, r| {
        if k == 7 {
            r.pop();
        }
    });
    replay_fails(&short, &dir, &["/accel_array", "7"]);
    // Geometry that does not match the data: the MIMU4444 IMU topics are absent.
    let out = dir.join("o.mcap");
    let o = abins(&[
        "replay",
        s(&back),
        "--geometry",
        &fixture("mimu4444.toml"),
        "--quiet",
        "--lat",
        "1",
        "--lon",
        "2",
        "-o",
        s(&out),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("/imu_array/imu1"), "{}", stderr(&o));
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A 300-sample log at 1 kHz with `gap_ns` missing before sample `first_late`.
fn write_gap_log(path: &Path, first_late: usize, gap_ns: i64) {
    write_array_log(path, 300, |k, t, _| {
        if k >= first_late {
            *t += gap_ns;
        }
    });
}

const DAY_NS: i64 = 86_400_000_000_000;

#[test]
fn regress_gaps_are_counted_and_warned() {
    let dir = scratch("gaps");
    let log = dir.join("gap.mcap");
    write_gap_log(&log, 150, 500_000_000); // 0.5 s missing after sample 149
    let report = dir.join("report");
    let (o, summary) = replay_ok(&log, &report, &["--lat", "10", "--lon", "20"]);
    assert!(stderr(&o).contains("gap"), "{}", stderr(&o));
    assert_eq!(summary["gaps"]["count"].as_u64(), Some(1), "{summary}");
    assert!((summary["gaps"]["longest_s"].as_f64().unwrap() - 0.501).abs() < 1e-9);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn regress_nan_readings_and_repeated_stamps_are_skipped_and_counted() {
    let dir = scratch("skips");
    let log = dir.join("skips.mcap");
    write_array_log(&log, 200, |k, t, r| {
        if k == 10 || k == 11 {
            r[2] = f64::NAN;
        }
        if k == 100 {
            *t -= 1_000_000; // same stamp as sample 99
        }
    });
    let report = dir.join("report");
    let (_, summary) = replay_ok(&log, &report, &["--lat", "10", "--lon", "20"]);
    let skipped = &summary["reader"]["skipped"];
    assert_eq!(skipped["non_finite_reading"].as_u64(), Some(2), "{summary}");
    assert!(skipped["repeated_stamp"].as_u64().unwrap_or(0) >= 1, "{summary}");
    let read = summary["samples_read"].as_u64().unwrap();
    assert!(read <= 197, "more samples reported ({read}) than could be read");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `abins calibrate` needs several static orientations: a log at rest in one
/// orientation must be refused with a clear message, and write no file.
#[test]
fn regress_calibrate_refuses_a_single_pose_and_writes_nothing() {
    let dir = scratch("calibrate");
    let log = dir.join("rest.mcap");
    simulate(&dir, REST_12S, "mimu4444.toml", "62.5", &["--errors", "mems", "--gyro-errors", "mems"], &log);
    let cal = dir.join("cal.toml");
    let o = abins(&["calibrate", s(&log), "-o", s(&cal)]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("rest.mcap") && err.contains("static poses"), "{err}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("1 static poses"), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(!cal.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// At rest the accelerometric rate is below the limit of effective use
/// (SPEC §4): replay must say so in summary.json, not hide it, and every
/// number it reports must stay finite.
#[test]
fn regress_rest_is_reported_as_below_effective_use() {
    let dir = scratch("rest");
    let log = dir.join("rest.mcap");
    simulate(&dir, REST_5S, "six_radial_rho0.1.toml", "100", &[], &log);
    let report = dir.join("report");
    let (_, summary) = replay_ok(&log, &report, &[]);
    let text = std::fs::read_to_string(report.join("summary.json")).unwrap();
    assert_eq!(summary["degraded"]["below_effective_use"].as_u64(), Some(501), "{summary}");
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every number in a summary is finite. serde writes NaN and infinity as
/// `null`, so `null` fails too, except under the keys that are options by
/// design (no truth in the log, no gap, no delay, no smoothing, an empty
/// band).
fn assert_all_finite(v: &serde_json::Value, at: &str) {
    const OPTIONAL: [&str; 21] = [
        "first_at_s",
        "smoother_lag_samples",
        "truth",
        "accel_vs_truth",
        "gyro_vs_truth",
        "accel_delay_s",
        "rate_bands",
        "median_rel_error",
        "p90_rel_error",
        "median_rel_sqrt_crb",
        "median_residual_sigma_mps2",
        "median_rel_sqrt_crb_at_residual",
        // The clock model (SPEC §9): absent where the calibration has no clocks.
        "clock",
        // The fused solver's gyro-bias observer: absent with another solver.
        "gyro_bias_observed",
        "median_rel_sqrt_crb_clock",
        "median_residual_sigma_clock_mps2",
        "median_rel_sqrt_crb_clock_at_residual",
        "median_explained",
        // Estimator settings that do not apply to the solver used.
        "angular_accel_noise",
        "rate_noise",
        "iterations",
    ];
    match v {
        serde_json::Value::Null => {
            let key = at.rsplit('.').next().unwrap_or(at);
            assert!(OPTIONAL.contains(&key), "{at} is null: a NaN or infinity was written");
        }
        serde_json::Value::Number(n) => assert!(n.as_f64().is_some_and(f64::is_finite), "{at}: {n}"),
        serde_json::Value::Array(a) => {
            a.iter().enumerate().for_each(|(i, x)| assert_all_finite(x, &format!("{at}[{i}]")))
        }
        serde_json::Value::Object(o) => o.iter().for_each(|(k, x)| assert_all_finite(x, &format!("{at}.{k}"))),
        _ => {}
    }
}

/// Accelerometers clipped at a ±5 m/s² range (gravity alone exceeds it):
/// replay counts the samples with a saturated reading in `degraded`, says
/// so, and every number it reports stays finite.
#[test]
fn regress_saturated_accelerometers_are_counted_as_degraded() {
    let dir = scratch("saturated");
    let errors = dir.join("errors.toml");
    std::fs::write(&errors, "range_mps2 = 5.0\n").unwrap();
    let log = dir.join("sat.mcap");
    simulate(&dir, TUMBLE, "six_radial_rho0.1.toml", "200", &["--errors", s(&errors)], &log);
    let report = dir.join("report");
    let (o, summary) = replay_ok(&log, &report, &[]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("saturated accelerometer reading"));
    let saturated = summary["degraded"]["accel_saturated"].as_u64().unwrap();
    let read = summary["samples_read"].as_u64().unwrap();
    assert!(saturated > read / 2 && saturated <= read, "{saturated} of {read}: {summary}");
    assert_all_finite(&summary, "summary");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A day-long hole in a 1 kHz log is two recordings, not one: replay
/// refuses it with a message naming the gap and leaves no report, rather
/// than integrating across it into nonsense (it did: the accelerometric
/// chain reached a latitude of -4e13 deg). Raised `--max-gap` lets it
/// through, and then every reported number is finite or the chain stops
/// with a clear error.
#[test]
fn regress_a_huge_gap_is_refused_by_name() {
    let dir = scratch("hugegap");
    let log = dir.join("gap.mcap");
    write_gap_log(&log, 150, DAY_NS); // one day missing after sample 149
    let report = dir.join("report");
    let o = abins(&["replay", s(&log), "--quiet", "--lat", "10", "--lon", "20", "--report", s(&report)]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("gap.mcap") && err.contains("86400.001 s gap") && err.contains("--max-gap"), "{err}");
    assert!(!report.join("summary.json").exists());
    // The same between the first two samples (where no sample interval is
    // known yet), and a --max-gap that is not a duration.
    write_gap_log(&log, 1, DAY_NS);
    let o = abins(&["replay", s(&log), "--quiet", "--lat", "10", "--lon", "20"]);
    assert!(!o.status.success() && stderr(&o).contains("--max-gap"), "{}", stderr(&o));
    let o = abins(&["replay", s(&log), "--quiet", "--max-gap", "NaN", "--lat", "10", "--lon", "20"]);
    assert!(!o.status.success() && stderr(&o).contains("--max-gap must be"), "{}", stderr(&o));
    // A 2 s gap with --max-gap 10 is integrated across, counted, and finite.
    write_gap_log(&log, 150, 2_000_000_000);
    let (_, summary) = replay_ok(&log, &report, &["--max-gap", "10", "--lat", "10", "--lon", "20"]);
    assert_eq!(summary["gaps"]["count"].as_u64(), Some(1), "{summary}");
    assert_all_finite(&summary, "summary");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--smooth` on a noisy tumble: every sample comes out, at its own time and
/// in order; the rate error against the analytic truth is smaller than the
/// filter's; and it is refused, by name, with a solver it cannot smooth.
#[test]
fn val_smoothing_uses_later_samples_and_keeps_every_sample() {
    let dir = scratch("smooth");
    let errors = dir.join("errors.toml");
    std::fs::write(&errors, "noise_density_mps2_per_sqrt_hz = 2e-3\n").unwrap();
    let log = dir.join("log.mcap");
    simulate(&dir, TUMBLE, "mimu4444.toml", "200", &["--errors", s(&errors)], &log);
    let run = |name: &str, extra: &[&str]| {
        let report = dir.join(name);
        let mut args = vec!["--solver", "recursive", "--sigma", "0.03"];
        args.extend_from_slice(extra);
        let (_, summary) = replay_ok(&log, &report, &args);
        let rows = csv_columns(&report.join("timeseries.csv"), &["time"]);
        (summary, rows.into_iter().map(|r| r[0]).collect::<Vec<f64>>())
    };
    let (filtered, t_filtered) = run("filtered", &["--no-smooth"]);
    let (smoothed, t_smoothed) = run("smoothed", &["--smooth"]);
    let (_, t_lag1) = run("lag1", &["--smooth", "--smooth-lag", "1"]);
    assert_eq!(smoothed["smoother_lag_samples"].as_u64(), Some(32));
    assert_eq!(filtered["smoother_lag_samples"], serde_json::Value::Null);
    assert_eq!(smoothed["samples_read"], filtered["samples_read"]);
    assert_eq!(t_smoothed.len(), 2001);
    assert_eq!(t_smoothed, t_filtered);
    assert_eq!(t_lag1, t_filtered);
    let rms = |s: &serde_json::Value| s["comparison"]["accel_vs_truth"]["rate_dps"]["rmse"].as_f64().unwrap();
    let (rs, rf) = (rms(&smoothed), rms(&filtered));
    assert!(rs < 0.9 * rf, "smoothed rate error {rs} deg/s, filtered {rf} deg/s");
    // The readings' scatter about the rigid-body field is the simulated
    // white noise, 2e-3 m/s²/√Hz at 200 Hz: per sample σ·sqrt(χ²₁₂/12),
    // whose median is 0.972 σ (sampling error of the median ≈ 2 %).
    let low_band = &smoothed["rate_bands"][0];
    assert!(low_band["samples"].as_u64().unwrap() > 500, "{low_band}");
    let scatter = low_band["median_residual_sigma_mps2"].as_f64().unwrap();
    let sigma_true = 2e-3 * 200f64.sqrt();
    eprintln!("median scatter {scatter:.5} m/s², 0.972 σ = {:.5} m/s²", 0.972 * sigma_true);
    assert!((scatter / (0.972 * sigma_true) - 1.0).abs() < 0.08, "scatter {scatter} m/s², σ {sigma_true} m/s²");

    // Smoothing is the recursive estimator's default: a lag alone is fine.
    let (default_lag8, _) = run("lag8", &["--smooth-lag", "8"]);
    assert_eq!(default_lag8["smoother_lag_samples"].as_u64(), Some(8));
    let o = abins(&["replay", s(&log), "--solver", "recursive", "--smooth-lag", "8", "--no-smooth", "--quiet"]);
    assert!(!o.status.success() && stderr(&o).contains("--no-smooth"), "a lag without smoothing: {}", stderr(&o));
    let o = abins(&["replay", s(&log), "--solver", "lsq", "--smooth", "--quiet"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--smooth") && stderr(&o).contains("--solver recursive"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A log without truth and no --lat/--lon: replay navigates in a lab frame
/// and says so once; the rate errors are those of a replay at a given
/// position (they do not depend on it). `--output-rate` thins the output
/// MCAP to the asked rate but every sample counts in the statistics.
#[test]
fn regress_replay_without_a_position_runs_in_a_lab_frame() {
    let dir = scratch("lab-frame");
    let log = dir.join("log.mcap");
    simulate(&dir, "kind = \"tumbling\"\nduration_s = 2.0", "six_radial_rho0.1.toml", "400", &["--no-truth"], &log);
    let (lab_report, at_report) = (dir.join("lab"), dir.join("at"));
    let out = dir.join("out.mcap");
    // Not --quiet: the note is what a user sees.
    let o = abins(&["replay", s(&log), "--report", s(&lab_report), "-o", s(&out), "--output-rate", "50"]);
    let note = stderr(&o);
    assert!(o.status.success(), "{note}");
    assert_eq!(note.matches("flat-Earth lab frame").count(), 1, "{note}");
    let lab = summary(&lab_report);
    let (_, at) = replay_ok(&log, &at_report, &["--earth", "flat", "--lat", "0", "--lon", "0"]);
    assert_eq!(lab["comparison"]["accel_vs_gyro"]["rate_dps"], at["comparison"]["accel_vs_gyro"]["rate_dps"]);
    assert_eq!(lab["samples_read"].as_u64(), Some(801));
    // 2 s at 50 Hz: 101 messages per topic (the first sample, then every 20 ms).
    let bytes = std::fs::read(&out).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    for (id, channel) in &summary.channels {
        if channel.topic == "/abins/accel/odometry" {
            assert_eq!(stats.channel_message_counts[id], 101);
        }
    }
    // The map and 3D-view topics at 100 Hz by default (every 4th sample of
    // 400 Hz: 201), the others at every sample; `--display-rate 0`: all.
    for (extra, display) in [(&[][..], 201), (&["--display-rate", "0"][..], 801)] {
        let full = dir.join("full.mcap");
        let o = abins(&[&["replay", "--quiet", s(&log), "-o", s(&full)][..], extra].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(&full).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let counts = summary.stats.unwrap().channel_message_counts;
        for (id, channel) in &summary.channels {
            let t = channel.topic.as_str();
            let want = if t == "/tf" || t.ends_with("/odometry") || t.ends_with("/navsat") { display } else { 801 };
            assert_eq!(counts[id], want, "{} with {extra:?}", channel.topic);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--level` on a log whose truth is the initial state: ignored with a
/// note, but a bad number of seconds is still refused by name.
#[test]
fn regress_a_bad_level_is_refused_even_where_the_truth_starts_the_replay() {
    let dir = scratch("level-truth");
    let log = dir.join("log.mcap");
    simulate(&dir, REST_5S, "six_radial_rho0.1.toml", "200", &[], &log);
    let o = abins(&["replay", s(&log), "--level", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches("--level ignored").count(), 1, "{}", stderr(&o));
    for bad in ["0", "-1", "nan"] {
        let level = format!("--level={bad}");
        let o = abins(&["replay", s(&log), "--quiet", &level]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("--level) needs a positive number of seconds"), "{bad}: {}", stderr(&o));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
