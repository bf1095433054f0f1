//! Thirty broken configuration files, as a user would write them: each is rejected, and the error
//! names the file, the key path and the line (or the byte offset) where it went wrong.

use pilepose_config::{ConfigError, load};
use std::path::PathBuf;

/// A directory of this test process's own, one per case (the tests run on threads at once, so
/// none removes another's); [`error_of`] removes it again.
fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("pilepose-badcfg-{}-{name}", std::process::id()))
}

/// Writes `bytes`, loads the file, and returns the error's text (which must name the file).
fn error_of(name: &str, bytes: &[u8]) -> (ConfigError, String) {
    let dir = scratch(name);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, bytes).unwrap();
    let path = path.to_str().unwrap().to_owned();
    let e = load(&path);
    std::fs::remove_dir_all(&dir).unwrap();
    let e = e.expect_err(name);
    let text = e.to_string();
    assert!(
        text.starts_with(&path),
        "{name}: the error names the file: {text}"
    );
    (e, text)
}

/// (name, file text, what the error must say: key path and line).
const CASES: &[(&str, &str, &[&str])] = &[
    // Wrong types (toml's message: line and column).
    (
        "address-number",
        "[lidar]\naddress = 2112\n",
        &["line 2", "address"],
    ),
    (
        "rssi-string",
        "[lidar]\nrssi = \"yes\"\n",
        &["line 2", "rssi"],
    ),
    (
        "top-k-float",
        "[scorer]\ntop-k = 2.5\n",
        &["line 2", "top-k"],
    ),
    (
        "position-short",
        "[mount]\ntilt-axis-position = [0.0, 3.0]\n",
        &["line 2", "tilt-axis-position"],
    ),
    (
        "weights-string",
        "[scorer.ranking.weights]\nD = \"one\"\n",
        &["line 2", "D"],
    ),
    (
        "voxel-bool",
        "[scorer.cloud]\nvoxel-m = true\n",
        &["line 2", "voxel-m"],
    ),
    // Unknown keys, tables and values.
    (
        "unknown-key",
        "[lidar]\naddres = \"1.2.3.4:2112\"\n",
        &["line 2", "addres"],
    ),
    (
        "unknown-table",
        "[lidarr]\naddress = \"1.2.3.4:2112\"\n",
        &["line 1", "lidarr"],
    ),
    (
        "unknown-scorer-key",
        "[scorer.bucket]\nwidth = 2.5\n",
        &["line 2", "width"],
    ),
    (
        "unknown-source",
        "[tilt]\nsource = \"gyro\"\n",
        &["line 2", "gyro"],
    ),
    (
        "unknown-dialect",
        "[lidar]\ndialect = \"C\"\n",
        &["line 2", "dialect"],
    ),
    (
        "unknown-method",
        "[scorer.ranking.weights]\nE = 1.0\n",
        &["line 2", "E"],
    ),
    // Syntax.
    ("unclosed-table", "[lidar\naddress = \"x\"\n", &["line 1"]),
    (
        "unclosed-string",
        "[lidar]\naddress = \"192.168.0.1:2112\n",
        &["line 2"],
    ),
    (
        "duplicate-key",
        "[lidar]\nrssi = true\nrssi = false\n",
        &["line 3", "rssi"],
    ),
    ("no-value", "[tilt]\ndirection =\n", &["line 2"]),
    // Values out of range (validation: key path and line).
    (
        "bad-address",
        "[lidar]\naddress = \"lidar-without-port\"\n",
        &["line 2", "lidar.address"],
    ),
    (
        "short-hash",
        "[lidar]\npassword-hash = \"123\"\n",
        &["line 2", "lidar.password-hash"],
    ),
    (
        "negative-ticks",
        "[tilt]\nticks-per-rad = -1.0\n",
        &["line 2", "tilt.ticks-per-rad"],
    ),
    (
        "direction-2",
        "[tilt]\n\ndirection = 2\n",
        &["line 3", "tilt.direction"],
    ),
    (
        "backoff-order",
        "[lidar]\nbackoff-initial-s = 5.0\nbackoff-max-s = 1.0\n",
        &["line 3", "lidar.backoff-max-s"],
    ),
    (
        "top-k-40",
        "# top-k is 1 to 16\n[scorer]\ntop-k = 40\n",
        &["line 3", "scorer.top-k"],
    ),
    (
        "voxel-zero",
        "[scorer.cloud]\nvoxel-m = 0.0\n",
        &["line 2", "scorer.cloud.voxel-m"],
    ),
    (
        "max-range-below-min",
        "[scorer]\nmin-range-m = 5.0\nmax-range-m = 2.0\n",
        &["scorer.max-range-m"],
    ),
    (
        "no-method-weighted",
        "[scorer.ranking.weights]\nD = 0.0\n",
        &["line 1", "scorer.ranking.weights"],
    ),
    (
        "udp-source-not-ip",
        "[tilt]\nsource = \"udp\"\nudp-source = \"encoder.local\"\n",
        &["line 3", "tilt.udp-source"],
    ),
    // A mount that is not a rotation.
    (
        "quaternion-not-unit",
        "[mount]\ntilt-axis-quaternion = [0.0, 0.0, 0.0, 2.0]\n",
        &["line 2", "mount.tilt-axis-quaternion"],
    ),
    (
        "quaternion-zero",
        "[mount]\ntilt-axis-quaternion = [0.0, 0.0, 0.0, 0.0]\n",
        &["line 2", "mount.tilt-axis-quaternion"],
    ),
    (
        "quaternion-and-rpy",
        "[mount]\ntilt-axis-rpy-deg = [0.0, 5.0, 0.0]\ntilt-axis-quaternion = [0.0, 0.0, 0.0, 1.0]\n",
        &["line 3", "not both"],
    ),
];

