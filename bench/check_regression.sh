#!/usr/bin/env bash
# bench/check_regression.sh: the CI speed guard.
#
# Counts the instructions (valgrind callgrind, "Ir") that the release binary
# executes on fixed small workloads and fails when any count is more than
# THRESHOLD_PCT (default 25) % above the committed baseline bench/baseline.txt.
#
# Why instructions and not criterion times: on the shared 2-core CI machine
# the same kernel bench measured up to 2x apart between runs (see
# docs/performance.md, "How to measure"), so a 25 % time threshold would
# fail at random. Instruction counts of a deterministic workload repeat to
# within a few parts per million, so 25 % is a real regression. They do not
# see cache or branch effects, and they change with the compiler: the
# baseline records the rustc version and the script warns when it differs
# (refresh it with --update on the new toolchain).
#
# Workloads (sample-logs/slalom, 4144 IMU steps):
#   inspect        parse only;
#   fuse_forward   fuse --no-smooth --gps-latency 0 (forward filters);
#   fuse_default   fuse (latency estimated, RTS-smoothed).
#
# Usage: bench/check_regression.sh [--update]
# Env:   RCV_EST (binary; default target/release/rcv-est, built if missing),
#        THRESHOLD_PCT (default 25).
# Exit:  0 within the threshold, 1 regression (or a failed workload).
# Runtime: about a minute (installs valgrind with apt-get when missing).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${RCV_EST:-$ROOT/target/release/rcv-est}
BASE="$ROOT/bench/baseline.txt"
THRESHOLD_PCT=${THRESHOLD_PCT:-25}
UPDATE=0
[ "${1:-}" = "--update" ] && UPDATE=1

if ! command -v valgrind >/dev/null; then
  echo "check_regression: installing valgrind" >&2
  (apt-get update -qq && apt-get install -y -qq valgrind) >/dev/null
fi
if [ ! -x "$BIN" ]; then
  (cd "$ROOT" && cargo build --release --quiet)
fi
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
LOG="$ROOT/sample-logs/slalom"

# count NAME CMD...: instructions executed by CMD (all threads).
count() {
  local name=$1
  shift
  valgrind --tool=callgrind --callgrind-out-file="$TMP/$name.%p" "$@" >/dev/null 2>"$TMP/$name.err" || {
    echo "check_regression: workload $name failed:" >&2
    tail -5 "$TMP/$name.err" >&2
    exit 1
  }
  cat "$TMP/$name".[0-9]* | awk '/^totals:/ { s += $2 } END { printf "%.0f\n", s }'
}

declare -A NOW
NOW[inspect]=$(count inspect "$BIN" inspect "$LOG")
NOW[fuse_forward]=$(count fuse_forward "$BIN" -q fuse "$LOG" --no-smooth --gps-latency 0 -o "$TMP/fwd")
NOW[fuse_default]=$(count fuse_default "$BIN" -q fuse "$LOG" -o "$TMP/def")
RUSTC=$(rustc --version 2>/dev/null || echo "rustc unknown")

if [ "$UPDATE" = 1 ]; then
  {
    echo "# Instruction counts (valgrind callgrind Ir) of bench/check_regression.sh's workloads."
    echo "# toolchain: $RUSTC"
    echo "# recorded: $(date -u '+%Y-%m-%d') on $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
    for k in inspect fuse_forward fuse_default; do echo "$k ${NOW[$k]}"; done
  } >"$BASE"
  echo "check_regression: baseline written to $BASE"
  cat "$BASE"
  exit 0
fi

[ -f "$BASE" ] || { echo "check_regression: no $BASE (run with --update)" >&2; exit 1; }
if ! grep -qF "# toolchain: $RUSTC" "$BASE"; then
  echo "check_regression: warning: baseline recorded with $(grep '^# toolchain:' "$BASE" | cut -d: -f2-), now $RUSTC; counts may shift (refresh with --update)" >&2
fi
fail=0
printf '%-14s %15s %15s %9s\n' workload baseline now change
while read -r name base; do
  case "$name" in ''|\#*) continue ;; esac
  now=${NOW[$name]:-}
  [ -n "$now" ] || continue
  pct=$(awk -v a="$base" -v b="$now" 'BEGIN { printf "%+.2f", (b - a) * 100 / a }')
  status=ok
  if awk -v p="$pct" -v t="$THRESHOLD_PCT" 'BEGIN { exit !(p > t) }'; then
    status="REGRESSION (> +$THRESHOLD_PCT %)"
    fail=1
  fi
  printf '%-14s %15s %15s %8s%% %s\n' "$name" "$base" "$now" "$pct" "$status"
done <"$BASE"
exit $fail
