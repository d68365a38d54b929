#!/usr/bin/env bash
# bench/run.sh: whole-run benchmark of the release binary.
#
# What it measures, each on this machine in one run (docs/performance.md
# explains the numbers and holds the last measured table):
#   1. a 1-hour simulated log (circle, 100 Hz IMU) as CSV (and MCAP when
#      `simulate --format mcap` works; skipped otherwise) through
#        inspect                         (parse only),
#        fuse --no-smooth --gps-latency 0 (forward filters only),
#        fuse --no-smooth                 (forward output; the latency is
#                                          estimated, on smoothed passes),
#        fuse                             (default: smoothed),
#      IMU steps per second end to end (reading and writing included), by
#      wall time and by CPU (user + sys) time, and peak resident memory;
#   1b. a 10-minute simulated log (circle): the default run against one
#      forward pass with the latency given (issue 16's target: at most 2x),
#      by CPU and by wall time;
#   2. where the time of the forward run goes (perf, when installed):
#      parse / dynamics UKF / nav KF / write;
#      and the default run with the smoothers' steps kept in memory
#      (RCV_EST_SPILL_ABOVE_STEPS=never) against spilled to a temporary file;
#   3. the default run on a 4-hour log, spilled (the default there) and in
#      memory: peak memory (issue 16's target: <= 256 MB) and CPU time;
#      peak memory for a 10-hour log, forward and smoothed, and the bytes
#      per step they cost beyond the 1-hour runs;
#   4. a batch of N small logs (slalom, 41 s, seeds 1..N) with --jobs 1 and
#      --jobs 2: wall time ratio.
#
# Every row is the best (least CPU time) of REPEAT runs (default 3).
#
# With --filterpy, also runs bench/filterpy_pipeline.py --compare on the
# 10-minute log (≈ 2 min; needs `pip install filterpy numpy`): the same
# forward pipeline in FilterPy, its speed against rcv-est's forward pass and
# against the default run (issue 16's target: the default run at least 150x
# faster), and the largest differences of the forward estimates.
#
# Usage: bench/run.sh [--no-1h] [--no-4h] [--no-10h] [--no-batch] [--no-perf] [--batch N] [--repeat K] [--filterpy]
#        (--no-1h skips the 1-hour rows of 1, 2 and the 10-hour memory rows,
#        which need them; `--no-1h --no-4h --no-batch` runs the 10-minute
#        rows alone)
# Env:   RCV_EST (binary; default target/release/rcv-est, built if missing),
#        BENCH_DIR (work folder; default $TMPDIR/rcv-est-bench; logs are kept
#        there between runs and regenerated only when missing).
# Output: the results table on stdout and in $BENCH_DIR/results.md.
# Needs: GNU time (/usr/bin/time; apt-get install -y time), optionally perf.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${RCV_EST:-$ROOT/target/release/rcv-est}
WORK=${BENCH_DIR:-${TMPDIR:-/tmp}/rcv-est-bench}
H1ROWS=1 H4=1 LONG=1 BATCH=1 PERF=1 BATCH_N=200 REPEAT=3 FILTERPY=0
while [ $# -gt 0 ]; do
  case "$1" in
    --no-1h) H1ROWS=0 LONG=0 PERF=0 ;;
    --no-4h) H4=0 ;;
    --no-10h) LONG=0 ;;
    --no-batch) BATCH=0 ;;
    --no-perf) PERF=0 ;;
    --batch) shift; BATCH_N=$1 ;;
    --repeat) shift; REPEAT=$1 ;;
    --filterpy) FILTERPY=1 ;;
    -h|--help) sed -n '2,45p' "$0"; exit 0 ;;
    *) echo "bench/run.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

if [ ! -x /usr/bin/time ]; then
  echo "bench/run.sh: GNU time missing; installing it (apt-get install -y time)" >&2
  apt-get install -y time >/dev/null
fi
if [ ! -x "$BIN" ]; then
  (cd "$ROOT" && cargo build --release)
fi
mkdir -p "$WORK"
RES="$WORK/results.md"
: >"$RES"
say() { echo "$@" | tee -a "$RES"; }

