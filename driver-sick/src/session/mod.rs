//! The TCP session (the live part).
