#!/usr/bin/env bash
# A flood of malformed messages (a log forged here with tests/tools/logforge, played by lcm-logplayer):
# attitude_t and status_t whose first string claims 60 kB and is cut short, truncated imu_t, and other
# types on the channels. Every consumer counts them per channel on STATUS, logs them rate-limited
# (one line, then a count every few seconds), and keeps flat memory: the resident size after 10 000 of
# them within a few MB of the start (before: error_logger grew from 3.8 to 359 MB, bus_monitor to 183
# MB, from the strings LCM 1.3.1 allocates for a message it then fails to decode). error_logger, the
# estimator and mag_calibrator apply run under valgrind at the end: no byte lost.
. "$(dirname "$0")/../lib/harness.sh"
B=$H_BIN
F=$H_BUILD/tests/tools/logforge
C=$H_ROOT/config
export LCM_DEFAULT_URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
"$B/platform_sim" --config "$C/platform_sim.json" --log "$H_TMP/sim.lcm" --duration 1 >/dev/null 2>&1 || h_fail "platform_sim"
# 2500 each: attitude_t (algorithm claims 60 kB) on an estimate channel, status_t (service claims 60 kB)
# on STATUS, imu_t cut in half on IMU_RAW, a status_t on IMU_RAW
"$F" "$H_TMP/sim.lcm" "$H_TMP/flood.lcm" copy:REFERENCE:20:1:ATTITUDE_EKF cut:IMU_RAW:30:2500:50 >/dev/null ||
    h_fail "logforge"
"$F" "$H_TMP/flood.lcm" "$H_TMP/flood2.lcm" bigstr:ATTITUDE_EKF:0:2500:24:60000 >/dev/null || h_fail "logforge bigstr"
# and a status_t with a 60 kB service name, from a real STATUS
h_start once "$B/bus_monitor" --duration 1.5 --quiet
h_start rec "$H_BUILD/tests/tools/lcmrec" "$H_TMP/status.lcm" STATUS
sleep 1.8
h_stop rec || true
# on the simulator's time (the recording has today's event timestamps, which lcm-logplayer would wait for)
t_sim=$("$B/logdump" --channel IMU_RAW "$H_TMP/sim.lcm" | sed -n '2s/,.*//p')
t_rec=$("$B/logdump" --channel STATUS "$H_TMP/status.lcm" | sed -n '2s/,.*//p')
"$F" "$H_TMP/status.lcm" "$H_TMP/st.lcm" bigstr:STATUS:0:2500:16:60000 "evshift:*:0:$((t_sim - t_rec + 20000))" >/dev/null ||
    h_fail "logforge status"
"$F" --merge "$H_TMP/flood2.lcm" "$H_TMP/st.lcm" "$H_TMP/hostile.lcm" || h_fail "merge"
"$B/logdump" "$H_TMP/hostile.lcm" | tee "$H_TMP/dump.txt"

rss() { awk '/^VmRSS/ { print $2 }' "/proc/$1/status"; } # kB
h_start status stdbuf -oL "$B/bus_monitor" --print-status --quiet
h_start bm "$B/bus_monitor" --quiet --duration 60
h_start el "$B/error_logger" --run-dir "$H_TMP/run"
h_start ekf "$B/estimator" --config "$C/estimators/ekf.json" --input-channel IMU_RAW
h_start apply "$B/mag_calibrator" --config "$C/mag_calibrator_sim.json" apply
for n in error_logger ekf mag_calibrator; do "$B/bus_monitor" --wait-instance $n --state running,degraded --timeout 10 --quiet || h_fail "$n did not start"; done
sleep 0.5
declare -A before
for p in bm el ekf apply; do before[$p]=$(rss "${H_PIDS[$p]}"); done
for k in 1 2; do lcm-logplayer -s 20 "$H_TMP/hostile.lcm" >/dev/null 2>&1 || h_fail "lcm-logplayer"; done
sleep 3
for p in bm el ekf apply; do
    after=$(rss "${H_PIDS[$p]}")
    echo "$p: resident $((before[$p] / 1024)) MB before, $((after / 1024)) MB after the flood"
    h_assert "$((after - before[$p]))" -lt 8192 "$p: memory grew by $(((after - before[$p]) / 1024)) MB under the flood"
done
sleep 1.2 # a STATUS with the counts
h_stop el 10 || h_fail "error_logger exit status"
h_stop status # its output is written out
grep -q "STATUS error_logger/error_logger .*malformed: .*ATTITUDE_EKF [0-9]\{3,\}" "$(h_log status)" ||
    h_fail "error_logger: no malformed count per channel on STATUS: $(grep error_logger "$(h_log status)" | tail -n 2)"
grep -q "STATUS estimator/ekf .*malformed: IMU_RAW [0-9]\{3,\}" "$(h_log status)" || h_fail "estimator: no malformed count on STATUS"
grep -q "STATUS mag_calibrator/.*malformed: IMU_RAW [0-9]\{3,\}" "$(h_log status)" || h_fail "mag_calibrator: no malformed count on STATUS"
h_assert "$(grep -c "malformed message" "$(h_log ekf)")" -le 2 "the estimator logs the flood in a line or two"
python3 -c 'import json,sys; m=json.load(open(sys.argv[1]))["malformed_messages"]; assert m.get("ATTITUDE_EKF", 0) > 100, m' \
    "$H_TMP/run/summary.json" || h_fail "summary: $(head -n 3 "$H_TMP/run/summary.json")"
h_stop ekf; h_stop apply; h_stop bm

# valgrind: error_logger, the estimator and mag_calibrator apply over the hostile replay, nothing lost
h_start vel $H_VALGRIND "$B/error_logger" --run-dir "$H_TMP/vg"
h_start vekf $H_VALGRIND "$B/estimator" --config "$C/estimators/ekf.json" --input-channel IMU_RAW
h_start vapply $H_VALGRIND "$B/mag_calibrator" --config "$C/mag_calibrator_sim.json" apply
for n in error_logger ekf mag_calibrator; do
    "$B/bus_monitor" --wait-instance $n --state running,degraded --timeout 30 --quiet || h_fail "$n (valgrind) did not start"
done
lcm-logplayer -s 5 "$H_TMP/hostile.lcm" >/dev/null 2>&1
sleep 2
h_stop vel 30 || h_fail "error_logger under valgrind: exit $? (99 = a leak or memory error)"
h_stop vekf 30 || h_fail "estimator under valgrind: exit $? (99 = a leak or memory error)"
h_stop vapply 30 || h_fail "mag_calibrator apply under valgrind: exit $? (99 = a leak or memory error)"
h_pass
