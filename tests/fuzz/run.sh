#!/usr/bin/env bash
# make fuzz: every fuzz target (tests/fuzz/fuzz_*.c) under libFuzzer with AddressSanitizer and UBSan,
# FUZZ_SECONDS (120) each, from the seed corpus of the shipped files (seeds.sh), one target per core
# at a time. Built with clang into FUZZ_BUILD (build-fuzz). A crash, leak or hang leaves its input in
# FUZZ_BUILD/crashes/; copy it into tests/fuzz/regressions/<target>/ once fixed, and test_fuzz_regressions
# runs it in make test from then on. Prints, per target, the executions and what was found.
set -u
cd "$(dirname "$0")/../.."
SECONDS_EACH=${FUZZ_SECONDS:-120}
B=${FUZZ_BUILD:-build-fuzz}
command -v clang >/dev/null || { echo "fuzz: clang is missing (sudo apt-get install clang)"; exit 1; }
SAN="-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize=function,vptr -fno-omit-frame-pointer -fno-sanitize-recover=all"
# clang does not know gcc's -Wno-format-truncation; everything else stays -Werror
make -s -j"$(nproc)" BUILD="$B" CC=clang CXX=clang++ OPT=-O1 SAN="$SAN" \
    WARN="-Wall -Wextra -Werror -Wno-unknown-warning-option" FUZZ_MAIN= FUZZ_LINK=-fsanitize=fuzzer fuzzers || exit 1
seeds=$B/seeds
rm -rf "$seeds" && bash tests/fuzz/seeds.sh "$seeds" build >/dev/null || { echo "fuzz: no seeds (make first)"; exit 1; }
mkdir -p "$B/crashes" "$B/corpus"
rc=0
run() { # target
    local t=$1 corpus=$B/corpus/$1 log=$B/fuzz_$1.log
    mkdir -p "$corpus"
    "$B/tests/fuzz/fuzz_$t" -max_total_time="$SECONDS_EACH" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$B/crashes/$t-" "$corpus" "$seeds/$t" tests/fuzz/regressions/"$t" >"$log" 2>&1
}
targets=$(ls tests/fuzz/fuzz_*.c | sed 's|.*/fuzz_\(.*\)\.c|\1|')
pids=()
for t in $targets; do
    run "$t" &
    pids+=($!)
    [ ${#pids[@]} -lt "$(nproc)" ] && continue
    wait "${pids[0]}"
    pids=("${pids[@]:1}")
done
wait
printf '%-12s %12s %8s %8s  %s\n' target executions exec/s corpus found
for t in $targets; do
    log=$B/fuzz_$t.log
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
    found=$(ls "$B/crashes" | grep -c "^$t-" || true)
    what="nothing"
    [ "$found" -gt 0 ] && { what="$found inputs in $B/crashes/ ($(grep -m1 -o 'ERROR: [A-Za-z]*Sanitizer: [a-z-]*\|ERROR: libFuzzer: [a-z-]*' "$log"))"; rc=1; }
    printf '%-12s %12s %8s %8s  %s\n' "$t" "${execs:-?}" "${speed:-?}" "$(ls "$B/corpus/$t" | wc -l)" "$what"
done
exit $rc
