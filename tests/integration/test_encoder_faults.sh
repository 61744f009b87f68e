#!/usr/bin/env bash
# encoder_reader faults on the fake GPIO chip: a missing chip, a missing or busy line and a bad config
# exit 2 with a message naming chip and line, before the bus is touched; injected lost edges are
# counted exactly and flagged; a chip that disappears makes the service DEGRADED and it recovers when
# the chip is back; a refused SCHED_FIFO is said.
. "$(dirname "$0")/../lib/harness.sh"
. "$H_ROOT/tests/lib/encoder.sh"

expect_exit2() { # pattern config [env...]
    local pat=$1 cfg=$2
    shift 2
    env LD_PRELOAD="$ENC_FAKE" "$@" "$H_BIN/encoder_reader" --config "$cfg" >"$H_TMP/out" 2>&1
    local rc=$?
    [ $rc -eq 2 ] || h_fail "exit $rc, expected 2 ($pat): $(cat "$H_TMP/out")"
    grep -qF -- "$pat" "$H_TMP/out" || h_fail "message lacks '$pat': $(cat "$H_TMP/out")"
}

# start-up faults publish nothing: a watcher on STATUS must time out
h_start watcher "$H_BIN/bus_monitor" --wait 'STATUS|ENCODER' --timeout 4 --quiet
sleep 0.3
enc_config "$H_TMP/c7.json" '"chip": "gpiochip7"'
expect_exit2 "encoder_reader: gpiochip7: cannot open GPIO chip: No such file or directory (no such chip" "$H_TMP/c7.json"
enc_config "$H_TMP/l40.json" '"line_a": 40'
expect_exit2 "encoder_reader: gpiochip0: line 40 (A): no such line (the chip has 32 lines)" "$H_TMP/l40.json"
enc_config "$H_TMP/ok.json"
expect_exit2 'encoder_reader: gpiochip0: line 27 (B): busy (used by "other")' "$H_TMP/ok.json" FAKE_GPIO_BUSY=27:other
enc_config "$H_TMP/i.json" '"line_index": 23'
expect_exit2 'encoder_reader: gpiochip0: line 23 (index): busy (used by "kernel")' "$H_TMP/i.json" FAKE_GPIO_BUSY=23
enc_config "$H_TMP/s0.json" '"sign": 0'
expect_exit2 "s0.json: \$.sign: 0 is not allowed (expected 1 or -1)" "$H_TMP/s0.json"
enc_config "$H_TMP/dup.json" '"line_index": 27'
expect_exit2 "dup.json: \$.line_index: the same line twice" "$H_TMP/dup.json"
printf '{"line_a": 17, "line_b": 27}\n' >"$H_TMP/nocpr.json"
expect_exit2 "\$.counts_per_rev: required key is missing" "$H_TMP/nocpr.json"
h_wait_exit watcher 6
[ $? -eq 1 ] || h_fail "a service that failed at start published on the bus"

# injected lost interrupts (every 97th edge): each is seen as a repeated level, counted exactly
export FAKE_GPIO_PACE=virtual FAKE_ENC_RESULT=$H_TMP/truth1 FAKE_ENC_SCRIPT="counts:+2000@4000 wait:0.5"
enc_dump dump1 4
sleep 0.3
FAKE_ENC_DROP_EVERY=97 enc_start enc1 "$H_TMP/ok.json"
h_wait_file "$FAKE_ENC_RESULT" 20 || h_fail "script 1 did not finish"
st=$(enc_status enc)
h_stop enc1 || h_fail "enc1 exit status"
h_wait_exit dump1 5
injected=$(enc_result dropped_injected)
h_assert "$injected" -eq 20 "the fake lost 20 of 2000 edges"
read -r _ _ count _ lost flags _ < <(tail -n 1 "$(h_log dump1)")
h_assert "$lost" -eq "$injected" "lost_edges $lost = injected $injected"
h_assert "$count" -ne 2000 "the lost edges did change the count (so they must be reported)"
awk '$6 % 4 >= 2 { f = 1 } END { exit !f }' "$(h_log dump1)" || h_fail "no message with FLAG_EDGES_LOST"
grep -q "lost 20\b" <<<"$st" || h_fail "STATUS detail does not show the lost edges: $st"
grep -q "dropped 20 " <<<"$st" || h_fail "STATUS dropped does not count the lost edges: $st"
grep -q "warning: [0-9]* edges lost ([0-9]* in all): the angle is off" "$(h_log enc1)" || h_fail "no warning about lost edges"

# the chip disappears for 1.5 s during a pause: DEGRADED naming the line, then RUNNING again. The
# motion resumes 0.5 s after the chip is back, when the reader (reopening every 0.2 s) holds the lines
# again: edges before that are lost to any reader, and a CI run once lost 4 of them in that race.
export FAKE_ENC_RESULT=$H_TMP/truth2 FAKE_ENC_SCRIPT="counts:+100@1000 wait:0.5 fail:1.5 wait:0.5 counts:+100@1000 wait:0.5"
enc_config "$H_TMP/r.json" '"retry_s": 0.2'
h_start mon "$H_BIN/bus_monitor" --duration 6 --print-status --quiet
enc_dump dump2 6
sleep 0.3
enc_start enc2 "$H_TMP/r.json"
h_wait_file "$FAKE_ENC_RESULT" 20 || h_fail "script 2 did not finish"
sleep 0.5
h_stop enc2 || h_fail "enc2 exit status"
h_wait_exit mon 8
grep -qE "/enc pid .* degraded .*gpiochip0: line (17 \(A\)|27 \(B\)): read failed: Input/output error; reopening" "$(h_log mon)" ||
    h_fail "no DEGRADED STATUS naming the failed line: $(grep /enc "$(h_log mon)" | sort -u -k6,6)"
awk '/\/enc pid/ { if ($5 == "degraded") d = 1; else if (d && $5 == "running") r = 1 } END { exit !r }' "$(h_log mon)" ||
    h_fail "no RUNNING after DEGRADED"
grep -q "lines are back" "$(h_log enc2)" || h_fail "no recovery message"
h_wait_exit dump2 5
read -r _ _ count _ lost _ _ < <(tail -n 1 "$(h_log dump2)")
h_assert "$count" -eq "$(enc_result counts)" "count after the outage ($count) equals the truth"
awk '$6 % 8 >= 4 { f = 1 } END { exit !f }' "$(h_log dump2)" || h_fail "no FLAG_OVERFLOW after the outage"

# without CAP_SYS_NICE SCHED_FIFO is refused: it says so and runs anyway
unset FAKE_ENC_SCRIPT
h_start enc3 setpriv --bounding-set -sys_nice --inh-caps -sys_nice env LD_PRELOAD="$ENC_FAKE" \
    "$H_BIN/encoder_reader" --config "$H_TMP/ok.json"
st=$(enc_status enc)
grep -q "running .*(no SCHED_FIFO)" <<<"$st" || h_fail "STATUS does not say SCHED_FIFO is missing: $st"
h_stop enc3 || h_fail "enc3 exit status"
grep -q "SCHED_FIFO priority 50 not permitted (Operation not permitted)" "$(h_log enc3)" ||
    h_fail "no message about the refused SCHED_FIFO: $(cat "$(h_log enc3)")"
h_pass
