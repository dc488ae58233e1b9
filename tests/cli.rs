//! End-to-end tests of the `abins` binary.

mod common;

use abins_angular_rate::error_model::PAPER_TABLE1;
use common::{abins, scratch, stderr, stdout};
use std::path::Path;

#[test]
fn val_bounds_reproduces_the_papers_table_1_within_0_1_percent() {
    let o = abins(&["bounds", "--rho", "0.1", "--format", "csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("delta_a_mps2,omega_min_min_dps"));
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let (a, b) = l.split_once(',').expect("two columns");
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), PAPER_TABLE1.len());
    for ((d, w), (pd, pw)) in rows.iter().zip(PAPER_TABLE1) {
        assert_eq!(*d, pd);
        assert!(((w - pw) / pw).abs() < 1e-3, "dA = {d}: {w} deg/s vs the paper's {pw}");
    }
}

#[test]
fn val_bounds_installation_budget_gives_the_papers_coefficients() {
    // SPEC §5: |w_O| = 9.81, |ω| = 32 rad/s, ε = 0, ρ = 0.01 m -> 43 δ + 2048 Δρ.
    let w_dps = format!("{}", 32f64.to_degrees());
    let o = abins(&["bounds", "--rho", "0.01", "--omega-star", &w_dps, "--format", "csv", "--section", "installation"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let row: Vec<f64> = text.lines().nth(1).unwrap().split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(row[2].round(), 43.0);
    assert_eq!(row[3].round(), 2048.0);
}

#[test]
fn regress_bounds_plots_and_rejects_bad_input() {
    let dir = scratch("bounds");
    let o = abins(&["bounds", "--rho", "0.1", "--plot", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["fig3_effective_use.png", "fig4_omega_min_min.png", "fig5_requirement.png"] {
        let bytes = std::fs::read(dir.join(f)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{f}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
    let o = abins(&["bounds", "--rho", "-1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--rho"), "{}", stderr(&o));
    let o = abins(&["bounds", "--rho", "0.1", "--delta-a", "0"]);
    assert!(!o.status.success());
}

#[test]
fn regress_demo_runs_and_writes_logs_outputs_and_reports() {
    let dir = scratch("demo");
    let o = abins(&["demo", "-o", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("accelerometric vs truth"), "{}", stdout(&o));
    for grade in ["mems", "navigation"] {
        for f in [format!("spinning_projectile_{grade}.mcap"), format!("replay_{grade}.mcap")] {
            assert!(dir.join(&f).is_file(), "{f} missing");
        }
        for f in [
            "summary.json",
            "timeseries.csv",
            "rate_error.png",
            "rate.png",
            "rate_error_vs_rate.png",
            "attitude_error.png",
            "position_error.png",
            "trajectory.png",
        ] {
            assert!(dir.join(format!("report_{grade}")).join(f).is_file(), "report_{grade}/{f} missing");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

#[test]
fn val_strapdown_on_a_csv_log_at_rest_keeps_the_state() {
    // A level IMU at rest at 55 deg N, heading north, 100 Hz for 60 s: rates
    // are the Earth rate, the specific force cancels WGS-84 normal gravity.
    let dir = scratch("strapdown");
    let lat = 55f64.to_radians();
    let (w_n, w_d) = (7.292115e-5 * lat.cos(), -7.292115e-5 * lat.sin());
    // Normal gravity at 55 deg, 100 m (Somigliana + free-air), m/s².
    let s2 = lat.sin().powi(2);
    let e2 = 6.694_379_990_14e-3;
    let g0 = 9.780_325_335_9 * (1.0 + 0.001_931_852_652_41 * s2) / (1.0 - e2 * s2).sqrt();
    let m = 0.003_449_786_506_84;
    let f = 1.0 / 298.257_223_563;
    let a = 6_378_137.0;
    let g = g0 * (1.0 - 2.0 / a * (1.0 + f + m - 2.0 * f * s2) * 100.0 + 3.0 * 100.0f64.powi(2) / (a * a));
    let mut csv = String::from("time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n");
    for k in 0..=6000 {
        csv += &format!("{},{w_n},0,{w_d},0,0,{}\n", k as f64 * 0.01, -g);
    }
    let imu = dir.join("imu.csv");
    write(&imu, &csv);
    let nav = dir.join("nav.csv");
    let o = abins(&[
        "strapdown",
        imu.to_str().unwrap(),
        "-o",
        nav.to_str().unwrap(),
        "--lat",
        "55",
        "--lon",
        "37",
        "--alt",
        "100",
        "--roll",
        "0",
        "--pitch",
        "0",
        "--heading",
        "0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&nav).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time,lat,lon,alt,VN,VE,VD,roll,pitch,heading"));
    let last: Vec<f64> = lines.last().unwrap().split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(last[0], 60.0);
    // g above is computed to ~1e-12 relative, so 60 s of integration moves
    // the height by at most ~½ · 1e-11 · 60² m; attitude stays to rounding.
    assert!((last[1] - 55.0).abs() < 1e-10 && (last[2] - 37.0).abs() < 1e-10, "{last:?}");
    assert!((last[3] - 100.0).abs() < 1e-6, "{last:?}");
    for v in &last[4..] {
        assert!(v.abs() < 1e-7, "{last:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn regress_strapdown_bad_input_names_file_and_line_and_leaves_no_output() {
    let dir = scratch("strapdown-bad");
    let imu = dir.join("bad.csv");
    write(&imu, "time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n0,0,0,0,0,0,-9.8\n0.01,0,0,zz,0,0,-9.8\n");
    let nav = dir.join("nav.csv");
    let o = abins(&["strapdown", imu.to_str().unwrap(), "-o", nav.to_str().unwrap(), "--lat", "10", "--lon", "20"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("bad.csv") && err.contains("line 3") && err.contains("gyro_z"), "{err}");
    assert!(!nav.exists(), "partial output left under the final name");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "temporary file left behind");
    // Missing required initial position.
    let o = abins(&["strapdown", imu.to_str().unwrap(), "-o", nav.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("lat"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A bad record anywhere in the log fails the run, wherever it falls in the
/// reading thread's batches of 4096: at the first record, at the first of
/// a later batch (once read as the end of the log, committing 4096 rows
/// with exit 0), and inside one.
#[test]
fn regress_strapdown_bad_record_at_a_batch_boundary_fails_the_run() {
    let dir = scratch("strapdown-batch");
    for bad in [0usize, 4096, 4000, 8192] {
        let imu = dir.join(format!("bad{bad}.csv"));
        let mut text = String::from("time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n");
        for k in 0..10_000 {
            let gx = if k == bad { "nan" } else { "0" };
            text.push_str(&format!("{},{gx},0,0,0,0,-9.8\n", k as f64 * 0.01));
        }
        write(&imu, &text);
        let nav = dir.join(format!("nav{bad}.csv"));
        let o = abins(&["strapdown", imu.to_str().unwrap(), "-o", nav.to_str().unwrap(), "--lat", "10", "--lon", "20"]);
        let err = stderr(&o);
        assert!(!o.status.success(), "bad record {bad}: the run succeeded");
        assert!(err.contains(&format!("line {}", bad + 2)) && err.contains("gyro_x"), "bad record {bad}: {err}");
        assert!(!nav.exists(), "bad record {bad}: output committed");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The same IMU data as a CSV (times printed to the nanosecond) and as a
/// ROS 2 MCAP `sensor_msgs/Imu` topic: `abins strapdown` gives the same
/// navigation CSV to the last byte, and an MCAP output whose odometry and
/// `/tf` carry the same states.
#[test]
fn regress_strapdown_reads_mcap_imu_logs_like_their_csv_twin() {
    use abins_replay::ros2::{Header, Imu, Odometry, RosMessage, TfMessage, Time};
    let dir = scratch("strapdown-mcap");
    let (csv_in, mcap_in) = (dir.join("imu.csv"), dir.join("imu.mcap"));
    let mut csv = String::from("time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n");
    let mut out = abins_replay::McapOut::create(&mcap_in).unwrap();
    let ch = out.channel::<Imu>("/imu").unwrap();
    let _other = out.channel::<Imu>("/other_imu").unwrap();
    for k in 0..2000i64 {
        let ns = 1_700_000_000_000_000_000 + k * 10_000_000;
        let t = k as f64 * 0.01;
        let w = [0.1 * (0.7 * t).sin(), -0.05, 0.02 * (1.3 * t).cos()];
        let f = [0.3 * (0.2 * t).cos(), 0.1, -9.81 + 0.01 * t];
        csv += &format!(
            "{}.{:09},{},{},{},{},{},{}\n",
            ns / 1_000_000_000,
            ns % 1_000_000_000,
            w[0],
            w[1],
            w[2],
            f[0],
            f[1],
            f[2]
        );
        let msg = Imu {
            header: Header { stamp: Time::from_nanos(ns).unwrap(), frame_id: "imu".into() },
            angular_velocity: w.into(),
            linear_acceleration: f.into(),
            ..Imu::default()
        };
        out.write_ns(&ch, ns as u64, &msg).unwrap();
    }
    out.finish().unwrap();
    write(&csv_in, &csv);
    let init = ["--lat", "55", "--lon", "37", "--alt", "100", "--heading", "30"];
    let run = |input: &Path, output: &Path, extra: &[&str]| {
        let o = abins(
            &[&["strapdown", input.to_str().unwrap(), "-o", output.to_str().unwrap()][..], extra, &init[..]].concat(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let (a, b) = (dir.join("from_csv.csv"), dir.join("from_mcap.csv"));
    run(&csv_in, &a, &[]);
    // Two IMU topics in the file: the one to use is named.
    let o = abins(&[&["strapdown", mcap_in.to_str().unwrap(), "-o", b.to_str().unwrap()][..], &init[..]].concat());
    assert!(!o.status.success() && stderr(&o).contains("/imu, /other_imu"), "{}", stderr(&o));
    run(&mcap_in, &b, &["--topic", "/imu"]);
    let (ta, tb) = (std::fs::read_to_string(&a).unwrap(), std::fs::read_to_string(&b).unwrap());
    assert_eq!(ta.lines().count(), 2001);
    assert!(ta == tb, "the MCAP path differs from the CSV path");
    // MCAP output: odometry and /tf per state, frames per REP 105.
    let nav = dir.join("nav.mcap");
    run(&mcap_in, &nav, &["--topic", "/imu"]);
    let bytes = std::fs::read(&nav).unwrap();
    let (mut odometry, mut tf) = (0, 0);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/abins/gyro/odometry" => {
                let o = Odometry::decode(&m.data).unwrap();
                assert_eq!((&*o.header.frame_id, &*o.child_frame_id), ("odom", "abins_gyro/base_link"));
                assert_eq!(o.header.stamp.as_nanos(), m.log_time as i64);
                odometry += 1;
            }
            "/tf" => {
                let t = TfMessage::decode(&m.data).unwrap();
                assert_eq!(t.transforms.len(), 1);
                tf += 1;
            }
            _ => {}
        }
        assert!(m.channel.metadata.contains_key("offered_qos_profiles"), "{}", m.channel.topic);
    }
    assert_eq!((odometry, tf), (2000, 2000));
    std::fs::remove_dir_all(&dir).unwrap();
}
