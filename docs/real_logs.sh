#!/usr/bin/env bash
# docs/real_logs.sh: issue 14's logs, fused as a user would (default config),
# scored against their references. Prints one Markdown row per log:
# fused RMS, raw fixes' RMS, their ratio, fixes rejected, whether the
# self-repair re-ran the log, and the forward run's (`--no-smooth`) RMS and
# whether it streamed. The output is committed in docs/real-logs.md.
#
# Logs: the bundled RAV4 minute (u-blox 10 Hz), the same without the `speed`,
# the `course` or both columns of its gps.csv, with the car's 0.5 Hz Qualcomm
# fixes (sample-logs/comma2k19-rav4-qcom/gps.csv), and simulated phone-grade
# logs (10 Hz IMU, 1 Hz fixes with a 1 s course/speed lag, hacc 2.5 × the
# 1-σ, one speed in all four wheel columns, the GPS 1.1 s early), three
# manoeuvres × seeds 1–3, with and without the fixes' course.
#
# Usage: docs/real_logs.sh [path/to/rcv-est]   (default: target/release/rcv-est)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${1:-$ROOT/target/release/rcv-est}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
RAV4="$ROOT/sample-logs/comma2k19-rav4"

# drop_columns SRC DST COLUMN...: the CSV SRC without the named columns.
drop_columns() {
  python3 - "$@" <<'PY'
import csv, sys
src, dst, drop = sys.argv[1], sys.argv[2], set(sys.argv[3:])
rows = list(csv.reader(open(src)))
keep = [i for i, h in enumerate(rows[0]) if h not in drop]
with open(dst, "w", newline="") as f:
    csv.writer(f).writerows([[r[i] for i in keep] for r in rows])
PY
}

# variant NAME GPS_CSV DROP...: the RAV4 log with another gps.csv and/or
# columns dropped.
variant() {
  local name=$1 gps=$2
  shift 2
  mkdir -p "$TMP/$name"
  cp "$RAV4"/{imu,wheels,steering,truth}.csv "$TMP/$name/"
  drop_columns "$gps" "$TMP/$name/gps.csv" "$@"
}

# row NAME LOG VEHICLE: fuses and prints the row.
row() {
  local name=$1 log=$2 vehicle=$3
  "$BIN" fuse "$log" --vehicle "$vehicle" --truth "$log/truth.csv" -o "$TMP/out-$name" --force -q
  "$BIN" fuse "$log" --vehicle "$vehicle" --truth "$log/truth.csv" -o "$TMP/fwd-$name" --force -q \
    --no-smooth
  python3 - "$name" "$TMP/out-$name/summary.json" "$TMP/fwd-$name/summary.json" <<'PY'
import json, sys
name, path, fwd = sys.argv[1], sys.argv[2], sys.argv[3]
s = json.load(open(path))
f = json.load(open(fwd))
c, r = s["cep"], s["cep_raw_gps"]
rep = "yes" if any("re-ran with" in w for w in s["warnings"]) else "no"
nees = c.get("nees_mean")
nees = f"{nees / 2:.2f}" if nees is not None else "—"
print(f"| {name} | {c['rms_m']:.3f} | {r['rms_m']:.3f} | {c['rms_m'] / r['rms_m']:.2f} "
      f"| {s['rejected_fixes']}/{s['samples']['gps']} | {nees} | {rep} "
      f"| {f['cep']['rms_m']:.3f} | {'streamed' if f.get('pipeline') else 'in memory'} |")
PY
}

echo "| log | RMS, m | raw fixes' RMS, m | ratio | rejected | NEES/dof | self-repair | --no-smooth: RMS, m | --no-smooth: pipeline |"
echo "|---|---|---|---|---|---|---|---|---|"
variant ublox "$RAV4/gps.csv"
variant no-speed "$RAV4/gps.csv" speed
variant no-course "$RAV4/gps.csv" course
variant no-speed-no-course "$RAV4/gps.csv" speed course
variant qcom "$ROOT/sample-logs/comma2k19-rav4-qcom/gps.csv"
for v in ublox no-speed no-course no-speed-no-course qcom; do
  row "rav4 $v" "$TMP/$v" rav4
done
for sc in straight-uturn slalom circle; do
  for seed in 1 2 3; do
    "$BIN" simulate --scenario "$sc" --seed "$seed" -o "$TMP/$sc-$seed" -q \
      --imu-rate 10 --gps-rate 1 --gps-course-lag 1 --single-speed \
      --hacc-scale 2.5 --gps-start-offset 1.1
    row "phone $sc seed $seed" "$TMP/$sc-$seed" rcv
  done
done
# The same phone-grade logs without the fixes' course: the initial heading
# then comes from two fixes, the heading from the gyro and the positions.
for sc in straight-uturn slalom circle; do
  for seed in 1 2 3; do
    mkdir -p "$TMP/nc-$sc-$seed"
    cp "$TMP/$sc-$seed"/*.csv "$TMP/nc-$sc-$seed/"
    drop_columns "$TMP/$sc-$seed/gps.csv" "$TMP/nc-$sc-$seed/gps.csv" course
    row "phone $sc seed $seed, no course" "$TMP/nc-$sc-$seed" rcv
  done
done
