//! Scorer benchmarks (filled in below).
fn main() {}
