#!/usr/bin/env bash
# docs/calibrate.sh: issue 15's targets for `rcv-est calibrate`, measured
# with the project's own commands (simulate → calibrate → fuse --truth).
# Prints Markdown tables; the output is committed in docs/calibrate.md.
#
# The simulated car differs from vehicles/rcv.toml by all five mismatches
# of the issue's table at once (tyres 25 % softer, mass and yaw inertia
# 20 % higher, IMU 1.2 m ahead / 0.3 m left / yawed 2°, antenna 0.8 m
# behind). calibrate is given the IMU's and the antenna's positions in
# [mounting] (a tape measure), not the IMU's yaw, the tyres or the inertia.
#
# The fit keeps the base file's mass (the lateral dynamics see only Cα/m
# and Jz/m), so the stiffness and inertia are compared as ratios over the
# mass: truth Cα/m = 0.75 Cα / (1.2 m), Jz/m = 1.2 Jz / (1.2 m) = Jz/m.
#
# Usage: docs/calibrate.sh [path/to/rcv-est]   (default: target/release/rcv-est)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${1:-$ROOT/target/release/rcv-est}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
MIS='--cornering-scale 0.75 --mass-scale 1.2 --imu-position 1.2,0.3,0 --imu-rotation-deg 0,0,2 --gps-antenna=-0.8,0,0'
cp "$ROOT/vehicles/rcv.toml" "$TMP/told.toml"
cat >> "$TMP/told.toml" <<'TOML'

[mounting]
imu_position_m = [1.2, 0.3, 0.0]
gps_antenna_position_m = [-0.8, 0.0, 0.0]
TOML
# The nominal file's values (vehicles/rcv.toml).
CF=23000; CR=23000; JZ=1500; M=608

# fuse LOG VEHICLE NAME: prints "vy vx r pos" RMS against the log's truth.
fuse() {
  "$BIN" -q fuse "$1" --vehicle "$2" --truth "$1/truth.csv" -o "$TMP/out-$3" --force
  jq -r '.cep | "\(.rms_vy) \(.rms_vx) \(.rms_yaw_rate) \(.rms_m)"' "$TMP/out-$3/summary.json"
}
# calib LOG... -o OUT: calibrate with the told file, JSON report on stdout.
calib() {
  "$BIN" -q calibrate "$@" --vehicle "$TMP/told.toml" --force --json
}
# val JSON NAME: the fitted value of a parameter; sig: its standard error.
val() { jq -r --arg n "$2" '.report.params[] | select(.name == $n) | .after' "$1"; }
sig() { jq -r --arg n "$2" '.report.params[] | select(.name == $n) | .sigma // "nan"' "$1"; }

echo "## All five mismatches, calibrated on the same log"
echo
echo "| manoeuvre | seed | vy RMS told file | vy RMS calibrated | Cf/m error | Cr/m error | Jz/m error ± σ | IMU yaw error (°) | position RMS told / calibrated (m) |"
echo "|---|---|---|---|---|---|---|---|---|"
for sc in slalom straight-uturn circle; do
  for seed in 1 2 3; do
    # shellcheck disable=SC2086
    "$BIN" -q simulate --scenario "$sc" --seed "$seed" $MIS -o "$TMP/$sc-$seed" --force
    calib "$TMP/$sc-$seed" -o "$TMP/cal-$sc-$seed.toml" > "$TMP/cal-$sc-$seed.json"
    read -r vy0 _ _ p0 <<<"$(fuse "$TMP/$sc-$seed" "$TMP/told.toml" "$sc-$seed-t")"
    read -r vy1 _ _ p1 <<<"$(fuse "$TMP/$sc-$seed" "$TMP/cal-$sc-$seed.toml" "$sc-$seed-c")"
    j="$TMP/cal-$sc-$seed.json"
    cf=$(val "$j" cornering_stiffness_front_n_per_rad)
    cr=$(val "$j" cornering_stiffness_rear_n_per_rad)
    jz=$(val "$j" yaw_inertia_kg_m2)
    jzs=$(sig "$j" yaw_inertia_kg_m2)
    yaw=$(val "$j" "mounting.imu_rotation_deg[2] (yaw)")
    awk -v sc="$sc" -v seed="$seed" -v vy0="$vy0" -v vy1="$vy1" -v cf="$cf" -v cr="$cr" -v jz="$jz" -v jzs="$jzs" \
        -v yaw="$yaw" -v p0="$p0" -v p1="$p1" -v CF=$CF -v CR=$CR -v JZ=$JZ -v M=$M 'BEGIN {
      tf = 0.75 * CF / (1.2 * M); tr = 0.75 * CR / (1.2 * M); tj = JZ / M
      printf "| %s | %s | %.3f | %.3f | %+.1f %% | %+.1f %% | %+.1f ± %.1f %% | %+.2f | %.2f / %.2f |\n",
        sc, seed, vy0, vy1, 100 * (cf / M / tf - 1), 100 * (cr / M / tr - 1), 100 * (jz / M / tj - 1),
        100 * jzs / M / tj, yaw - 2, p0, p1 }'
  done
