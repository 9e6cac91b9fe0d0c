#!/usr/bin/env bash
# fuzz/run.sh SECONDS [TARGET...]: runs each fuzz target in turn (all when none is named) for
# SECONDS of the fuzzer's own CPU time or RUNS executions (default 10^7), whichever comes first
# (a fuzzer sharing its core with builds is not cut short by the wall clock; 4 x SECONDS of wall
# time is the backstop), one at a time,
# and prints executions, executions per second, CPU seconds and findings (new files in
# fuzz/artifacts/<target>/) per target. `fuzz/run.sh 3600` is issue 16's campaign: 10^7
# executions or one CPU-hour per target. Needs the nightly toolchain and
# cargo-fuzz (`cargo install cargo-fuzz`). Builds the seed corpora first when absent
# (fuzz/seed.sh). The corpus grows in fuzz/corpus/<target>/; logs in fuzz/logs/<target>.log.
# Builds with -O and debug assertions (overflow checks on: an overflow is a finding).
set -uo pipefail
cd "$(dirname "$0")"
secs=${1:?usage: fuzz/run.sh SECONDS [TARGET...]}
shift
if [ $# -gt 0 ]; then targets=("$@"); else mapfile -t targets < <(cargo +nightly fuzz list); fi
[ -d seeds ] || ./seed.sh
# FUZZ_SANITIZER=none builds without AddressSanitizer (in target-nosan/, beside the ASan
# build): the project has no unsafe code on these paths, and the overflow checks stay on, so
# every finding a target can have is still a panic, at five to ten times the executions.
# FUZZ_NO_BUILD=1 fuzzes the binaries already built (a campaign beside ongoing edits).
build=(-O --debug-assertions)
target_dir=target
if [ "${FUZZ_SANITIZER:-address}" = none ]; then
    build+=(-s none --target-dir target-nosan)
    target_dir=target-nosan
fi
[ -n "${FUZZ_NO_BUILD:-}" ] || cargo +nightly fuzz build "${build[@]}" >/dev/null 2>&1 || {
    echo "fuzz build failed: cargo +nightly fuzz build ${build[*]}" >&2
    exit 2
}
bin_dir=$target_dir/$(rustc +nightly -vV | sed -n 's/^host: //p')/release
mkdir -p logs
rm -f STOP
stopped=
runs=${RUNS:-10000000}
# Sends SIGINT (libFuzzer then prints its final stats and exits) to process $1 once it has used
# $2 seconds of CPU time.
stop_at_cpu_seconds() {
    local pid=$1 limit=$2 tck
    tck=$(getconf CLK_TCK)
    while kill -0 "$pid" 2>/dev/null; do
        local stat
        stat=$(sed 's/.*) //' "/proc/$pid/stat" 2>/dev/null) || return 0
        # After the name: state is field 1, utime field 12, stime field 13 (clock ticks).
        set -- $stat
        if [ $(((${12} + ${13}) / tck)) -ge "$limit" ]; then
            kill -INT "$pid" 2>/dev/null
            return 0
        fi
        sleep 1
    done
}
printf '%-20s %12s %9s %9s %9s  %s\n' target executions exec/s cpu_s findings artifacts
total_findings=0
for t in "${targets[@]}"; do
    # `touch fuzz/STOP` ends the campaign after the target that is running.
    if [ -e STOP ]; then echo "STOP file: campaign ended before $t"; stopped=1; break; fi
    mkdir -p "corpus/$t" "artifacts/$t" "seeds/$t"
    before=$(ls "artifacts/$t" | wc -l)
    case $t in
        rxp_*|scan_*|poslv_stream|poslv_datagram|pos_records|nmea_framer) max_len=16384 ;;
        # A stop record, site file, survey CSV and the starts of a recording and a POS file.
        file_stop_record) max_len=65536 ;;
        *) max_len=8192 ;;
    esac
    # The binary built above, run directly: `cargo fuzz run` would rebuild first whenever a
    # source changed since, on the fuzzing core's time.
    TIMEFORMAT='%U %S'
    { time {
        "$bin_dir/$t" -artifact_prefix="artifacts/$t/" "corpus/$t" "seeds/$t" \
            -max_total_time="$((4 * secs))" -runs="$runs" -max_len="$max_len" -timeout=10 \
            -rss_limit_mb=2048 -print_final_stats=1 >"logs/$t.log" 2>&1 &
        fuzzer=$!
        stop_at_cpu_seconds "$fuzzer" "$secs" &
        watcher=$!
        wait "$fuzzer"
        kill "$watcher" 2>/dev/null
        wait "$watcher" 2>/dev/null
    }; } 2>"logs/$t.time"
    cpu=$(awk '{printf "%.0f", $1 + $2}' "logs/$t.time" 2>/dev/null)
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "logs/$t.log" | grep -o '[0-9]*$' | tail -1)
    rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "logs/$t.log" | grep -o '[0-9]*$' | tail -1)
    after=$(ls "artifacts/$t" | wc -l)
    found=$((after - before))
    total_findings=$((total_findings + found))
    new=$(ls -t "artifacts/$t" | head -n "$found" | tr '\n' ' ')
    printf '%-20s %12s %9s %9s %9s  %s\n' "$t" "${execs:-?}" "${rate:-?}" "${cpu:-?}" "$found" "$new"
done
echo "findings: $total_findings"
[ "$total_findings" -eq 0 ] || exit 1
# A campaign cut short by the STOP file is not a clean run of every target.
[ -z "${stopped:-}" ] || exit 3