# measure NAME STEPS CMD...: runs CMD under GNU time REPEAT times, appends
# a table row for the run with the least CPU time (the VM's steal time makes
# single runs vary by up to 1.5x; the least is the closest to what the
# program itself costs). $WORK/time.txt keeps that run's numbers.
measure() {
  local name=$1 steps=$2
  shift 2
  local tf="$WORK/time.txt" best="" k
  for k in $(seq 1 "$REPEAT"); do
    if ! /usr/bin/time -f "%e %U %S %M" -o "$WORK/time.try" "$@" >/dev/null 2>"$WORK/stderr.txt"; then
      say "| $name | failed: $(tail -1 "$WORK/stderr.txt") | | | | | |"
      return 0
    fi
    if [ -z "$best" ] || awk -v a="$(cat "$WORK/time.try")" -v b="$best" 'BEGIN {
        split(a, x, " "); split(b, y, " "); exit !(x[2] + x[3] < y[2] + y[3]) }'; then
      best=$(cat "$WORK/time.try")
    fi
  done
  echo "$best" >"$tf"
  read -r wall user sys rss_kb <"$tf"
  awk -v n="$name" -v s="$steps" -v w="$wall" -v u="$user" -v y="$sys" -v k="$rss_kb" 'BEGIN {
    cpu = u + y; if (w < 0.001) w = 0.001; if (cpu < 0.001) cpu = 0.001;
    printf "| %s | %d | %.2f | %.2f | %.0f | %.0f | %.1f | %.0f |\n", n, s, w, cpu, s / w, s / cpu, k / 1024, k * 1024 / s
  }' | tee -a "$RES"
  echo "$rss_kb" >"$WORK/last_rss_kb"
}

steps_of() { echo $(($(wc -l <"$1/imu.csv") - 1)); }

gen() { # gen DIR DURATION [extra args]
  local dir=$1 dur=$2
  shift 2
  if [ ! -f "$dir/imu.csv" ] && [ ! -f "$dir" ]; then
    "$BIN" -q simulate --scenario circle --duration "$dur" -o "$dir" "$@" >/dev/null
  fi
}

H1="$WORK/circle-1h"
MCAP="$WORK/circle-1h.mcap"
MCAP_OK=0
if [ "$H1ROWS" = 1 ]; then
  gen "$H1" 3600
  S1=$(steps_of "$H1")
fi
if [ "$H1ROWS" = 1 ] && { [ -f "$MCAP" ] || "$BIN" -q simulate --scenario circle --duration 3600 --format mcap -o "$MCAP" >/dev/null 2>"$WORK/mcap.err"; }; then
  MCAP_OK=1
fi

say "## rcv-est whole-run benchmark"
say ""
say "$(date -u '+%Y-%m-%d %H:%M UTC'), $("$BIN" --version), $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), load average $(cut -d' ' -f1-3 /proc/loadavg)"
say ""
say "| run | IMU steps | wall s | CPU s | steps/s (wall) | steps/s (CPU) | peak RSS MB | peak bytes/step |"
say "|---|---:|---:|---:|---:|---:|---:|---:|"
O="$WORK/out"
if [ "$H1ROWS" = 1 ]; then
measure "1 h CSV: inspect (parse only)" "$S1" "$BIN" inspect "$H1"
measure "1 h CSV: fuse --no-smooth --gps-latency 0" "$S1" "$BIN" -q fuse "$H1" --no-smooth --gps-latency 0 -o "$O/fwd" --force
RSS_FWD_1H=$(cat "$WORK/last_rss_kb")
measure "1 h CSV: fuse --no-smooth (latency estimated)" "$S1" "$BIN" -q fuse "$H1" --no-smooth -o "$O/fwd-lat" --force
measure "1 h CSV: fuse (smoothed, latency estimated)" "$S1" "$BIN" -q fuse "$H1" -o "$O/smooth" --force
RSS_SM_1H=$(cat "$WORK/last_rss_kb")
measure "1 h CSV: fuse --gps-latency 0 (smoothed)" "$S1" "$BIN" -q fuse "$H1" --gps-latency 0 -o "$O/smooth0" --force
measure "1 h CSV: fuse, steps spilled (RCV_EST_SPILL_ABOVE_STEPS=0)" "$S1" env RCV_EST_SPILL_ABOVE_STEPS=0 "$BIN" -q fuse "$H1" -o "$O/smooth-spill" --force
measure "1 h CSV: fuse, steps in memory (RCV_EST_SPILL_ABOVE_STEPS=never)" "$S1" env RCV_EST_SPILL_ABOVE_STEPS=never "$BIN" -q fuse "$H1" -o "$O/smooth-mem" --force
if ! cmp -s "$O/smooth-spill/estimates.csv" "$O/smooth-mem/estimates.csv"; then
  say "| estimates.csv spilled vs in memory | DIFFER | | | | | | |"
