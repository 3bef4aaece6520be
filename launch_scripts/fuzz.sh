#!/usr/bin/env bash
# Runs the libFuzzer targets under fuzz/ for a bounded time each:
#   allocate  arbitrary contact sets and wrenches through the core and the allocator
#   payload   arbitrary bytes as an iceoryx2 ContactState through the node's controller
#   scenario  arbitrary text as a `helicoid solve` scenario
# payload needs fuzz/'s feature `node` (helicoid-node: RustDDS, iceoryx2); allocate and
# scenario build without it. When payload is among the targets every target is built with the
# feature, so that one build of the dependencies serves all of them.
# Usage: launch_scripts/fuzz.sh [seconds per target, default 60] [target ...]
#        launch_scripts/fuzz.sh --build [target ...]   (build only: what a later run reuses)
# Environment: FUZZ_SANITIZER=address (default) | none  (none builds faster; the test
# command uses it for its short run: the fuzzed code is safe Rust apart from one
# read_unaligned of plain old data).
# cargo-fuzz needs nightly features; RUSTC_BOOTSTRAP=1 lets the stable toolchain
# provide them. The first build takes several minutes (instrumented dependencies).
# Exits non-zero on the first failing target; its reproducer is in fuzz/artifacts/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_ONLY=0
if [ "${1:-}" = --build ]; then
    BUILD_ONLY=1
    shift
    SECONDS_EACH=0
else
    SECONDS_EACH="${1:-60}"
    shift || true
fi
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(allocate payload scenario)
SANITIZER="${FUZZ_SANITIZER:-address}"
FEATURES=()
for t in "${TARGETS[@]}"; do [ "$t" != payload ] || FEATURES=(--features node); done
export PATH="$HOME/.cargo/bin:$PATH"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --version 0.13.2 --locked
cd "$ROOT/fuzz"
export RUSTC_BOOTSTRAP=1
if [ "$BUILD_ONLY" = 1 ]; then
    for t in "${TARGETS[@]}"; do
        echo "== fuzz build $t (sanitizer $SANITIZER) ==" >&2
        cargo fuzz build -O -s "$SANITIZER" "${FEATURES[@]}" "$t"
    done
    exit 0
fi
summary=()
for t in "${TARGETS[@]}"; do
    mkdir -p "corpus/$t"
    seeds=()
    [ -d "seeds/$t" ] && seeds=("seeds/$t")
    echo "== fuzz $t for ${SECONDS_EACH} s (sanitizer $SANITIZER) ==" >&2
    log="$(mktemp)"
    set +e
    cargo fuzz run -O -s "$SANITIZER" "${FEATURES[@]}" "$t" "corpus/$t" "${seeds[@]}" -- \
        -max_total_time="$SECONDS_EACH" -rss_limit_mb=4096 -print_final_stats=1 2>&1 | tee "$log" | grep -v '^#[0-9]' >&2
    rc=${PIPESTATUS[0]}
    set -e
    done_line="$(grep -E '^Done [0-9]+ runs' "$log" | tail -1 || true)"
    rm -f "$log"
    if [ "$rc" -ne 0 ]; then
        echo "fuzz $t FAILED (exit $rc); reproducer under fuzz/artifacts/$t/" >&2
        exit "$rc"
    fi
    summary+=("$t: ${done_line:-no summary}, corpus $(ls "corpus/$t" | wc -l) inputs")
done
echo "== fuzz summary ==" >&2
printf '%s\n' "${summary[@]}" >&2
