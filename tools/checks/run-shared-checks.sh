#!/usr/bin/env bash
# Runs the independent Python checks in ../shared/checks against freshly built release binaries,
# so a stale target/release can't be what they judge. check_world_frame.py needs numpy, which is
# installed from PyPI into a virtual environment of its own (no system packages touched).
#
#   tools/checks/run-shared-checks.sh            # shared data next to the repository
#   PILEPOSE_SHARED=/path/to/shared tools/checks/run-shared-checks.sh
#
# Exit status: 0 when every check holds, 1 when one does not, 2 when the shared files are missing.
set -uo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
shared=${PILEPOSE_SHARED:-$repo/../shared}
if [ ! -d "$shared/checks" ] || [ ! -d "$shared/data/sick" ]; then
    echo "run-shared-checks: no checks or data under $shared (set PILEPOSE_SHARED)" >&2
    exit 2
fi
cargo build --release -q --manifest-path "$repo/Cargo.toml" -p pilepose-tools \
    --bin telegram-dump --bin pile-eval || exit 1
bin=${CARGO_TARGET_DIR:-$repo/target}/release
venv=${PILEPOSE_CHECKS_VENV:-${TMPDIR:-/tmp}/pilepose-checks-venv}
if ! "$venv/bin/python" -c 'import numpy' 2>/dev/null; then
    python3 -m venv "$venv" && "$venv/bin/pip" install -q numpy || exit 1
fi
data=$shared/data/sick
failed=0
run() {
    echo "== $*"
    (cd "$shared/checks" && "$@") || failed=1
}
run python3 check_dump.py --dump "$bin/telegram-dump" "$data"/*.json "$data"/*.pcapng \
    "$data"/*.txt "$data"/*.stream "$data"/*.hex
run python3 corrupt_check.py --dump "$bin/telegram-dump" \
    "$data/sick_scan_xd__20210302_lms511.pcapng.json"
run python3 check_score_contract.py --eval "$bin/pile-eval"
run "$venv/bin/python" check_world_frame.py --eval "$bin/pile-eval"
if [ "$failed" = 0 ]; then echo "every shared check holds"; else echo "a shared check failed"; fi
exit "$failed"