done

echo
echo "## The GPS antenna's lever arm, fitted (the base file gives the IMU's position only)"
echo
echo "The same mismatched logs (antenna 0.8 m behind the CoG), and slaloms and"
echo "straight-uturns with the antenna 0.6 m ahead; \`calibrate\` with"
echo "\`vehicles/rcv.toml\` plus the IMU's position (no antenna)."
echo
echo "| manoeuvre | seed | antenna x true (m) | fitted ± σ (m) | error (m) | CoG position kept (reason, abridged) |"
echo "|---|---|---|---|---|---|"
cp "$ROOT/vehicles/rcv.toml" "$TMP/imu-only.toml"
printf '\n[mounting]\nimu_position_m = [1.2, 0.3, 0.0]\n' >> "$TMP/imu-only.toml"
MIS_FWD='--cornering-scale 0.75 --mass-scale 1.2 --imu-position 1.2,0.3,0 --imu-rotation-deg 0,0,2 --gps-antenna 0.6,0,0'
for ax in -0.8 0.6; do
  for sc in slalom straight-uturn circle; do
    [ "$ax" = 0.6 ] && [ "$sc" = circle ] && continue
    for seed in 1 2 3; do
      log="$TMP/$sc-$seed"
      if [ "$ax" = 0.6 ]; then
        log="$TMP/fwd-$sc-$seed"
        # shellcheck disable=SC2086
        "$BIN" -q simulate --scenario "$sc" --seed "$seed" $MIS_FWD -o "$log" --force
      fi
      "$BIN" -q calibrate "$log" --vehicle "$TMP/imu-only.toml" -o "$TMP/ant.toml" --force --json > "$TMP/ant.json"
      jq -r --arg sc "$sc" --arg seed "$seed" --argjson t "$ax" '
        [.report.params[] | select(.name | startswith("mounting.gps_antenna_position_m[0]"))][0] as $a
        | [.report.params[] | select(.name == "cog_to_front_m")][0] as $c
        | ($c.kept_reason | capture("correlation (?<k>[-+0-9.]+)").k) as $k
        | ($c.kept_reason | capture("grows (?<g>[0-9.]+)").g) as $g
        | if $a.fitted then
            "| \($sc) | \($seed) | \($t) | \($a.after * 1000 | round / 1000) ± \($a.sigma * 1000 | round / 1000) | \(($a.after - $t) * 1000 | round / 1000) | correlation \($k) with ln(Cf/Cr), Cr σ × \($g) if freed |"
          else
            "| \($sc) | \($seed) | \($t) | kept: \($a.kept_reason) | – | correlation \($k) with ln(Cf/Cr), Cr σ × \($g) if freed |"
          end' "$TMP/ant.json"
    done
  done
done

