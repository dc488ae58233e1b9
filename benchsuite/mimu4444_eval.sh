#!/usr/bin/env bash
# Accelerometer-only angular rate on the real MIMU4444 recordings, against the
# gyros (issue 11: the chips' sample clocks, the best estimator as default).
# Reads ../shared/data/mimu4444/exp{1,2}.mcap when present (never copied into
# the repository); writes everything under benchsuite/out/mimu4444/.
#
# The README's own flow, with default flags: `abins calibrate` on one
# experiment, `abins replay --calibration` of the other (the gyros give only
# the sign at the first sample, never again). For each pair it prints, per
# band of gyro rate, the median and 90th percentile of
# |w_accel - w_gyro| / |w_gyro| (gyro-saturated samples left out), the sample
# count, the median sqrt(CRB)/|w| under the white and the clock noise models,
# and the readings' median scatter about the best rigid-body field without
# and with the clock term. Configurations replayed:
#   default       the calibration file's settings (smoothed recursive, clock model)
#   no-smooth     the forward filter alone
#   ml            the per-sample maximum-likelihood (Gauss-Newton) solver
#   online        phases tracked causally (streaming) instead of over the log
#   no-clock      without the clock model (white reading noise)
#   static-only   calibration from the static poses only, then default replay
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
for e in exp1 exp2; do
  "$abins" calibrate "$data/$e.mcap" -o "$out/calib_$e.toml" > "$out/calibrate_$e.txt"
  "$abins" calibrate "$data/$e.mcap" --static-only -o "$out/calib_${e}_static.toml" > "$out/calibrate_${e}_static.txt"
  echo "$e: calibrate kept: $(grep -E '^  (kept|dropped)' "$out/calibrate_$e.txt" | tr -s ' ' | tr '\n' ';')"
done
printf '| calibrated on | evaluated on | configuration | band deg/s | samples | median | p90 | sqrt(CRB) white / clock | scatter 12-param / with clock, m/s2 |\n'
printf '|---|---|---|---|---|---|---|---|---|\n'
for pair in "exp2 exp1" "exp1 exp2"; do
  cal=${pair% *}
  e=${pair#* }
  for conf in default no-smooth ml online no-clock static-only; do
    args=(replay "$data/$e.mcap" --quiet --earth flat --lat 59.35 --lon 18.07
          --report "$out/report_${cal}_${e}_$conf" --calibration "$out/calib_$cal.toml")
    case $conf in
      no-smooth) args+=(--no-smooth) ;;
      ml) args+=(--solver ml) ;;
      online) args+=(--no-smooth --clock-tracking online) ;;
      no-clock) args+=(--no-clock-model) ;;
      static-only) args=("${args[@]:0:${#args[@]}-1}" "$out/calib_${cal}_static.toml") ;;
    esac
    "$abins" "${args[@]}" > /dev/null 2>> "$out/replay.log"
    python3 - "$out/report_${cal}_${e}_$conf/summary.json" "$cal" "$e" "$conf" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
pct = lambda x: "-" if x is None else f"{100 * x:.2f} %"
num = lambda x: "-" if x is None else f"{x:.3f}"
for b in s["rate_bands"]:
    lo, hi = b["band_dps"]
    print(f"| {sys.argv[2]} | {sys.argv[3]} | {sys.argv[4]} | {lo:.0f}-{hi:.0f} | {b['samples']} | "
          f"{pct(b['median_rel_error'])} | {pct(b['p90_rel_error'])} | "
          f"{pct(b['median_rel_sqrt_crb'])} / {pct(b.get('median_rel_sqrt_crb_clock'))} | "
          f"{num(b['median_residual_sigma_mps2'])} / {num(b.get('median_residual_sigma_clock_mps2'))} |")
PY
  done
done
