//! Cross-crate integration tests: the driver session against a device on 127.0.0.1.

mod session;
