//! Writes the configuration reference to stdout:
//! `cargo run -q -p pilepose-config --example reference > docs/configuration.md`.

fn main() {
    print!(
        "{}",
        pilepose_config::reference::markdown(include_str!("../example.toml"))
    );
}
