//! Shared helpers for pilepose integration tests.