#[test]
fn each_broken_file_is_rejected_with_its_key_path_and_line() {
    for (name, text, wants) in CASES {
        let (_, message) = error_of(name, text.as_bytes());
        for want in *wants {
            assert!(message.contains(want), "{name}: {want:?} not in {message}");
        }
    }
}

#[test]
fn a_missing_file_and_binary_garbage_are_rejected_with_where() {
    let missing = scratch("missing").join("does-not-exist.toml");
    let e = load(missing.to_str().unwrap()).unwrap_err();
    assert!(matches!(e, ConfigError::Read { .. }), "{e}");
    assert!(
        e.to_string().contains("does-not-exist.toml: cannot read"),
        "{e}"
    );
    // Binary garbage: not UTF-8 at byte 9, on line 2.
    let (e, text) = error_of("binary", b"[lidar]\nr\xff\xfe\x00ssi = 1\n");
    assert!(matches!(e, ConfigError::Syntax { .. }));
    assert!(text.contains("byte offset 9 (line 2)"), "{text}");
    // UTF-8 but not TOML at all.
    let (_, text) = error_of("png", b"\x89PNG-ish but valid UTF-8? no\n");
    assert!(text.contains("byte offset 0"), "{text}");
}

#[test]
fn all_violations_in_one_file_come_together_each_with_its_line() {
    let (e, text) = error_of(
        "several",
        b"[lidar]\naddress = \"nope\"\n\n[tilt]\nticks-per-rad = 0.0\n[scorer]\ntop-k = 0\n",
    );
    let ConfigError::Invalid { violations, .. } = &e else {
        panic!("{e}")
    };
    let got: Vec<(&str, Option<usize>)> = violations
        .iter()
        .map(|v| (v.key.as_str(), v.line))
        .collect();
    assert_eq!(
        got,
        [
            ("lidar.address", Some(2)),
            ("tilt.ticks-per-rad", Some(5)),
            ("scorer.top-k", Some(7))
        ]
    );
    assert!(text.contains("3 problems"), "{text}");
}
