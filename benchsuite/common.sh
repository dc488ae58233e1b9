# common.sh: what the benchmark scripts share; sourced, not run.

# bench_workdir NAME: sets `work` to $BENCH_DIR (created if needed), or to a
# fresh temporary directory abins-NAME.XXXXXX that is removed at exit.
bench_workdir() {
    if [[ -n "${BENCH_DIR:-}" ]]; then
        work="$BENCH_DIR"
        mkdir -p "$work"
    else
        work="$(mktemp -d "${TMPDIR:-/tmp}/abins-$1.XXXXXX")"
        trap 'rm -rf "$work"' EXIT
    fi
}

# six_radial_log ABINS SECONDS: prints the path of the benchmarks' log, the
# six radial accelerometers of fixtures/geometry/six_radial_rho0.1.toml on
# a spinning projectile at 1 kHz for SECONDS, simulated into $work by ABINS
# unless it is there already. Run from the repository root.
six_radial_log() {
    local abins="$1" len="$2"
    local log="$work/six_radial_${len}s.mcap"
    if [[ ! -s "$log" ]]; then
        printf 'kind = "spinning-projectile"\nduration_s = %s\n' "$len" > "$work/scenario_${len}s.toml"
        "$abins" simulate --scenario "$work/scenario_${len}s.toml" \
            --geometry fixtures/geometry/six_radial_rho0.1.toml \
            -o "$log" --errors navigation --no-truth --quiet >&2
    fi
    echo "$log"
}
