#!/usr/bin/env bash
# The index pulse re-zeroes the count at the same place from either direction: after the first index
# every message equals the truth counted from the index, FLAG_INDEX_SEEN is set, each zeroing is flagged
# FLAG_INDEX_ZEROED on the next message, and repeated passes find no error. The same holds with inverted (active-low) outputs and "active_low": true.
. "$(dirname "$0")/../lib/harness.sh"
. "$H_ROOT/tests/lib/encoder.sh"

export FAKE_GPIO_PACE=virtual FAKE_ENC_INDEX=19 FAKE_ENC_INDEX_DEG=10
# from 0 up past the index at 10 deg, back below it, swings across it, and a hold on each side
export FAKE_ENC_SCRIPT="cpr:2000 move:+5@20 wait:0.3 move:+25@60 wait:0.3 move:-40@60 wait:0.3
    sine:25@1x2 move:+18@30 wait:0.3"

run() { # name invert active_low
    export FAKE_ENC_RESULT=$H_TMP/$1.truth FAKE_ENC_TRACE=$H_TMP/$1.trace FAKE_ENC_INVERT=$2
    enc_config "$H_TMP/$1.json" "\"line_index\": 19, \"active_low\": $3"
    enc_dump "$1.dump" 5
    sleep 0.3
    enc_start "$1" "$H_TMP/$1.json"
    h_wait_file "$FAKE_ENC_RESULT" 20 || h_fail "$1: the script did not finish"
    sleep 0.3
    h_stop "$1" || h_fail "$1: exit status"
    h_wait_exit "$1.dump" 6
    local dump
    dump=$(h_log "$1.dump")
    h_assert "$(enc_result index_at)" -eq 56 "$1: index at count 56 (10 deg)"
    h_assert "$(enc_result index_pulses)" -ge 4 "$1: the script crossed the index several times"
    # before the index: counted from the start (the hold at 5 deg); after it: from the index
    grep -q "^[0-9]* [0-9]* 28 [^ ]* 0 0 " "$dump" || h_fail "$1: no message at 5 deg (count 28) before the index"
    read -r n maxerr <<<"$(enc_compare "$H_TMP/$1.trace" "$dump")"
    h_assert "$n" -gt 100 "$1: enough messages ($n)"
    h_assert "$maxerr" -le 1 "$1: every message within one count of the truth (max error $maxerr)"
    read -r _ _ count _ lost flags _ < <(tail -n 1 "$dump")
    h_assert "$count" -eq $(($(enc_result counts) - 56)) "$1: final count $count relative to the index"
    h_assert "$flags" -eq 1 "$1: FLAG_INDEX_SEEN and nothing else"
    # each zeroing by the index is told on the next message (what confirms the count to a scorer)
    zeroed=$(awk '{ if (int($6 / 8) % 2) n++ } END { print n + 0 }' "$dump")
    h_assert "$zeroed" -ge 2 "$1: messages with FLAG_INDEX_ZEROED ($zeroed)"
    h_assert "$zeroed" -le "$(enc_result index_pulses)" "$1: FLAG_INDEX_ZEROED at most once per pulse ($zeroed)"
    h_assert "$lost" -eq 0 "$1: repeated index passes found the count consistent"
}
run plain 0 false
run inverted 1 true
h_pass
