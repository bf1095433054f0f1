//! Simulator speed.
fn main() {}
