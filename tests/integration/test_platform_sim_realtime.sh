#!/usr/bin/env bash
# platform_sim in real time over LCM udpm in the test's network namespace: IMU_RAW and REFERENCE at
# ~1000 Hz and ENCODER at ~100 Hz with every message received and no seq gap (bus_monitor), utimes on
# the sample grid and close to the wall clock (lcm-logger), STATUS running, and a clean stop on
# SIGTERM without leaks (valgrind). Rates are asserted with margins that hold on a loaded machine.
. "$(dirname "$0")/../lib/harness.sh"
S=$H_BIN/platform_sim

h_start monitor "$H_BIN/bus_monitor" --json "$H_TMP/count.json" --quiet
"$H_BIN/bus_monitor" --wait-instance bus_monitor --timeout 10 --quiet || h_fail "bus_monitor did not start"
h_start logger lcm-logger -q -f "$H_TMP/rt.lcm"
sleep 1 # lcm-logger has no readiness signal

h_start sim "$S" --duration 6
"$H_BIN/bus_monitor" --wait-instance platform_sim --timeout 10 --quiet || h_fail "no STATUS running from platform_sim"
h_wait_exit sim 30 || h_fail "platform_sim --duration 6 did not exit 0"
grep -q "published 6000 IMU, 600 encoder and 6000 reference messages" "$(h_log sim)" ||
    h_fail "platform_sim summary: $(tail -n 3 "$(h_log sim)")"
sleep 0.5
h_stop monitor || h_fail "bus_monitor exit status"
sleep 0.5 # lcm-logger 1.3.1 drops what it has not written when it exits (docs/developing.md#lcm-131-pitfalls, 10)
h_stop logger

field() { # channel key -> value from bus_monitor's JSON
    sed -n "s/.*\"$1\": {[^}]*\"$2\": \([0-9.]*\).*/\1/p" "$H_TMP/count.json"
}
for spec in IMU_RAW:6000:1000 REFERENCE:6000:1000 ENCODER:600:100; do
    IFS=: read -r ch n hz <<<"$spec"
    h_assert "$(field "$ch" messages)" = "$n" "$ch: every message received ($(cat "$H_TMP/count.json"))"
    h_assert "$(field "$ch" lost)" = 0 "$ch: no seq gaps"
    h_assert_num "$(field "$ch" rate_hz)" ">" "$(awk -v r="$hz" 'BEGIN { print 0.9 * r }')" "$ch rate"
    h_assert_num "$(field "$ch" rate_hz)" "<" "$(awk -v r="$hz" 'BEGIN { print 1.1 * r }')" "$ch rate"
done

# utimes are measurement times on the 1 ms grid (not arrival times), and near the receive time
"$H_BIN/logdump" --channel IMU_RAW "$H_TMP/rt.lcm" >"$H_TMP/imu.csv" || h_fail "logdump"
read -r rows offgrid maxlat < <(awk -F, 'NR > 1 {
        if (have && $3 == seq + 1 && $2 - ut != 1000) off++
        lat = $1 - $2; if (lat < 0) lat = -lat; if (lat > max) max = lat
        have = 1; seq = $3; ut = $2; n++ }
    END { print n + 0, off + 0, max + 0 }' "$H_TMP/imu.csv")
h_assert "$rows" -gt 5000 "lcm-logger recorded IMU_RAW ($rows)"
h_assert "$offgrid" -eq 0 "consecutive samples are 1000 us apart"
h_assert "$maxlat" -lt 500000 "utime within 0.5 s of the receive time (max $maxlat us)"

# without a duration it runs until SIGTERM, stops with status 0, and does not leak
h_start vsim $H_VALGRIND "$S" --lcm-url "udpm://239.255.76.67:7702?ttl=0"
"$H_BIN/bus_monitor" --lcm-url "udpm://239.255.76.67:7702?ttl=0" --wait IMU_RAW --count 500 --timeout 60 --quiet ||
    h_fail "platform_sim under valgrind published no IMU_RAW"
h_stop vsim 30 || h_fail "SIGTERM: exit status not 0 (99: valgrind found a leak or an error)"
h_pass