fi
if [ "$MCAP_OK" = 1 ]; then
  measure "1 h MCAP: inspect (parse only)" "$S1" "$BIN" inspect "$MCAP"
  measure "1 h MCAP: fuse --no-smooth --gps-latency 0" "$S1" "$BIN" -q fuse "$MCAP" --no-smooth --gps-latency 0 -o "$O/mcap-fwd" --force
  measure "1 h MCAP: fuse (smoothed, latency estimated)" "$S1" "$BIN" -q fuse "$MCAP" -o "$O/mcap-smooth" --force
else
  say "| 1 h MCAP | skipped: $(tail -1 "$WORK/mcap.err" | sed 's/|/\//g') | | | | | | |"
fi
fi

M10="$WORK/circle-10min"
gen "$M10" 600
SM10=$(steps_of "$M10")
measure "10 min CSV: fuse --no-smooth --gps-latency 0" "$SM10" "$BIN" -q fuse "$M10" --no-smooth --gps-latency 0 -o "$O/fwd-10min" --force
T_FWD=$(cat "$WORK/time.txt")
measure "10 min CSV: fuse (default)" "$SM10" "$BIN" -q fuse "$M10" -o "$O/def-10min" --force
T_DEF=$(cat "$WORK/time.txt")
say ""
awk -v a="$T_FWD" -v b="$T_DEF" 'BEGIN { split(a, f, " "); split(b, d, " ");
  printf "10 min log: default run / forward pass with the latency given = %.2f by CPU time, %.2f by wall time (target: at most 2).\n",
    (d[2] + d[3]) / (f[2] + f[3]), d[1] / f[1] }' | tee -a "$RES"
say ""
if [ "$H4" = 1 ]; then
  H4D="$WORK/circle-4h"
  gen "$H4D" 14400
  S4=$(steps_of "$H4D")
  measure "4 h CSV: fuse (default: smoothed, latency estimated, steps spilled)" "$S4" "$BIN" -q fuse "$H4D" -o "$O/smooth4" --force
  measure "4 h CSV: fuse, steps in memory (RCV_EST_SPILL_ABOVE_STEPS=never)" "$S4" env RCV_EST_SPILL_ABOVE_STEPS=never "$BIN" -q fuse "$H4D" -o "$O/smooth4-mem" --force
fi

if [ "$LONG" = 1 ]; then
  H10="$WORK/circle-10h"
  gen "$H10" 36000
  S10=$(steps_of "$H10")
  measure "10 h CSV: fuse --no-smooth --gps-latency 0" "$S10" "$BIN" -q fuse "$H10" --no-smooth --gps-latency 0 -o "$O/fwd10" --force
  RSS_FWD_10H=$(cat "$WORK/last_rss_kb")
  measure "10 h CSV: fuse (smoothed, latency estimated)" "$S10" "$BIN" -q fuse "$H10" -o "$O/smooth10" --force
  RSS_SM_10H=$(cat "$WORK/last_rss_kb")
  say ""
  awk -v a="$RSS_FWD_1H" -v b="$RSS_FWD_10H" -v c="$RSS_SM_1H" -v d="$RSS_SM_10H" -v s1="$S1" -v s10="$S10" 'BEGIN {
    printf "Marginal memory per IMU step (10 h minus 1 h): forward %.0f bytes/step, smoothed %.0f bytes/step.\n",
      (b - a) * 1024 / (s10 - s1), (d - c) * 1024 / (s10 - s1) }' | tee -a "$RES"
fi

