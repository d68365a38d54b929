#!/usr/bin/env bash
# bench/big_mcap.sh: the large-MCAP read benchmark (throughput and peak
# memory of `read_log` on a big MCAP file; examples/bench_big_mcap.rs).
#
# Usage: bench/big_mcap.sh [FILE] [MB] [BLOB_KB]
#   FILE     the MCAP to write and read (default $TMPDIR/rcv-est-big.mcap)
#   MB       its size in megabytes (default 1000)
#   BLOB_KB  a 10 Hz /camera message of this many KiB the reader skips (default 0)
set -euo pipefail
cd "$(dirname "$0")/.."
file=${1:-${TMPDIR:-/tmp}/rcv-est-big.mcap}
mb=${2:-1000}
blob=${3:-0}
cargo build --release --example bench_big_mcap
bin=target/release/examples/bench_big_mcap
"$bin" generate "$file" "$mb" "$blob"
if [ -x /usr/bin/time ]; then
    /usr/bin/time -v "$bin" read "$file" 2>&1 | grep -E "BENCH|Maximum resident"
else
    "$bin" read "$file"
fi
