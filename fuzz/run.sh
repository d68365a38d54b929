#!/usr/bin/env bash
# Reruns rcv-est's fuzz targets (cargo-fuzz / libFuzzer), each for N seconds.
#
#   fuzz/run.sh [SECONDS] [TARGET...]     default: 60 s, every target below
#   JOBS=2 fuzz/run.sh 600 csv_log nmea   two targets at a time
#
# Needs `cargo install cargo-fuzz`. On a stable toolchain the nightly-only
# flags are unlocked with RUSTC_BOOTSTRAP=1 (set here). Built without a
# sanitizer (the library is `#![forbid(unsafe_code)]`) and with debug
# assertions (overflow checks). The seeds are tracked in fuzz/seeds/TARGET/
# (the mcap ones are made here by fuzz/make_mcap_seeds.py, PyPI `mcap`, into
# fuzz/corpus/mcap/ when that holds none); the inputs libFuzzer finds go to
# fuzz/corpus/TARGET/ (not tracked: each run rebuilds and grows it, minimised
# afterwards with `cargo fuzz cmin`); crashes to fuzz/artifacts/TARGET/ (copy
# each into tests/data/fuzz-crashes/ for the regression test
# tests/it/badinput.rs). Logs: fuzz/target/logs/TARGET.log, one line per run
# in fuzz/target/logs/history.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-60}
shift || true
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
    TARGETS=(csv_log truth_csv mapping nmea vbo mcap)
fi
JOBS=${JOBS:-1}
export RUSTC_BOOTSTRAP=1
FLAGS=(-s none -a)
cargo fuzz build "${FLAGS[@]}"
mkdir -p fuzz/target/logs
# The mcap seeds: the first 3 messages of every topic of the tests/fixtures
# MCAP files and of two 5 s simulated logs (JSON and ROS 2), 25 files of
# 3-14 KiB. Without PyPI `mcap` the target starts from an empty corpus.
make_mcap_seeds() {
    ls fuzz/corpus/mcap/seed-* >/dev/null 2>&1 && return 0
    if ! python3 -c 'import mcap' 2>/dev/null; then
        echo "warning: no PyPI mcap (pip install mcap): the mcap target starts without seeds"
        return 0
    fi
    local sim=fuzz/target/seeds
    mkdir -p "$sim"
    cargo run -q -- simulate -q --force --scenario slalom --duration 5 \
        --format mcap -o "$sim/sim.mcap"
    cargo run -q -- simulate -q --force --scenario circle --duration 5 \
        --format mcap --ros2 -o "$sim/sim-ros2.mcap"
    python3 fuzz/make_mcap_seeds.py fuzz/corpus/mcap 3 tests/fixtures/mcap/*.mcap \
        "$sim/sim.mcap" "$sim/sim-ros2.mcap"
}
run_one() {
    local t=$1
    mkdir -p "fuzz/corpus/$t" "fuzz/seeds/$t"
    [ "$t" = mcap ] && make_mcap_seeds
    echo "fuzzing $t for $SECS s (log: fuzz/target/logs/$t.log)"
    local rc=0
    # MCAP inputs carry schemas and chunk headers: the seeds are 3-14 KiB.
    local max_len=4096
    [ "$t" = mcap ] && max_len=16384
    # New inputs go to the first directory; the tracked seeds are only read.
    cargo fuzz run "${FLAGS[@]}" "$t" "fuzz/corpus/$t" "fuzz/seeds/$t" -- \
        -max_total_time="$SECS" -max_len=$max_len -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 >"fuzz/target/logs/$t.log" 2>&1 || rc=$?
    grep -E "^(stat::number_of_executed_units|stat::new_units_added)" "fuzz/target/logs/$t.log" | sed "s/^/  $t: /" || true
    # One line per run in fuzz/target/logs/history.txt (for docs/reliability.md).
    local execs
    execs=$(grep -E "^stat::number_of_executed_units" "fuzz/target/logs/$t.log" | awk '{print $2}' || true)
    echo "$(date -u +%FT%TZ) $t ${SECS}s execs=${execs:-?} exit=$rc" >>fuzz/target/logs/history.txt
    if [ $rc -ne 0 ]; then
        echo "  $t: FAILED (exit $rc): see fuzz/target/logs/$t.log and fuzz/artifacts/$t/"
        return $rc
    fi
    cargo fuzz cmin "${FLAGS[@]}" "$t" "fuzz/corpus/$t" >>"fuzz/target/logs/$t.log" 2>&1 || true
}
status=0
if [ "$JOBS" -le 1 ]; then
    for t in "${TARGETS[@]}"; do run_one "$t" || status=1; done
else
    pids=()
    for t in "${TARGETS[@]}"; do
        run_one "$t" & pids+=($!)
        while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do sleep 1; done
    done
    for p in "${pids[@]}"; do wait "$p" || status=1; done
fi
exit $status
