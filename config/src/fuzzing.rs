//! The fuzz target's entry point (`fuzz/fuzz_targets/config.rs`), replayed over its corpus by
//! `cargo test`. It panics on purpose when an invariant breaks.
#![allow(clippy::panic, clippy::expect_used)]

use crate::{ConfigError, load_str};

/// Any bytes as a configuration file: never a panic; an error names the file, and a violation
/// its key path; a configuration that loads writes back to TOML that loads to the same.
pub fn exercise_config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match load_str(text, "fuzz.toml") {
        Ok(cfg) => {
            let written = toml::to_string(&cfg).expect("a loaded configuration serialises");
            let again = load_str(&written, "again.toml")
                .unwrap_or_else(|e| panic!("written back, it does not load: {e}\n{written}"));
            assert_eq!(
                toml::to_string(&again).expect("serialises"),
                written,
                "the round trip changed the configuration"
            );
        }
        Err(e) => {
            assert!(e.to_string().starts_with("fuzz.toml: "), "{e}");
            if let ConfigError::Invalid { violations, .. } = &e {
                assert!(!violations.is_empty());
                for v in violations {
                    assert!(!v.key.is_empty() && !v.message.is_empty(), "{v:?}");
                    if let Some(line) = v.line {
                        assert!(line >= 1 && line <= text.lines().count().max(1), "{v:?}");
                    }
                }
            }
        }
    }
}
