#!/usr/bin/env bash
# docs/mounting.sh: issue 15's mismatched car, fused with and without the
# vehicle file's [mounting]. Prints one Markdown row per manoeuvre and seed:
# vy, vx, yaw-rate and position RMS against the simulated reference.
#
# The simulated car differs from vehicles/rcv.toml by all five mismatches of
# the issue's table at once: IMU 1.2 m ahead of and 0.3 m left of the CoG,
# yawed 2°; GPS antenna 0.8 m behind the CoG; tyres 25 % softer; mass and
# yaw inertia 20 % higher. Columns:
# - "nominal": fused with vehicles/rcv.toml as it is;
# - "mounting": the same file plus the [mounting] the simulator used (the
#   tyres and the mass still as the file says: that is calibrate's job);
# - "CoG car": a car that differs only in tyres and mass, sensors at the
#   CoG, fused with the nominal file (what the mounting alone can give back).
# The output is committed in docs/mounting.md.
#
# Usage: docs/mounting.sh [path/to/rcv-est]   (default: target/release/rcv-est)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${1:-$ROOT/target/release/rcv-est}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
MOUNT='--imu-position 1.2,0.3,0 --imu-rotation-deg 0,0,2 --gps-antenna=-0.8,0,0'
CAR='--cornering-scale 0.75 --mass-scale 1.2'
cp "$ROOT/vehicles/rcv.toml" "$TMP/told.toml"
cat >> "$TMP/told.toml" <<'TOML'

[mounting]
imu_position_m = [1.2, 0.3, 0.0]
imu_rotation_deg = [0.0, 0.0, 2.0]
gps_antenna_position_m = [-0.8, 0.0, 0.0]
TOML

# rms LOG VEHICLE NAME: fuses, prints "vy vx r pos" RMS.
rms() {
  "$BIN" -q fuse "$1" --vehicle "$2" --truth "$1/truth.csv" -o "$TMP/out-$3" --force
  jq -r '.cep | "\(.rms_vy) \(.rms_vx) \(.rms_yaw_rate) \(.rms_m)"' "$TMP/out-$3/summary.json"
}

echo "| manoeuvre | seed | vy RMS nominal | vy RMS mounting | vy RMS CoG car | vx RMS nominal / mounting | yaw-rate RMS nominal / mounting | position RMS nominal / mounting |"
echo "|---|---|---|---|---|---|---|---|"
for sc in slalom straight-uturn circle; do
  for seed in 1 2 3; do
    # shellcheck disable=SC2086
    "$BIN" -q simulate --scenario "$sc" --seed "$seed" $MOUNT $CAR -o "$TMP/$sc-$seed" --force
    # shellcheck disable=SC2086
    "$BIN" -q simulate --scenario "$sc" --seed "$seed" $CAR -o "$TMP/$sc-$seed-cog" --force
    read -r vy0 vx0 r0 p0 <<<"$(rms "$TMP/$sc-$seed" rcv "$sc-$seed-n")"
    read -r vy1 vx1 r1 p1 <<<"$(rms "$TMP/$sc-$seed" "$TMP/told.toml" "$sc-$seed-m")"
    read -r vy2 _ _ _ <<<"$(rms "$TMP/$sc-$seed-cog" rcv "$sc-$seed-c")"
    printf '| %s | %s | %.3f | %.3f | %.3f | %.3f / %.3f | %.4f / %.4f | %.2f / %.2f |\n' \
      "$sc" "$seed" "$vy0" "$vy1" "$vy2" "$vx0" "$vx1" "$r0" "$r1" "$p0" "$p1"
  done
done
