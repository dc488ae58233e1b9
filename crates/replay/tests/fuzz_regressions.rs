//! Every input a fuzz target once failed on (`fuzz/regressions/<target>/`,
//! see fuzz/README.md), replayed through the same entry points in the
//! ordinary test run, with the largest single allocation recorded: a
//! decoder must return `Ok` or `Err`, never panic, and never ask for more
//! memory than a small multiple of its input.

use abins_replay::{ArrayLogReader, GeometryFile, ReaderOptions, mcap_info};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, recording the largest request.
struct Recording;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Recording {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        // SAFETY: same layout contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Recording = Recording;

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)
}

fn inputs(target: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo(&format!("fuzz/regressions/{target}")))
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

fn replay(path: &Path, geometry: &GeometryFile) -> Result<u64, abins_replay::ReplayError> {
    let mut r = ArrayLogReader::open(path, geometry, ReaderOptions::for_geometry(geometry))?;
    let mut n = 0;
    while r.next_sample()?.is_some() {
        n += 1;
    }
    Ok(n)
}

/// The `mcap_replay` findings: `abins info` and the reader with the
/// embedded geometry and both fixtures.
#[test]
fn regress_mcap_findings_fail_cleanly_in_bounded_memory() {
    let fixtures: Vec<GeometryFile> = ["six_radial_rho0.1.toml", "mimu4444.toml"]
        .iter()
        .map(|f| GeometryFile::load(&repo(&format!("fixtures/geometry/{f}"))).unwrap())
        .collect();
    let files = inputs("mcap_replay");
    assert!(!files.is_empty(), "fuzz/regressions/mcap_replay is empty");
    for path in files {
        let size = std::fs::metadata(&path).unwrap().len() as usize;
        LARGEST.store(0, Ordering::Relaxed);
        let info = mcap_info(&path);
        if let Err(e) = &info {
            assert!(e.to_string().contains(path.file_name().unwrap().to_str().unwrap()), "{e}");
        }
        let embedded = info.ok().and_then(|s| s.geometry);
        for g in embedded.iter().chain(&fixtures) {
            let _ = replay(&path, g);
        }
        let largest = LARGEST.load(Ordering::Relaxed);
        // Fixed-size buffers (zstd windows, the reader's 256 KiB reads) plus the input.
        let cap = 16 * size + (8 << 20);
        assert!(largest <= cap, "{}: an allocation of {largest} bytes for a {size}-byte file", path.display());
    }
}

/// The `geometry_file` findings: whatever parses round-trips exactly
/// through `to_toml` (the form `abins simulate` embeds in its logs).
#[test]
fn regress_geometry_findings_round_trip() {
    let files = inputs("geometry_file");
    assert!(!files.is_empty(), "fuzz/regressions/geometry_file is empty");
    for path in files {
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        let parsed = [GeometryFile::parse(&text, &path), GeometryFile::from_mimu_json(&text, &path)];
        for g in parsed.into_iter().flatten() {
            let again = GeometryFile::parse(&g.to_toml(), &path).unwrap();
            assert_eq!(again, g, "{}", path.display());
        }
    }
}

/// Every target with findings has its replayer above: a finding kept for
/// another target would otherwise be silently ignored.
#[test]
fn regress_every_finding_is_replayed() {
    const REPLAYED: [&str; 2] = ["mcap_replay", "geometry_file"];
    for dir in std::fs::read_dir(repo("fuzz/regressions")).unwrap() {
        let name = dir.unwrap().file_name().into_string().unwrap();
        assert!(REPLAYED.contains(&name.as_str()), "fuzz/regressions/{name}: add its replayer to this file");
    }
}