if [ "$PERF" = 1 ] && command -v perf >/dev/null && perf record -o /dev/null true >/dev/null 2>&1; then
  say ""
  say "Where the time of \`fuse --no-smooth --gps-latency 0\` (1 h CSV) goes (perf, inclusive %):"
  say ""
  perf record -q -F 499 --call-graph dwarf,16384 -o "$WORK/perf.data" \
    "$BIN" -q fuse "$H1" --no-smooth --gps-latency 0 -o "$O/perf" --force >/dev/null 2>&1
  perf report -i "$WORK/perf.data" --children --stdio -g none --percent-limit 0.5 2>/dev/null >"$WORK/perf.txt"
  pct() { # summed inclusive % of the functions matching an extended regex; "< 0.5%" when inlined away or below the report's limit
    grep -E "\] ($1)( |$)" "$WORK/perf.txt" | awk '{ s += $1 } END { if (s > 0) printf "%.1f%%\n", s; else print "< 0.5%" }'
  }
  # The streamed forward path: each stage's entry points (they do not call each other).
  say "| stage | functions | time % |"
  say "|---|---|---:|"
  say "| parse | \`CsvStream::{peek, next}\` | $(pct '<rcv_est::io::csv::by_row::CsvStream<T> as rcv_est::pipeline::streamed::sources::Source<T>>::(peek|next)') |"
  say "| dynamics UKF | \`DynFilter::{imu, gps, wheels, steer}\` | $(pct 'rcv_est::estimator::dynamics::event_loop::DynFilter<.*>::(imu|gps|wheels|steer)') |"
  say "| nav KF | \`NavFilter\` methods | $(pct 'rcv_est::estimator::nav::NavFilter::[a-z_]+') |"
  say "| rows (WGS-84 lat/lon per row) | \`estimator::estimate_row\` | $(pct 'rcv_est::estimator::rows::estimate_row') |"
  say "| write estimates.csv | \`io::estimates::push_row\` | $(pct 'rcv_est::io::estimates::push_row') |"
  say ""
  say "Top self-time functions:"
  say ""
  perf report -i "$WORK/perf.data" --no-children --stdio -g none --percent-limit 2 2>/dev/null |
    grep -v '^#' | grep -v '^$' | awk '{ $2=""; $3=""; $4=""; print "    " $0 }' | head -15 | tee -a "$RES"
fi

if [ "$BATCH" = 1 ]; then
  B="$WORK/batch-$BATCH_N"
  mkdir -p "$B/logs"
  for i in $(seq 1 "$BATCH_N"); do
    d=$(printf '%s/logs/s%03d' "$B" "$i")
    [ -f "$d/imu.csv" ] || "$BIN" -q simulate --scenario slalom --seed "$i" -o "$d" >/dev/null
  done
  SB=0
  for d in "$B"/logs/*; do SB=$((SB + $(steps_of "$d"))); done
  say ""
  say "Batch: $BATCH_N slalom logs (41 s each), \`fuse logs/* -o out --jobs N\` (default: smoothed, latency estimated):"
  say ""
  say "| run | IMU steps | wall s | CPU s | steps/s (wall) | steps/s (CPU) | peak RSS MB | peak bytes/step |"
  say "|---|---:|---:|---:|---:|---:|---:|---:|"
  measure "batch --jobs 1" "$SB" "$BIN" -q fuse "$B"/logs/* -o "$B/out1" --jobs 1 --force
  w1=$(cut -d' ' -f1 "$WORK/time.txt")
  measure "batch --jobs 2" "$SB" "$BIN" -q fuse "$B"/logs/* -o "$B/out2" --jobs 2 --force
  w2=$(cut -d' ' -f1 "$WORK/time.txt")
  say ""
  awk -v a="$w1" -v b="$w2" 'BEGIN { printf "Wall time --jobs 1 / --jobs 2 = %.2f (ideal on 2 idle cores: 2.00).\n", a / b }' | tee -a "$RES"
  if cmp -s "$B/out1/s001/estimates.csv" "$B/out2/s001/estimates.csv"; then
    say "estimates.csv of --jobs 1 and --jobs 2 are byte-identical."
  else
    say "estimates.csv of --jobs 1 and --jobs 2 DIFFER."
  fi
fi
if [ "$FILTERPY" = 1 ]; then
  say ""
  say "FilterPy, the same forward pipeline on the 10 min CSV log (\`bench/filterpy_pipeline.py --compare\`):"
  say ""
  python3 "$ROOT/bench/filterpy_pipeline.py" "$M10" -o "$WORK/filterpy.csv" --rcv-est "$BIN" --compare 2>&1 |
    sed 's/^/    /' | tee -a "$RES"
  say ""
  sed -n 's/^ *speed ratio rcv-est default run \/ FilterPy (forward only) = \(.*\)$/10 min log: FilterPy pipeline \/ default run = \1 (target: at least 150x)./p' "$RES" | tail -1 | tee -a "$RES"
fi
echo "results: $RES" >&2
