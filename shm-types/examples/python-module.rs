//! Writes the Python module of pilepose's payloads to stdout:
//! `cargo run -q -p shm-types --example python-module > examples/python/pilepose_shm.py`.

fn main() {
    print!("{}", shm_types::python::module());
}
