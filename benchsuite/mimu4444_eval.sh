#!/usr/bin/env bash
# Accelerometer-only angular rate on the real MIMU4444 recordings, against the
# gyros (issue: real array data). Reads ../shared/data/mimu4444/exp{1,2}.mcap
# when present (never copied into the repository); writes everything under
# benchsuite/out/mimu4444/. For each calibration source (exp1, exp2) and each
# evaluated experiment, replays with least squares and the recursive
# estimator (prior = the gyros at the first sample only, never again) and
# prints, per band of true rate, the median and 90th percentile of
# |w_accel - w_gyro| / |w_gyro|, the sample count and the median sqrt(CRB)/|w|,
# gyro-saturated samples left out; and the readings' median scatter about the
# best rigid-body field (per sample, 12-parameter fit) with sqrt(CRB)/|w| at
# that scatter instead of the configured sigma. Calibrations: none; static only
# (`exp1_static`: biases, scale, non-orthogonality, gyro biases); static plus
# the accelerometer delay behind the gyros from the dynamic part (`exp1`).
# The solver "recursive+smooth" is the recursive estimator with `--smooth`
# (fixed-lag RTS over the 32 later samples, 0.5 s).
#
#   bash benchsuite/mimu4444_eval.sh
set -euo pipefail
cd "$(dirname "$0")/.."
data="${MIMU4444_DIR:-../shared/data/mimu4444}"
out=benchsuite/out/mimu4444
[ -f "$data/exp1.mcap" ] || { echo "no $data/exp1.mcap: nothing to evaluate"; exit 0; }
mkdir -p "$out"
cargo build -q --release
abins=target/release/abins
sigma=0.05
recursive_tuning=(--angular-accel-noise 1000 --iterations 5)
for e in exp1 exp2; do
  # Static calibration only, and static + the accelerometer delay behind the
  # gyros estimated on the dynamic part (with the solver settings used below).
  "$abins" calibrate "$data/$e.mcap" --static-only -o "$out/calib_${e}_static.toml" > "$out/calibrate_${e}_static.txt"
  "$abins" calibrate "$data/$e.mcap" --sigma "$sigma" "${recursive_tuning[@]}" -o "$out/calib_$e.toml" > "$out/calibrate_$e.txt"
  grep "delay" "$out/calibrate_$e.txt" | sed "s/^ */$e: /"
done
printf '| calibrated on | evaluated on | solver | band deg/s | samples | median | p90 | median sqrt(CRB) | readings scatter m/s2 | sqrt(CRB) at that scatter |\n|---|---|---|---|---|---|---|---|---|---|\n'
for cal in none exp1_static exp2_static exp1 exp2; do
  for e in exp1 exp2; do
    for solver in lsq recursive recursive+smooth; do
      args=(replay "$data/$e.mcap" --solver "${solver%+smooth}" --sigma "$sigma" --quiet --earth flat --lat 59.35
            --lon 18.07 --report "$out/report_${cal}_${e}_${solver}")
      [ "$cal" != none ] && args+=(--calibration "$out/calib_$cal.toml")
      [ "$solver" != lsq ] && args+=("${recursive_tuning[@]}")
      [ "$solver" = recursive+smooth ] && args+=(--smooth)
      "$abins" "${args[@]}" > /dev/null 2>> "$out/replay.log"
      python3 - "$out/report_${cal}_${e}_${solver}/summary.json" "$cal" "$e" "$solver" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
for b in s["rate_bands"]:
    pct = lambda x: "-" if x is None else f"{100 * x:.1f} %"
    lo, hi = b["band_dps"]
    print(f"| {sys.argv[2]} | {sys.argv[3]} | {sys.argv[4]} | {lo:.0f}-{hi:.0f} | {b['samples']} | "
          f"{pct(b['median_rel_error'])} | {pct(b['p90_rel_error'])} | {pct(b['median_rel_sqrt_crb'])} | "
          f"{'-' if b['median_residual_sigma_mps2'] is None else format(b['median_residual_sigma_mps2'], '.3f')} | "
          f"{pct(b['median_rel_sqrt_crb_at_residual'])} |")
PY
    done
  done
done
