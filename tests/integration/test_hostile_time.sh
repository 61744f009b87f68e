#!/usr/bin/env bash
# Bad timestamps never freeze or corrupt a result (logs forged here with tests/tools/logforge):
#  - offline (evaluate): one IMU sample an hour ahead, one an hour behind, and a clock step of the
#    whole input and reference back by 2 s (an NTP step of the lab PC) cost the estimators the few
#    skipped samples only: the figures are those of the clean log without those samples, and the
#    skips are in the summary; scored from a recording of the estimates (as error_logger scores), the
#    same figures and the step counted once;
#  - a reference sample out of sequence is skipped and counted; a reference with q = 0 and an
#    estimate with a NaN q are never scored (counted as a reference gap and as malformed); estimates
#    missing from a log are counted from the gaps in their seq;
#  - live: the estimator process, replayed the forged log by lcm-logplayer, publishes an estimate for
#    every sample, goes DEGRADED while it skips and RUNNING again with the counts.
. "$(dirname "$0")/../lib/harness.sh"
B=$H_BIN
F=$H_BUILD/tests/tools/logforge
C=$H_ROOT/config/estimators
cfgs=(--config "$C/complementary.json" --config "$C/kalman.json" --config "$C/ekf.json")
"$B/platform_sim" --log "$H_TMP/clean.lcm" --duration 10 >/dev/null 2>&1 || h_fail "platform_sim"
"$F" "$H_TMP/clean.lcm" "$H_TMP/jumps.lcm" shift:IMU_RAW:3000:3600000000 shift:IMU_RAW:4000:-3600000000 \
    step:IMU_RAW:6000:-2000000 step:REFERENCE:6000:-2000000 step:ENCODER:600:-2000000 shift:REFERENCE:2000:3600000000 ||
    h_fail "logforge"
# the clean log without the samples the guard skips: the two outliers, and the first four samples on
# the new base (they only confirm it); the reference skips its outlier and four samples the same way.
# Missing samples alone move a filter's figures (the EKF on this uncalibrated input: 0.09 deg for the
# four at 6 s), so the forged log is compared with this one.
"$F" "$H_TMP/clean.lcm" "$H_TMP/same.lcm" drop:IMU_RAW:3000:1 drop:IMU_RAW:4000:1 drop:IMU_RAW:6000:4 \
    drop:REFERENCE:2000:1 drop:REFERENCE:6000:4 || h_fail "logforge drop"
for l in same jumps; do
    "$B/evaluate" --log "$H_TMP/$l.lcm" "${cfgs[@]}" --input-channel IMU_RAW --summary "$H_TMP/$l.json" >"$H_TMP/$l.out" 2>&1 ||
        h_fail "evaluate $l: $(cat "$H_TMP/$l.out")"
done
python3 - "$H_TMP/same.json" "$H_TMP/jumps.json" <<'PY' || h_fail "evaluate on the forged log: $(cat "$H_TMP/jumps.out")"
import json, sys
same, bad = (json.load(open(f)) for f in sys.argv[1:])
# one outlier, and the four samples that confirmed the step
assert bad["reference_time"] == {"skipped": 5, "steps": 1}, bad["reference_time"]
for name, a in bad["algorithms"].items():
    c = same["algorithms"][name]
    # two outliers and the samples that confirmed the step (confirm - 1 = 4)
    assert a["time_skipped"] == 6 and a["time_steps"] == 1 and a["skipped"] == 6, (name, a)
    assert abs(a["total"]["rmse_deg"] - c["total"]["rmse_deg"]) < 0.02, (name, a["total"], c["total"])
    assert a["scored"] == c["scored"], (name, a["scored"], c["scored"])
    print("%s: total RMSE %.3f (without those samples %.3f), %d samples skipped for time, %d step" % (
        name, a["total"]["rmse_deg"], c["total"]["rmse_deg"], a["time_skipped"], a["time_steps"]))
PY
grep -q "warning: ekf: 6 samples skipped for an out-of-sequence utime, 1 clock steps of its input" "$H_TMP/jumps.out" ||
    h_fail "no warning in the table: $(cat "$H_TMP/jumps.out")"
# scored as error_logger scores them (the estimates of the forged log recorded with it): the same
# figures, the step counted once, no estimate paired with a reference of the other side of the step
"$B/evaluate" --log "$H_TMP/jumps.lcm" --config "$C/ekf.json" --input-channel IMU_RAW --output "$H_TMP/jest.lcm" \
    --summary "$H_TMP/jest.json" --quiet || h_fail "evaluate --output on the forged log"
"$F" --merge "$H_TMP/jumps.lcm" "$H_TMP/jest.lcm" "$H_TMP/jscored.lcm" || h_fail "logforge --merge jumps"
"$B/evaluate" --log "$H_TMP/jscored.lcm" --score --summary "$H_TMP/jscore.json" --quiet || h_fail "evaluate --score jumps"
python3 - "$H_TMP/jest.json" "$H_TMP/jscore.json" <<'PY' || h_fail "scored from the log: $(cat "$H_TMP/jscore.json")"
import json, sys
off, sc = (json.load(open(f))["algorithms"]["ekf"] for f in sys.argv[1:])
assert sc["time_steps"] == 1 and sc["time_skipped"] == 6 and sc["scored"] == off["scored"], sc
assert abs(sc["total"]["rmse_deg"] - off["total"]["rmse_deg"]) < 1e-3, (sc["total"], off["total"])
assert abs(sc["total"]["max_abs_deg"] - off["total"]["max_abs_deg"]) < 1e-3, (sc["total"], off["total"])
PY

