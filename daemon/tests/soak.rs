//! Half a simulated hour of faults of every kind against the daemon process (`pileposed soak`):
//! the accounting must be exact, the memory flat, no exit and no panic. The report is printed where
//! `cargo test` shows it. Half an hour (about 65 s here) fires every kind of fault 14–33 times, which
//! is what the accounting needs; the hour and the 8 hours are run by hand (docs/performance.md).

use serde_json::Value;
use std::process::Command;

fn note(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}

#[test]
fn half_an_hour_of_faults_is_ridden_through_with_exact_accounting() {
    let out = Command::new(env!("CARGO_BIN_EXE_pileposed"))
        .args(["soak", "--sim-minutes", "30", "--json", "--seed", "7"])
        .output()
        .expect("run pileposed soak");
    let text = String::from_utf8_lossy(&out.stdout);
    let r: Value = serde_json::from_str(text.trim())
        .unwrap_or_else(|e| panic!("{e}: {text}\n{}", String::from_utf8_lossy(&out.stderr)));
    note(&format!("soak report: {r}"));
    let n = |k: &str| r[k].as_u64().unwrap_or_else(|| panic!("{k} in {r}"));
    assert!(r["sim_hours"].as_f64().unwrap() >= 0.5, "{r}");
    // Faults of every kind fired.
    for kind in [
        "close",
        "stall",
        "power-cycle",
        "bad-checksum",
        "bad-length",
        "garbage",
        "fragment",
    ] {
        assert!(r["faults"][kind].as_u64().unwrap() >= 5, "{kind}: {r}");
    }
    assert_eq!(n("scans_lost"), n("scans_destroyed"), "{r}");
    assert_eq!(n("scans_received"), n("scans_sent_whole"), "{r}");
    assert_eq!(n("reconnects"), n("connection_faults"), "{r}");
    assert_eq!(n("device_restarts"), n("power_cycles"), "{r}");
    assert_eq!(n("duplicates"), 0);
    assert!(n("sweeps_scored") > 500, "{r}");
    assert!(r["crash"].is_null(), "{r}");
    assert_eq!(r["passed"], true, "{r}");
    assert_eq!(out.status.code(), Some(0));
}