echo
echo "## Carry-over: calibrated on one manoeuvre (seed 1), fused on the others (seeds 1–3)"
echo
echo "| calibrated on | fused on | seed | vy RMS told file | vy RMS calibrated |"
echo "|---|---|---|---|---|"
for on in slalom straight-uturn circle; do
  for sc in slalom straight-uturn circle; do
    [ "$on" = "$sc" ] && continue
    for seed in 1 2 3; do
      read -r vy0 _ _ _ <<<"$(fuse "$TMP/$sc-$seed" "$TMP/told.toml" "x-$sc-$seed-t")"
      read -r vy1 _ _ _ <<<"$(fuse "$TMP/$sc-$seed" "$TMP/cal-$on-1.toml" "x-$on-$sc-$seed")"
      printf '| %s | %s | %s | %.3f | %.3f |\n' "$on" "$sc" "$seed" "$vy0" "$vy1"
    done
  done
done

echo
echo "## The nominal car at steady cornering (circle, 8.86 m/s on 20 m: 0.4 g)"
echo
echo "| seed | vy RMS nominal file | vy RMS calibrated | vy RMS calibrated, tyre = magic-formula |"
echo "|---|---|---|---|"
printf '[dynamics]\ntyre = "magic-formula"\n' > "$TMP/mf.toml"
for seed in 1 2 3; do
  "$BIN" -q simulate --scenario circle --cruise-speed 8.86 --seed "$seed" -o "$TMP/nom-$seed" --force
  "$BIN" -q calibrate "$TMP/nom-$seed" -o "$TMP/nom-$seed.toml" --force
  "$BIN" -q calibrate "$TMP/nom-$seed" --config "$TMP/mf.toml" -o "$TMP/nom-mf-$seed.toml" --force
  read -r vy0 _ _ _ <<<"$(fuse "$TMP/nom-$seed" rcv "nom-$seed-n")"
  read -r vy1 _ _ _ <<<"$(fuse "$TMP/nom-$seed" "$TMP/nom-$seed.toml" "nom-$seed-c")"
  "$BIN" -q fuse "$TMP/nom-$seed" --vehicle "$TMP/nom-mf-$seed.toml" --config "$TMP/mf.toml" \
    --truth "$TMP/nom-$seed/truth.csv" -o "$TMP/out-nom-mf-$seed" --force
  vy2=$(jq -r '.cep.rms_vy' "$TMP/out-nom-mf-$seed/summary.json")
  printf '| %s | %.3f | %.3f | %.3f |\n' "$seed" "$vy0" "$vy1" "$vy2"
done

echo
echo "## The Magic Formula's µ at 0.4 g, from a base file with µ wrong"
echo
echo "The nominal logs above, calibrated with \`tyre = \"magic-formula\"\` from"
echo "\`vehicles/rcv.toml\` with \`[magic_formula] mu\` set to 0.7 or 1.4 (the"
echo "simulated car's is the file's 1.0)."
echo
echo "| seed | base µ | µ fitted ± σ | error / σ | C, E |"
echo "|---|---|---|---|---|"
for seed in 1 2 3; do
  for bm in 0.7 1.4; do
    sed "s/^mu = 1.0 /mu = $bm /" "$ROOT/vehicles/rcv.toml" > "$TMP/mu-$bm.toml"
    grep -q "^mu = $bm " "$TMP/mu-$bm.toml"
    "$BIN" -q calibrate "$TMP/nom-$seed" --vehicle "$TMP/mu-$bm.toml" --config "$TMP/mf.toml" -o "$TMP/mu.toml" --force --json > "$TMP/mu.json"
    jq -r --arg seed "$seed" --arg bm "$bm" '
      [.report.params[] | select(.name == "magic_formula.mu")][0] as $m
      | [.report.params[] | select(.name == "magic_formula.c" or .name == "magic_formula.e")
         | if .fitted then "fitted" else (.kept_reason | split(" (")[0]) end] as $ce
      | if $m.fitted then
          "| \($seed) | \($bm) | \($m.after * 1000 | round / 1000) ± \($m.sigma * 1000 | round / 1000) | \((($m.after - 1) / $m.sigma) * 10 | round / 10 + 0) | \($ce | unique | join(", ")) |"
        else
          "| \($seed) | \($bm) | kept: \($m.kept_reason) | – | \($ce | unique | join(", ")) |"
        end' "$TMP/mu.json"
  done
