#!/usr/bin/env bash
# replay_instructions.sh: instructions executed (callgrind's Ir) by
# `abins replay LOG -o OUT.mcap --report DIR` on a 40 s six-radial log, per
# thread and for the pipeline's main stages: a measure that does not drift
# with the machine's speed (this VM has no hardware counters, and its wall
# and CPU times drift by 1.6x within minutes), for comparing two builds.
#
# Instruction counts are not time: memset and memcpy through `rep` string
# instructions count one per byte block, and cache misses count nothing.
# Confirm a gain in time with interleaved runs (benchsuite/against_build.sh).
#
# Usage:   benchsuite/replay_instructions.sh [ABINS]   (default: this build)
# Env:     BENCH_DIR=dir (default: a fresh temporary directory)
# Needs:   valgrind (callgrind_annotate). About 15 s. Not run in CI.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [[ -n "${1:-}" ]]; then
    abins="$1"
else
    cargo build --release --quiet
    abins="$root/target/release/abins"
fi
command -v valgrind > /dev/null || { echo "needs valgrind" >&2; exit 1; }

source "$root/benchsuite/common.sh"
bench_workdir instructions
log=$(six_radial_log "$abins" 40)

rm -rf "$work/cg" "$work/out.mcap" "$work/report"
mkdir -p "$work/cg"
valgrind --tool=callgrind --separate-threads=yes --callgrind-out-file="$work/cg/cg.out" \
    "$abins" replay "$log" --sigma 1e-3 --quiet --lat 58 --lon 56 --alt 1000 \
    -o "$work/out.mcap" --report "$work/report" > /dev/null 2> "$work/cg/valgrind.err"

# Thread files are numbered in order of creation; each is named by what runs
# there. The plots render at the end on the main thread and one helper per
# further core, and a helper may take over a finished thread's number: its
# instructions then count under that thread's name (say, log-reader+plots).
echo "instructions (Ir) of abins replay -o --report, 40 001 samples ($abins)"
total=0
for f in "$work"/cg/cg.out-*; do
    ir=$(awk '/^summary:/ {print $2}' "$f")
    total=$((total + ir))
    funcs=$(callgrind_annotate --inclusive=yes "$f" 2> /dev/null)
    if grep -q 'abins::main' <<< "$funcs"; then name=main
    elif grep -q 'ZSTD_compress' <<< "$funcs"; then name=mcap-writer
    elif grep -q 'next_sample_into' <<< "$funcs"; then name=log-reader
    elif grep -q 'FloatCsv' <<< "$funcs"; then name=report-writer
    else name=other
    fi
    if [[ $name != main ]] && grep -q 'Chart::write_png' <<< "$funcs"; then
        name="$name+plots"
    fi
    printf '  %-20s %14s\n' "$name" "$ir"
done
printf '  %-20s %14s\n' "all threads" "$total"
echo "main thread, inclusive:"
callgrind_annotate --inclusive=yes "$work/cg/cg.out-01" 2> /dev/null |
    grep -E 'McapSink as abins_pipeline::replay::Sink>::solved \[|ReportWriter as abins_pipeline::replay::Sink>::solved \[|Chains::advance \[' |
    sed -E 's/^ *([0-9,]+) .*(McapSink|ReportWriter|Chains::advance).*/  \2 \1/'
