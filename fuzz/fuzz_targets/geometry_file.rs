//! The geometry parsers on arbitrary text: our TOML format (files and the
//! `abins_geometry` metadata record) and the MIMU4444 JSON record. Whatever
//! parses must describe a valid array and round-trip exactly through
//! `to_toml` (the form `abins simulate` embeds in its logs).
#![no_main]

use abins_replay::GeometryFile;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fn check(g: GeometryFile) {
    assert!(!g.geometry().is_empty());
    let text = g.to_toml();
    let again = GeometryFile::parse(&text, Path::new("again.toml")).expect("to_toml output parses");
    assert_eq!(again, g, "geometry does not round-trip through\n{text}");
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(g) = GeometryFile::parse(text, Path::new("fuzz.toml")) {
        check(g);
    }
    if let Ok(g) = GeometryFile::from_mimu_json(text, Path::new("fuzz.json")) {
        check(g);
    }
});