# invalid quaternions: a zero reference, and (scored from the log) a NaN estimate
"$B/evaluate" --log "$H_TMP/clean.lcm" --config "$C/ekf.json" --input-channel IMU_RAW --output "$H_TMP/est.lcm" \
    --summary "$H_TMP/est.json" --quiet || h_fail "evaluate --output"
"$F" "$H_TMP/est.lcm" "$H_TMP/badq.lcm" setq:ATTITUDE_EKF:100:nan,0,0,0 setq:ATTITUDE_EKF:101:0.5,0,0,0 \
    drop:ATTITUDE_EKF:300:7 || h_fail "logforge est"
"$F" "$H_TMP/clean.lcm" "$H_TMP/zeroref.lcm" setq:REFERENCE:5000:0,0,0,0 || h_fail "logforge ref"
"$B/evaluate" --log "$H_TMP/zeroref.lcm" --config "$C/ekf.json" --input-channel IMU_RAW --summary "$H_TMP/zr.json" \
    >"$H_TMP/zr.out" || h_fail "evaluate zeroref"
grep -q "note: the reference has 1 samples without a usable attitude" "$H_TMP/zr.out" || h_fail "zero reference: $(cat "$H_TMP/zr.out")"
python3 -c 'import json,sys; a=json.load(open(sys.argv[1]))["algorithms"]["ekf"]; assert a["reference_gaps"] == 1 and a["total"]["max_abs_deg"] < 20, a' \
    "$H_TMP/zr.json" || h_fail "a zero reference was scored: $(cat "$H_TMP/zr.json")"
# the forged estimates with the clean log's reference, scored as error_logger scores them
"$F" --merge "$H_TMP/clean.lcm" "$H_TMP/badq.lcm" "$H_TMP/scored.lcm" || h_fail "logforge --merge"
"$B/evaluate" --log "$H_TMP/scored.lcm" --score --summary "$H_TMP/score.json" >"$H_TMP/score.out" || h_fail "evaluate --score"
grep -q "warning: ekf: 2 estimates with a NaN or non-unit quaternion were not scored" "$H_TMP/score.out" ||
    h_fail "malformed estimates: $(cat "$H_TMP/score.out")"
grep -q "warning: ekf: 7 estimates missing (gaps in their seq: lost on the bus or by the recorder)" "$H_TMP/score.out" ||
    h_fail "missing estimates: $(cat "$H_TMP/score.out")"
python3 -c 'import json,sys; a=json.load(open(sys.argv[1]))["algorithms"]["ekf"]; assert a["malformed"] == 2 and a["missing"] == 7 and a["total"]["max_abs_deg"] < 20, a' \
    "$H_TMP/score.json" || h_fail "malformed estimates were scored: $(cat "$H_TMP/score.json")"

# live: the forged log through the estimator process
h_start status "$B/bus_monitor" --print-status --quiet
"$B/bus_monitor" --wait-instance bus_monitor --timeout 10 --quiet || h_fail "bus_monitor did not start"
h_start rec "$H_BUILD/tests/tools/lcmrec" "$H_TMP/live.lcm" 'ATTITUDE_EKF'
h_start ekf "$B/estimator" --config "$C/ekf.json" --input-channel IMU_RAW
for ((i = 0; i < 200; i++)); do grep -q "^STATUS estimator/ekf " "$(h_log status)" && break; sleep 0.05; done
sleep 0.5
lcm-logplayer -s 2 -e IMU_RAW "$H_TMP/jumps.lcm" >"$H_TMP/player.out" 2>&1 || h_fail "lcm-logplayer: $(cat "$H_TMP/player.out")"
sleep 1.2
h_stop ekf || h_fail "estimator exit status"
h_stop status
sleep 0.3
h_stop rec || h_fail "the recorder failed"
n=$("$B/logdump" "$H_TMP/live.lcm" | awk '$1 == "ATTITUDE_EKF" { print $3 }')
h_assert "${n:-0}" -eq 10000 "an estimate for every one of the 10000 samples"
st=$(grep "^STATUS estimator/ekf " "$(h_log status)")
grep -q "degraded .*IMU_RAW: utime [0-9]* is out of sequence" <<<"$st" || h_fail "no DEGRADED while skipping: $st"
tail -n 1 <<<"$st" | grep -q " in 10000 out 10000 dropped 6 " || h_fail "last STATUS: $(tail -n 1 <<<"$st")"
grep -q "time in sequence again; 6 samples skipped for their time (2 isolated outliers), 1 clock steps" <<<"$st" ||
    h_fail "no counts on STATUS: $st"
h_pass
