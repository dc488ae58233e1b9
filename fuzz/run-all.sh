#!/usr/bin/env bash
# Run every fuzz target for SECONDS each (default 600), one after another on
# one core, with libFuzzer's limits on memory per input (-malloc_limit_mb,
# -rss_limit_mb: unbounded allocation is a crash) and time per input
# (-timeout: a hang is a crash). Needs the nightly toolchain and cargo-fuzz
# (`cargo install cargo-fuzz`). New inputs go to fuzz/corpus/<target>
# (not committed); crashes to fuzz/artifacts/<target>; logs and a table
# of executions per target to fuzz/logs/.
#
#   bash fuzz/run-all.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || mapfile -t targets < <(cargo +nightly fuzz list)
mkdir -p logs
cargo +nightly fuzz build -O >/dev/null
printf '%-18s %10s %10s %8s %s\n' target seconds execs exec/s result | tee logs/summary.txt
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t"
    status=ok
    cargo +nightly fuzz run -O "$t" "corpus/$t" "seeds/$t" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 \
        -print_final_stats=1 2>&1 | grep -v "^Output of\|^\s*\[[0-9]" >"logs/$t.log" || status=FAILED
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "logs/$t.log" | tail -1)
    speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "logs/$t.log" | tail -1)
    printf '%-18s %10s %10s %8s %s\n' "$t" "$seconds" "${execs:-?}" "${speed:-?}" "$status" | tee -a logs/summary.txt
done
