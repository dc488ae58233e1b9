#!/usr/bin/env bash
# replay_throughput.sh: end-to-end throughput and peak memory of `abins replay`
# on six-accelerometer MCAP logs.
#
# What it does:
#   1. builds the release binary (`cargo build --release`), unless ABINS names
#      a binary to measure instead (e.g. a saved build, for before/after);
#   2. simulates two logs of the spinning projectile through the six radial
#      accelerometers (fixtures/geometry/six_radial_rho0.1.toml) at 1 kHz with
#      navigation-grade errors and --no-truth: 200 s (200 001 samples) and
#      2000 s (2 000 001 samples). Each sample is one
#      abins_msgs/msg/AccelerometerArray plus one sensor_msgs/msg/Imu
#      reference-gyro message; replay runs the closed-form solver and both
#      strapdown chains (accelerometric and gyro-based);
#   3. replays each log RUNS times (default 3) with --quiet and no outputs,
#      then RUNS times writing -o OUT.mcap and --report DIR (and, on the
#      short log, each alone and both at --output-rate 100), each run under
#      /usr/bin/time -v;
#   4. prints, per log and mode, the median wall time, samples/s at that
#      median and the largest peak RSS of the runs.
#
# Peak RSS of the 2000 s log against the 200 s one shows whether memory
# grows with file length (the reader streams: it should not, for --quiet).
#
# Usage:   benchsuite/replay_throughput.sh
# Env:     ABINS=path/to/abins   measure this binary (no build)
#          BENCH_DIR=dir         where logs and outputs go (default: a fresh
#                                temporary directory, removed at exit); logs
#                                already there are reused
#          RUNS=n                replays per log and mode (default 3)
#          LONG_S=s              length of the long log (default 2000)
# Needs:   bash, GNU /usr/bin/time, awk, sort. Not run in CI: timings depend on
#          the machine and its load, so compare figures from one machine.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

runs="${RUNS:-3}"
long_s="${LONG_S:-2000}"

if [[ -n "${ABINS:-}" ]]; then
    abins="$ABINS"
else
    cargo build --release --quiet
    abins="$root/target/release/abins"
fi
[[ -x "$abins" ]] || { echo "not executable: $abins" >&2; exit 1; }
[[ -x /usr/bin/time ]] || { echo "needs GNU time at /usr/bin/time" >&2; exit 1; }

source "$root/benchsuite/common.sh"
bench_workdir replay-bench

# measure LABEL LOG [extra replay args...]: RUNS replays, one summary line
measure() {
    local label="$1" log="$2"
    shift 2
    local walls=() rss_max=0 samples="" i
    for ((i = 1; i <= runs; i++)); do
        local t0 t1 out="$work/replay.out" tv="$work/replay.time"
        # Fresh outputs: the previous run's removed and the disk synced,
        # untimed (deleting old files is not the work being timed).
        rm -rf "$work"/out_*.mcap "$work"/report_*
        sync
        t0=$(date +%s%N)
        /usr/bin/time -v -o "$tv" "$abins" replay "$log" --sigma 1e-3 --quiet \
            --lat 58 --lon 56 --alt 1000 "$@" > "$out" 2> "$work/replay.err" ||
            { cat "$work/replay.err" >&2; exit 1; }
        t1=$(date +%s%N)
        walls+=("$(( (t1 - t0) / 1000 ))")   # microseconds
        local rss
        rss=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$tv")
        (( rss > rss_max )) && rss_max=$rss
        samples=$(awk 'NR == 1 {print $1}' "$out")
    done
    local median_us
    median_us=$(printf '%s\n' "${walls[@]}" | sort -n | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}')
    awk -v label="$label" -v us="$median_us" -v n="$samples" -v rss="$rss_max" -v runs="$runs" 'BEGIN {
        printf "%-44s %10d %10.3f %12.3f %10.1f\n", label, n, us / 1e6, n / (us / 1e6) / 1e6, rss / 1024
    }'
}

short_log=$(six_radial_log "$abins" 200)
long_log=$(six_radial_log "$abins" "$long_s")

echo
echo "abins replay throughput ($abins, $runs runs each; median wall, max peak RSS)"
printf '%-44s %10s %10s %12s %10s\n' "case" "samples" "wall s" "M samples/s" "RSS MiB"
measure "200 s log, --quiet" "$short_log"
measure "${long_s} s log, --quiet" "$long_log"
measure "200 s log, --quiet -o OUT.mcap --report DIR" "$short_log" \
    -o "$work/out_200.mcap" --report "$work/report_200"
measure "200 s log, --quiet -o OUT.mcap" "$short_log" -o "$work/out_200.mcap"
measure "200 s log, --quiet --report DIR" "$short_log" --report "$work/report_200"
measure "200 s log, -o, --report, --output-rate 100" "$short_log" \
    -o "$work/out_200.mcap" --report "$work/report_200" --output-rate 100
measure "${long_s} s log, --quiet -o OUT.mcap --report DIR" "$long_log" \
    -o "$work/out_${long_s}.mcap" --report "$work/report_${long_s}"