done

echo
echo "## The tyre model, calibrated: linear against magic-formula (seed 1)"
echo
echo "Each log calibrated and fused with the same tyre model (\`[dynamics] tyre\`)."
echo
echo "| log | vy RMS linear | vy RMS magic-formula | Cf/m error linear / MF | IMU yaw error linear / MF (°) |"
echo "|---|---|---|---|---|"
for sc in slalom straight-uturn circle nominal-0.4g; do
  if [ "$sc" = nominal-0.4g ]; then
    log="$TMP/nom-1"; veh=rcv; lin="$TMP/nom-1.toml"; truecf=$CF; trueyaw=0
  else
    log="$TMP/$sc-1"; veh="$TMP/told.toml"; lin="$TMP/cal-$sc-1.toml"; truecf=$(awk -v c=$CF 'BEGIN{print 0.75*c/1.2}'); trueyaw=2
  fi
  "$BIN" -q calibrate "$log" --vehicle "$veh" --config "$TMP/mf.toml" -o "$TMP/mf-$sc.toml" --force --json > "$TMP/mf-$sc.json"
  "$BIN" -q calibrate "$log" --vehicle "$veh" -o "$TMP/lin-$sc.toml" --force --json > "$TMP/lin-$sc.json"
  read -r vyl _ _ _ <<<"$(fuse "$log" "$lin" "tl-$sc")"
  "$BIN" -q fuse "$log" --vehicle "$TMP/mf-$sc.toml" --config "$TMP/mf.toml" --truth "$log/truth.csv" -o "$TMP/out-tm-$sc" --force
  vym=$(jq -r '.cep.rms_vy' "$TMP/out-tm-$sc/summary.json")
  cfl=$(val "$TMP/lin-$sc.json" cornering_stiffness_front_n_per_rad); cfm=$(val "$TMP/mf-$sc.json" cornering_stiffness_front_n_per_rad)
  yl=$(val "$TMP/lin-$sc.json" "mounting.imu_rotation_deg[2] (yaw)"); ym=$(val "$TMP/mf-$sc.json" "mounting.imu_rotation_deg[2] (yaw)")
  awk -v sc="$sc" -v a="$vyl" -v b="$vym" -v cl="$cfl" -v cm="$cfm" -v t="$truecf" -v yl="$yl" -v ym="$ym" -v ty="$trueyaw" 'BEGIN {
    printf "| %s | %.3f | %.3f | %+.1f %% / %+.1f %% | %+.2f / %+.2f |\n", sc, a, b, 100*(cl/t-1), 100*(cm/t-1), yl-ty, ym-ty }'
done

RAV=$ROOT/sample-logs/comma2k19-rav4
if [ -d "$RAV" ]; then
  echo
  echo "## The bundled RAV4 log"
  echo
  "$BIN" -q calibrate "$RAV" --vehicle rav4 --truth "$RAV/truth.csv" -o "$TMP/rav4.toml" --force --json > "$TMP/rav4.json"
  echo '```'
  "$BIN" calibrate "$RAV" --vehicle rav4 --truth "$RAV/truth.csv" -o "$TMP/rav4.toml" --force 2>&1 | sed "s|$TMP|\$TMP|g; s|$ROOT/||g"
  echo '```'
  echo
  echo "| vehicle file | position RMS (m) | vx RMS (m/s) | yaw-rate RMS (rad/s) | vy RMS (m/s) |"
  echo "|---|---|---|---|---|"
  for v in rav4 "$TMP/rav4.toml"; do
    "$BIN" -q fuse "$RAV" --vehicle "$v" --truth "$RAV/truth.csv" -o "$TMP/out-rav4" --force
    name=$v; [ "$v" != rav4 ] && name="calibrated"
    jq -r --arg n "$name" '.cep | "| \($n) | \(.rms_m * 1000 | round / 1000) | \(.rms_vx * 1000 | round / 1000) | \(.rms_yaw_rate * 10000 | round / 10000) | \(.rms_vy * 1000 | round / 1000) |"' "$TMP/out-rav4/summary.json"
  done
fi
