//! Helpers shared by the fuzz targets: the project's own geometry fixtures
//! and a scratch file for the decoders that read from a path.

use abins_replay::GeometryFile;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The paper's six radial accelerometers (array message topic).
pub fn six_radial() -> &'static GeometryFile {
    static G: OnceLock<GeometryFile> = OnceLock::new();
    G.get_or_init(|| {
        let text = include_str!("../../fixtures/geometry/six_radial_rho0.1.toml");
        GeometryFile::parse(text, Path::new("six_radial_rho0.1.toml")).expect("fixture parses")
    })
}

/// The eight-IMU MIMU4444 array (eight sensor_msgs/Imu topics).
pub fn mimu4444() -> &'static GeometryFile {
    static G: OnceLock<GeometryFile> = OnceLock::new();
    G.get_or_init(|| {
        let text = include_str!("../../fixtures/geometry/mimu4444.toml");
        GeometryFile::parse(text, Path::new("mimu4444.toml")).expect("fixture parses")
    })
}

/// Write `bytes` to this process's scratch file with extension `ext` (in
/// /dev/shm where it exists, so the run is not bound by the disk) and
/// return its path. One file per extension, overwritten on every input.
pub fn scratch_file(ext: &str, bytes: &[u8]) -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let base = if Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
        let dir = base.join(format!("abins-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch directory");
        dir
    });
    let path = dir.join(format!("input.{ext}"));
    std::fs::write(&path, bytes).expect("scratch file");
    path
}
