#!/usr/bin/env bash
# docs/smooth_vs_forward.sh: the smoothed default against the forward filter
# when the fixes carry a constant bias no filter can observe. The output is
# committed in docs/real-logs.md ("Smoothed against forward").
#
# 1. The bundled RAV4 minute as it is and with every fix moved by a constant
#    offset (E, N m): (+0.39, +0.10) takes out the fixes' mean offset from
#    the reference, (+0.78, +0.20) turns it round, (−0.39, −0.10) doubles it.
#    One row per offset and run: RMS against the reference (and its E, N
#    parts), the track's mean offset from its own fixes (E, N), and from the
#    reference.
# 2. Simulated logs (3 manoeuvres × seeds 1–5, the GPS 0.1 s late on top of
#    the simulator's Gauss–Markov error) with a constant offset of every fix:
#    the mean RMS, smoothed and forward, and on how many logs each is better.
#
# The forward runs are `fuse --no-smooth --format csv,tum`: a second format
# keeps the run in memory, where the self-repair runs whole, with its
# course-blind probe, as in the smoothed default (`fuse --no-smooth` with
# only CSV output streams, and goes in memory only when its self-check
# fails or its course and speed have a delay of their own).
#
# Usage: docs/smooth_vs_forward.sh [path/to/rcv-est]   (default: target/release/rcv-est)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${1:-$ROOT/target/release/rcv-est}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
RAV4="$ROOT/sample-logs/comma2k19-rav4"

# offset SRC DST DE DN: the log SRC with every fix moved DE m east, DN m north.
offset() {
  mkdir -p "$2"
  cp "$1"/*.csv "$2/"
  python3 - "$1/gps.csv" "$2/gps.csv" "$3" "$4" <<'PY'
import csv, math, sys
src, dst, de, dn = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
rows = list(csv.reader(open(src)))
ilat, ilon = rows[0].index("lat"), rows[0].index("lon")
R = 6378137.0  # a sub-millimetre approximation over a metre
for r in rows[1:]:
    lat = float(r[ilat])
    r[ilat] = f"{float(r[ilat]) + math.degrees(dn / R):.10f}"
    r[ilon] = f"{float(r[ilon]) + math.degrees(de / (R * math.cos(math.radians(lat)))):.10f}"
with open(dst, "w", newline="") as f:
    csv.writer(f).writerows(rows)
PY
}

# both LOG VEHICLE: fuses LOG smoothed (OUT-sm) and forward (OUT-fwd).
both() {
  "$BIN" fuse "$1" --vehicle "$2" --truth "$1/truth.csv" -o "$1-sm" --force -q
  "$BIN" fuse "$1" --vehicle "$2" --truth "$1/truth.csv" -o "$1-fwd" --force -q \
    --no-smooth --format csv,tum
}

# offsets LOG RUN: the run's RMS and mean offsets (E, N m) from its fixes
# (at their stamps minus the run's latency) and from the reference.
offsets() {
  python3 - "$1" "$2" <<'PY'
import csv, json, math, sys
log, run = sys.argv[1], sys.argv[2]
def rd(p):
    rows = list(csv.DictReader(open(p)))
    return {k: [float(r[k]) if r[k] != "" else math.nan for r in rows] for k in rows[0]}
s = json.load(open(run + "/summary.json"))
est, gps, ref = rd(run + "/estimates.csv"), rd(log + "/gps.csv"), rd(log + "/truth.csv")
lat0, lon0, R = ref["lat"][0], ref["lon"][0], 6378137.0
def en(lat, lon):
    return (math.radians(lon - lon0) * R * math.cos(math.radians(lat0)), math.radians(lat - lat0) * R)
def interp(t, ts, v):
    import bisect
    i = min(max(bisect.bisect(ts, t), 1), len(ts) - 1)
    w = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
    return v[i - 1] + w * (v[i] - v[i - 1])
E = [en(a, b) for a, b in zip(est["lat"], est["lon"])]
ee, eN = [p[0] for p in E], [p[1] for p in E]
def diffs(ts, lat, lon):
    return [(interp(t, est["t"], ee) - en(a, b)[0], interp(t, est["t"], eN) - en(a, b)[1])
            for t, a, b in zip(ts, lat, lon) if est["t"][0] <= t <= est["t"][-1]]
mean = lambda v: sum(v) / len(v)
lat_s = s["estimated"]["gps_latency_s"] or 0.0
fix = diffs([t - lat_s for t in gps["t"]], gps["lat"], gps["lon"])
ref = diffs(ref["t"], ref["lat"], ref["lon"])
fe, fn = mean([x for x, _ in fix]), mean([y for _, y in fix])
re_, rn = mean([x for x, _ in ref]), mean([y for _, y in ref])
se, sn = (math.sqrt(mean([p[i] ** 2 for p in ref])) for i in (0, 1))
print(f"{s['cep']['rms_m']:.3f} ({se:.3f}, {sn:.3f}) | {fe:+.2f}, {fn:+.2f} | {re_:+.2f}, {rn:+.2f}")
PY
}

echo "| RAV4 fixes moved (E, N m) | fixes' RMS, m | smoothed: RMS (E, N), m | smoothed − its fixes (E, N m) | smoothed − reference | forward: RMS (E, N), m | forward − its fixes | forward − reference |"
echo "|---|---|---|---|---|---|---|---|"
for o in "0 0" "0.39 0.10" "0.78 0.20" "-0.39 -0.10"; do
  set -- $o
  d="$TMP/rav4_$1_$2"
  offset "$RAV4" "$d" "$1" "$2"
  both "$d" rav4
  raw=$(python3 -c "import json; print(f\"{json.load(open('$d-sm/summary.json'))['cep_raw_gps']['rms_m']:.3f}\")")
  echo "| $1, $2 | $raw | $(offsets "$d" "$d-sm") | $(offsets "$d" "$d-fwd") |"
done

echo
echo "| simulated, fixes moved (E, N m) | smoothed: mean RMS, m | forward: mean RMS, m | smoothed better on |"
echo "|---|---|---|---|"
for sc in straight-uturn slalom circle; do
  for seed in 1 2 3 4 5; do
    "$BIN" simulate --scenario "$sc" --seed "$seed" --gps-latency 0.1 -o "$TMP/$sc-$seed" -q
  done
done
for o in "0 0" "-0.39 -0.10" "0.39 0.10" "1.5 0" "-1.5 0" "0 1.5" "0 -1.5"; do
  set -- $o
  for sc in straight-uturn slalom circle; do
    for seed in 1 2 3 4 5; do
      d="$TMP/$sc-$seed-$1_$2"
      offset "$TMP/$sc-$seed" "$d" "$1" "$2"
      both "$d" rcv
      python3 -c "import json; print(json.load(open('$d-sm/summary.json'))['cep']['rms_m'], json.load(open('$d-fwd/summary.json'))['cep']['rms_m'])"
    done
  done | awk -v o="$1, $2" '{s += $1; f += $2; n++; if ($1 < $2) w++}
    END {printf "| %s | %.3f | %.3f | %d of %d logs |\n", o, s / n, f / n, w, n}'
done
