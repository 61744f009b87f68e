#!/usr/bin/env bash
# lcm-logger records ahrslab messages and lcm-logplayer replays them to a real subscriber.
. "$(dirname "$0")/../lib/harness.sh"

log=$H_TMP/run.lcm
echo '{"instance": "recorded"}' >"$H_TMP/pub.json"
# lcm-logger 1.3.1: -l is broken (docs/developing.md#lcm-131-pitfalls, 2); it takes the URL from
# LCM_DEFAULT_URL
h_start logger lcm-logger -q -f "$log"
h_start publisher "$H_BIN/bus_monitor" --config "$H_TMP/pub.json"
h_wait_channel STATUS 5 3 || h_fail "no heartbeats to record"
h_stop publisher || h_fail "publisher exit status"
sleep 0.5 # lcm-logger 1.3.1 drops what it has not written when it exits (gotcha 10)
h_stop logger
h_wait_file "$log" 2 || h_fail "lcm-logger wrote nothing"

# the publisher is gone: whatever arrives now comes from the log
h_start receiver "$H_BIN/bus_monitor" --wait-instance recorded --timeout 10 --print-status --quiet
sleep 0.5
lcm-logplayer -s 1 "$log" >"$H_TMP/player.out" 2>&1 || h_fail "lcm-logplayer failed: $(cat "$H_TMP/player.out")"
h_wait_exit receiver 10 || h_fail "replayed STATUS of instance 'recorded' not received"
grep -q "^STATUS bus_monitor/recorded .* running" "$(h_log receiver)" || h_fail "replayed message not decoded"

# and the replayed messages are counted per channel with their type
"$H_BIN/bus_monitor" --duration 4 --json "$H_TMP/count.json" --quiet &
mon=$!
sleep 0.5
lcm-logplayer -s 2 "$log" >/dev/null 2>&1
wait $mon
grep -q '"STATUS": {"type": "status_t", "messages": [3-9]' "$H_TMP/count.json" ||
    h_fail "replay count wrong: $(cat "$H_TMP/count.json")"
h_pass
