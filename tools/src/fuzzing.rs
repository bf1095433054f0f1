//! The fuzz target's entry point for pile-eval's cloud readers (`fuzz/fuzz_targets/cloud.rs`),
//! replayed over its corpus by `cargo test`. It panics on purpose when an invariant breaks.
#![allow(clippy::panic, clippy::expect_used)]

use crate::cloudfile;

/// Any bytes as a PLY, PCD or XYZ file (the first byte picks which name the file gets, so each
/// reader sees every input): never a panic and never an allocation the bytes cannot back; what
/// loads is finite points only; an error names the file.
pub fn exercise_cloud(data: &[u8]) {
    let Some((&pick, bytes)) = data.split_first() else {
        return;
    };
    let name = ["fuzz.ply", "fuzz.pcd", "fuzz.xyz"][usize::from(pick % 3)];
    match cloudfile::parse(bytes, name) {
        Ok(points) => {
            assert!(
                points.iter().all(|p| p.is_finite()),
                "{name}: a non-finite point was returned"
            );
            // Every point takes at least one byte of the file.
            assert!(
                points.len() <= bytes.len(),
                "{name}: {} points",
                points.len()
            );
        }
        Err(e) => assert!(e.to_string().starts_with(name), "{e}"),
    }
}
