//! Failure-mode suite: a synthetic six-accelerometer log damaged in many
//! ways, each replayed by the binary. Every run must either succeed with the
//! damage counted in summary.json and never more samples than were written,
//! or fail with an error naming the file; never panic; and on failure leave
//! nothing under the final output names.

mod common;

use common::{Msg, scratch, spin_messages, summary, write_log as write};
use std::path::Path;
use std::process::Command;

const SAMPLES: usize = 2000;
/// Truncation points (and as many flipped files), evenly over the file.
const CUTS: usize = 48;

fn clean_messages() -> Vec<Msg> {
    spin_messages(SAMPLES)
}

/// Replay `log`; check the invariants; return the summary if it succeeded.
fn check(log: &Path, dir: &Path, case: &str) -> Option<serde_json::Value> {
    let out = dir.join(format!("{case}.out.mcap"));
    let report = dir.join(format!("{case}.report"));
    let o = Command::new(env!("CARGO_BIN_EXE_abins"))
        .args(["replay", log.to_str().unwrap(), "--quiet", "--lat", "10", "--lon", "20", "-o"])
        .arg(&out)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{case}: {err}");
    if o.status.success() {
        let summary = summary(&report);
        let read = summary["samples_read"].as_u64().unwrap();
        assert!(read as usize <= SAMPLES, "{case}: {read} samples reported from {SAMPLES} written");
        assert!(out.is_file(), "{case}: success without the output MCAP");
        Some(summary)
    } else {
        assert!(
            err.contains(log.file_name().unwrap().to_str().unwrap()),
            "{case}: error does not name the file: {err}"
        );
        assert!(!out.exists(), "{case}: output left under its final name");
        assert!(!report.join("summary.json").exists(), "{case}: report left behind");
        None
    }
}

#[test]
fn regress_truncations_and_flipped_bytes() {
    let dir = scratch("bytes");
    let log = dir.join("clean.mcap");
    write(&log, &clean_messages());
    let clean = check(&log, &dir, "clean").expect("the clean log replays");
    let bytes = std::fs::read(&log).unwrap();
    let mut flips_refused = 0;
    for i in 1..=CUTS {
        let at = bytes.len() * i / (CUTS + 1);
        let p = dir.join(format!("trunc{i}.mcap"));
        std::fs::write(&p, &bytes[..at]).unwrap();
        // A truncated file has lost at least its summary and footer.
        assert!(check(&p, &dir, &format!("trunc{i}")).is_none(), "truncation at byte {at} was accepted");
        let mut b = bytes.clone();
        for x in &mut b[at..(at + 4).min(bytes.len())] {
            *x ^= 0xa5;
        }
        let p = dir.join(format!("flip{i}.mcap"));
        std::fs::write(&p, &b).unwrap();
        // Flips inside a chunk fail its CRC; flips in the message indexes or
        // the summary (which replay does not need) may pass, and must then
        // give exactly the clean result.
        match check(&p, &dir, &format!("flip{i}")) {
            None => flips_refused += 1,
            Some(s) => {
                assert_eq!(s["samples_read"], clean["samples_read"], "flip at byte {at}");
                assert_eq!(s["comparison"], clean["comparison"], "flip at byte {at} changed the result");
            }
        }
    }
    println!("{CUTS} of {CUTS} truncations and {flips_refused} of {CUTS} flipped files refused");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn regress_dropped_duplicated_reordered_and_nan_messages() {
    let dir = scratch("messages");
    let clean = clean_messages();
    let mut cases: Vec<(&str, Vec<Msg>)> = Vec::new();
    // Drop every 97th message (array or gyro): incomplete groups, counted.
    cases.push(("drop", clean.iter().enumerate().filter(|(i, _)| i % 97 != 0).map(|(_, m)| m.clone()).collect()));
    // Duplicate every 101st message.
    let mut dup = Vec::new();
    for (i, m) in clean.iter().enumerate() {
        dup.push(m.clone());
        if i % 101 == 0 {
            dup.push(m.clone());
        }
    }
    cases.push(("duplicate", dup));
    // Swap the stamps of two neighbouring samples.
    let mut swap = clean.clone();
    for m in swap.iter_mut() {
        if m.t_ns == 500_000_000 {
            m.t_ns = 501_000_000;
        } else if m.t_ns == 501_000_000 {
            m.t_ns = 500_000_000;
        }
    }
    cases.push(("reorder", swap));
    // NaN and infinite readings sprinkled in.
    let mut nan = clean.clone();
    for (i, m) in nan.iter_mut().enumerate() {
        if m.array && i % 173 == 0 {
            m.readings[i % 6] = if i % 2 == 0 { f64::NAN } else { f64::INFINITY };
        }
    }
    cases.push(("nan", nan));
    // Every 50th array message stamped 1 ms early: out of order, or a
    // repeated stamp, each time.
    let mut early = clean.clone();
    for (i, m) in early.iter_mut().enumerate() {
        if m.array && i % 100 == 0 && i > 0 {
            m.t_ns -= 1_000_000;
        }
    }
    cases.push(("early", early));
    for (name, msgs) in &cases {
        let log = dir.join(format!("{name}.mcap"));
        write(&log, msgs);
        let ok = check(&log, &dir, name).is_some();
        println!("{name}: {}", if ok { "replayed, damage counted" } else { "refused" });
        if *name == "reorder" {
            // Per-topic stamps must increase: a swap is refused, by name (checked in `check`).
            assert!(!ok, "reorder: two swapped stamps were accepted");
        } else {
            assert!(ok, "{name}: skippable damage must not stop the replay");
            let summary = summary(&dir.join(format!("{name}.report")));
            let skipped: u64 =
                summary["reader"]["skipped"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
            assert!(skipped > 0, "{name}: damage not counted: {summary}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
