#!/usr/bin/env bash
# Builds the pilepose .deb: the daemon without the simulator and the replay (what a machine runs),
# the tools, the systemd unit with its sysusers.d and tmpfiles.d entries, the example configuration
# as a conffile at /etc/pilepose/pileposed.toml, and the docs. Prints the .deb's path.
#
#   packaging/build-deb.sh            (installs cargo-deb first if it is missing)
#   sudo apt install ./target/debian/pilepose_*.deb
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo-deb >/dev/null; then
    echo "build-deb: installing cargo-deb" >&2
    cargo install --locked cargo-deb >&2
fi
# The packaged daemon: no simulator, no replay (its own build, so the default one is untouched).
cargo build --release -p pileposed --no-default-features >&2
cargo build --release -p pilepose-tools -p pilepose-view -p pilepose-bridge --bins >&2
# Stripped: the line tables the release profile keeps go into a separate -dbgsym package.
cargo deb -p pileposed --no-build --separate-debug-symbols --dbgsym --output target/debian/ >&2
ls -t target/debian/pilepose_*.deb | head -1
