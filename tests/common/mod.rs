//! Helpers shared by the end-to-end tests of the binary.
#![allow(dead_code)] // each test file uses a different subset

use abins_replay::ros2::{AccelerometerArray, Header, Imu};
use abins_replay::{GeometryFile, McapOut};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Run the `abins` binary.
pub fn abins(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_abins")).args(args).output().expect("run abins")
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("abins-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A geometry file of `fixtures/geometry/`.
pub fn fixture(name: &str) -> String {
    format!("{}/fixtures/geometry/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// A path as a command-line argument.
pub fn arg(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `abins simulate` of the scenario TOML `toml` (written to `dir`) through
/// the geometry fixture `geometry` at `rate` Hz into `out`, with `extra`
/// flags; asserts success.
pub fn simulate(dir: &Path, toml: &str, geometry: &str, rate: &str, extra: &[&str], out: &Path) {
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, toml).unwrap();
    let fixture = fixture(geometry);
    let mut args =
        vec!["simulate", "--scenario", arg(&scenario), "--geometry", &fixture, "--rate", rate, "-o", arg(out)];
    args.extend_from_slice(extra);
    let o = abins(&args);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// `abins replay LOG --quiet --report REPORT EXTRA…`; asserts success and
/// returns the output and the report's `summary.json`.
pub fn replay_ok(log: &Path, report: &Path, extra: &[&str]) -> (Output, serde_json::Value) {
    let mut args = vec!["replay", arg(log), "--quiet", "--report", arg(report)];
    args.extend_from_slice(extra);
    let o = abins(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = summary(report);
    (o, summary)
}

/// The `summary.json` of a report directory.
pub fn summary(report: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(report.join("summary.json")).unwrap()).unwrap()
}

/// One message of a six-radial log (array message or reference gyro).
#[derive(Clone)]
pub struct Msg {
    pub array: bool,
    pub t_ns: i64,
    pub readings: Vec<f64>,
}

/// `n` samples at 1 kHz of a body spinning at 20 rad/s about z, seen by the
/// six radial accelerometers (centripetal −ρω² on the x and y sensors) with
/// a little pseudo-random noise (so the chunks do not compress to nothing
/// and dominate the file), each followed by its reference-gyro message.
pub fn spin_messages(n: usize) -> Vec<Msg> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut noise = move || {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-3
    };
    let c = -0.1 * 400.0;
    let mut v = Vec::with_capacity(2 * n);
    for k in 0..n {
        let t_ns = k as i64 * 1_000_000;
        let readings = [c, c, -9.8, c, c, 9.8].iter().map(|x| x + noise()).collect();
        v.push(Msg { array: true, t_ns, readings });
        v.push(Msg { array: false, t_ns, readings: vec![] });
    }
    v
}

/// Write `msgs` through the library's MCAP writer, with the six-radial
/// geometry embedded (reference gyro on its `/abins/truth/imu`).
pub fn write_log(path: &Path, msgs: &[Msg]) {
    let geometry = GeometryFile::load(Path::new(&fixture("six_radial_rho0.1.toml"))).unwrap();
    let mut out = McapOut::create(path).unwrap();
    let array = out.channel::<AccelerometerArray>("/accel_array").unwrap();
    let gyro = out.channel::<Imu>("/abins/truth/imu").unwrap();
    out.geometry(&geometry).unwrap();
    for m in msgs {
        // Header stamps exact to the nanosecond (the reader groups by them).
        let stamp = abins_replay::ros2::Time::from_nanos(m.t_ns).unwrap_or_default();
        let at = |frame: &str| Header { stamp, frame_id: frame.to_owned().into() };
        let log_ns = m.t_ns.max(0) as u64;
        if m.array {
            let msg = AccelerometerArray { header: at("array"), specific_force: m.readings.clone(), saturated: vec![] };
            out.write_ns(&array, log_ns, &msg).unwrap();
        } else {
            let g = Imu {
                header: at("array"),
                angular_velocity: nalgebra::Vector3::new(0.0, 0.0, 20.0),
                ..Default::default()
            };
            out.write_ns(&gyro, log_ns, &g).unwrap();
        }
    }
    out.finish().unwrap();
}

/// [`spin_messages`] with `edit(sample, time_ns, readings)` applied to each
/// sample (the gyro message follows its sample's time), written to `path`.
pub fn write_array_log(path: &Path, n: usize, mut edit: impl FnMut(usize, &mut i64, &mut Vec<f64>)) {
    let mut msgs = spin_messages(n);
    for (k, pair) in msgs.chunks_mut(2).enumerate() {
        edit(k, &mut pair[0].t_ns, &mut pair[0].readings);
        pair[1].t_ns = pair[0].t_ns;
    }
    write_log(path, &msgs);
}
