#!/usr/bin/env bash
# The fuzz targets (tests/fuzz/) over their seed corpus (made from the shipped files by seeds.sh) and
# every input a fuzzer once crashed or hung on (tests/fuzz/regressions/<target>/), the regressions under
# valgrind: no crash, no memory error, no leak, no hang. (make asan runs them with ASan and UBSan too;
# make fuzz looks for new ones.)
. "$(dirname "$0")/../lib/harness.sh"
bash "$H_ROOT/tests/fuzz/seeds.sh" "$H_TMP/seeds" "$H_BUILD" >/dev/null || h_fail "seeds.sh"
for f in "$H_ROOT"/tests/fuzz/fuzz_*.c; do
    t=$(basename "$f" .c)
    t=${t#fuzz_}
    bin=$H_BUILD/tests/fuzz/fuzz_$t
    [ -x "$bin" ] || h_fail "$bin is missing (make)"
    timeout 120 "$bin" "$H_TMP/seeds/$t" >"$H_TMP/$t.out" 2>&1 || h_fail "fuzz_$t on its seeds: exit $?: $(tail -n 5 "$H_TMP/$t.out")"
    timeout 300 $H_VALGRIND "$bin" "$H_ROOT/tests/fuzz/regressions/$t" >"$H_TMP/$t.vg" 2>&1 ||
        h_fail "fuzz_$t on its regressions under valgrind: exit $? (99 = leak or memory error): $(tail -n 20 "$H_TMP/$t.vg")"
    echo "fuzz_$t: $(cat "$H_TMP/$t.out"); regressions: $(tail -n 1 "$H_TMP/$t.vg")"
done
h_pass
