#!/usr/bin/env bash
# against_build.sh: this build against another one (an older commit), in
# interleaved runs, so that a machine whose speed drifts compares like with
# like.
#
# What it times, RUNS times each (default 9), old and new alternating:
#   1. `abins replay LOG -o OUT.mcap --report DIR` on the 200 s six-radial log
#      of replay_throughput.sh (simulated with this build if not in BENCH_DIR);
#   2. `abins strapdown IMU.csv -o NAV.csv` on pyins's 1 h trajectory in rate
#      form (360 000 rows; written by strapdown_speed.py's venv, with pyins);
# and prints each case's wall times, sorted, the medians and their ratio
# (what the runs print on standard error goes to BENCH_DIR/runs.err). Each
# run writes fresh outputs: the previous run's are removed, untimed.
#
# Usage:   benchsuite/against_build.sh OLD_ABINS
#          e.g. for the build of the day issue 14 was filed:
#            git worktree add /tmp/old 7c66854
#            (cd /tmp/old && cargo build --release)
#            benchsuite/against_build.sh /tmp/old/target/release/abins
# Env:     RUNS=n, BENCH_DIR=dir (default: a fresh temporary directory)
# Needs:   bash, python3 (the pyins venv of pyins_crosscheck.py). Builds
#          with an older grammar (`strapdown --imu/--out`, `--gravity` for
#          the height model) are recognised. Not run in CI.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
old="${1:?usage: benchsuite/against_build.sh OLD_ABINS}"
[[ -x "$old" ]] || { echo "not executable: $old" >&2; exit 1; }
runs="${RUNS:-9}"
cargo build --release --quiet
new="$root/target/release/abins"

source "$root/benchsuite/common.sh"
bench_workdir against
log=$(six_radial_log "$new" 200)

# pyins's trajectory as CSV, and its initial state as flags (one per line).
if [[ ! -s "$work/imu.csv" ]]; then
    # Run under the venv with pyins (ensure_venv re-runs this file there).
    cat > "$work/make_imu.py" <<'EOF'
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[2])
from pyins_crosscheck import ensure_venv
ensure_venv(__file__)
from pyins import sim
work = Path(sys.argv[1])
ref, imu = sim.generate_sine_velocity_motion(
    0.01, 3600, [55, 37, 1500], [5, -3, 0.2], velocity_change_amplitude=1, sensor_type="rate")
p0 = ref.iloc[0]
imu.columns = ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]
imu.index.name = "time"
imu.to_csv(work / "imu.csv", float_format="%.17g")
flags = {"lat": p0.lat, "lon": p0.lon, "alt": p0.alt, "roll": p0.roll, "pitch": p0.pitch,
         "heading": p0.heading, "vn": p0.VN, "ve": p0.VE, "vd": p0.VD}
(work / "init.txt").write_text("".join(f"--{k}\n{float(v)!r}\n" for k, v in flags.items()))
EOF
    python3 "$work/make_imu.py" "$work" "$root/benchsuite"
fi
mapfile -t init < "$work/init.txt"
trap 'echo "a run failed: see $work/runs.err" >&2' ERR

# strapdown BIN: one run, in the grammar that build speaks.
strapdown() {
    local help
    help="$("$1" strapdown --help 2>&1 || true)"
    if [[ $help == *"--imu <"* ]]; then
        "$1" strapdown --imu "$work/imu.csv" --out "$work/nav.csv" --gravity linear-height "${init[@]}" > /dev/null 2>> "$work/runs.err"
    else
        "$1" strapdown "$work/imu.csv" -o "$work/nav.csv" --gravity-model linear-height --quiet "${init[@]}" 2>> "$work/runs.err"
    fi
}
replay() {
    "$1" replay "$log" --sigma 1e-3 --quiet --lat 58 --lon 56 --alt 1000 \
        -o "$work/out.mcap" --report "$work/report" > /dev/null 2>> "$work/runs.err"
}
# The outputs of the previous run, removed before each timed run (deleting
# 170 MB of old files is not the work being timed) and the disk synced.
clean() {
    rm -rf "$work/out.mcap" "$work/report" "$work/nav.csv"
    sync
}

# case NAME FUNCTION: RUNS interleaved runs of old and new, then the summary.
case_() {
    local name="$1" f="$2" i b t0 t1
    local -a times_old=() times_new=()
    for ((i = 1; i <= runs; i++)); do
        for b in old new; do
            local bin="$old"
            [[ $b == new ]] && bin="$new"
            clean
            t0=$(date +%s%N)
            "$f" "$bin"
            t1=$(date +%s%N)
            if [[ $b == old ]]; then times_old+=($(((t1 - t0) / 1000000))); else times_new+=($(((t1 - t0) / 1000000))); fi
        done
    done
    local so sn mo mn
    so=$(printf '%s\n' "${times_old[@]}" | sort -n | tr '\n' ' ')
    sn=$(printf '%s\n' "${times_new[@]}" | sort -n | tr '\n' ' ')
    mo=$(printf '%s\n' "${times_old[@]}" | sort -n | sed -n "$(((runs + 1) / 2))p")
    mn=$(printf '%s\n' "${times_new[@]}" | sort -n | sed -n "$(((runs + 1) / 2))p")
    echo "$name"
    echo "  old ms: $so(median $mo)"
    echo "  new ms: $sn(median $mn)"
    awk -v o="$mo" -v n="$mn" 'BEGIN { printf "  old / new: %.2f\n", o / n }'
}

echo "old: $old"
echo "new: $new"
case_ "replay -o --report, 200 001 samples" replay
case_ "strapdown CSV -> CSV, 360 000 rows" strapdown
