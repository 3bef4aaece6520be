#!/usr/bin/env bash
# Runs the libFuzzer targets under fuzz/ for a bounded time each:
#   allocate  arbitrary contact sets and wrenches through the core and the allocator
#   payload   arbitrary bytes as an iceoryx2 ContactState through the node's controller
#   scenario  arbitrary text as a `helicoid solve` scenario
# Usage: launch_scripts/fuzz.sh [seconds per target, default 60] [target ...]
# cargo-fuzz needs nightly features; RUSTC_BOOTSTRAP=1 lets the stable toolchain
# provide them. The first build takes several minutes (sanitizer-instrumented deps).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SECONDS_EACH="${1:-60}"
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(allocate payload scenario)
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
cd "$ROOT/fuzz"
export RUSTC_BOOTSTRAP=1
for t in "${TARGETS[@]}"; do
    mkdir -p "corpus/$t"
    seeds=()
    [ -d "seeds/$t" ] && seeds=("seeds/$t")
    echo "== fuzz $t for ${SECONDS_EACH} s ==" >&2
    cargo fuzz run -O "$t" "corpus/$t" "${seeds[@]}" -- -max_total_time="$SECONDS_EACH" -rss_limit_mb=4096
done
