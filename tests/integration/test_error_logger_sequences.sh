#!/usr/bin/env bash
# error_logger on hand-made message sequences replayed with lcm-logplayer (error_logger under valgrind):
# estimates that arrive before their references, references out of order, a reference gap (counted
# unpaired, and DEGRADED while it lasts), known per-axis offsets, a 6D estimator's heading offset
# removed, malformed messages counted, unknown channels and LCM_SELF_TEST ignored, ATTITUDE_ERROR live,
# the summary equal to evaluate --score's on the same log; then two interleaved encoders (roll and yaw,
# across +-180 deg) as the reference. Also: bad config and a used run directory exit 2.
. "$(dirname "$0")/../lib/harness.sh"
check() { python3 "$H_ROOT/tests/integration/error_logger_check.py" "$@"; }

# phase 1: REFERENCE at 100 Hz (yaw turning at 30 deg/s through -180; each even reference arrives after
# the odd one after it), two estimators at 200 Hz running 10 ms ahead of it: ekf off by (+1, -2, +3) deg,
# kf 6D (NO_MAG) with a 25 deg heading offset; no reference in (1.5 s, 2.7 s)
awk 'BEGIN {
    T0 = 1767225600000000; r = 4; p = -6
    for (j = 0; j <= 800; j++) {
        te = j * 5000 + 10000
        if (te < 4000000) {
            y = -170 + te * 3e-5
            printf "ATTITUDE_EKF att ekf %.0f %.9f %.9f %.9f\n", T0 + te, r + 1, p - 2, y + 3
            printf "ATTITUDE_KF att kf %.0f %.9f %.9f %.9f 16\n", T0 + te, r, p, y + 25
        }
        tr = j * 5000
        if (tr % 10000 == 0 && (tr <= 1500000 || tr >= 2700000)) {
            line = sprintf("REFERENCE att reference %.0f %.9f %.9f %.9f", T0 + tr, r, p, -170 + tr * 3e-5)
            nxt = tr + 10000
            if ((tr / 10000) % 2 == 0 && nxt <= 4000000 && (nxt <= 1500000 || nxt >= 2700000)) held = line
            else { print line; if (held != "") print held; held = "" }
        }
        if (j == 100) {
            print "ATTITUDE_EKF raw deadbeef00"           # not an attitude_t: malformed
            print "ATTITUDE_KF attcut kf 0 0 0 0"         # an attitude_t cut short: malformed
            printf "FOO att foo %.0f 0 0 0\n", T0 + te    # not an estimate channel: ignored
            print "LCM_SELF_TEST raw 00"
        }
        print "wait 0.005"
    }
}' >"$H_TMP/seq1.txt"
"$H_BUILD/tests/tools/seqlog" "$H_TMP/seq1.lcm" <"$H_TMP/seq1.txt" || h_fail "seqlog"

cat >"$H_TMP/el.json" <<'EOF'
{"reference_timeout_s": 0.5, "error_period_s": 0.2, "summary_period_s": 0}
EOF
# bad config and a run directory that holds results exit 2 before anything
echo '{"max_gap_s": -1}' >"$H_TMP/bad.json"
"$H_BIN/error_logger" --config "$H_TMP/bad.json" --run-dir "$H_TMP/never" 2>"$H_TMP/bad.err"
h_assert $? -eq 2 "bad config: exit 2"
grep -q 'bad.json: \$.max_gap_s' "$H_TMP/bad.err" || h_fail "bad config message: $(cat "$H_TMP/bad.err")"
h_assert ! -e "$H_TMP/never" "nothing created for a bad config"

h_start status "$H_BIN/bus_monitor" --print-status --quiet
h_start errors lcm-logger -q -c ATTITUDE_ERROR -f "$H_TMP/errors.lcm"
h_start el $H_VALGRIND "$H_BIN/error_logger" --config "$H_TMP/el.json" --run-dir "$H_TMP/run1"
"$H_BIN/bus_monitor" --wait-instance error_logger --timeout 30 --quiet || h_fail "error_logger did not start"
sleep 1 # lcm-logger has no readiness signal
lcm-logplayer -s 1 "$H_TMP/seq1.lcm" >"$H_TMP/player.out" 2>&1 || h_fail "lcm-logplayer: $(cat "$H_TMP/player.out")"
sleep 0.5
h_stop el 30 || h_fail "error_logger exit status $? after SIGTERM (99 = valgrind found a leak or an error)"
sleep 0.5 # lcm-logger 1.3.1 drops what it has not written when it exits (docs/developing.md#lcm-131-pitfalls, 10)
h_stop errors
h_stop status

run=$H_TMP/run1
for f in samples.csv summary.json table.txt; do h_assert -s "$run/$f" "run directory has $f"; done
"$H_BIN/evaluate" --log "$H_TMP/seq1.lcm" --score --summary "$H_TMP/evaluate.json" --quiet || h_fail "evaluate --score"
check same "$run/summary.json" "$H_TMP/evaluate.json" || h_fail "summary differs from evaluate --score's"

# 798 estimates each; the 239 with utime in the gap are unpaired, the rest scored
for a in ekf kf; do
    h_assert "$(check get "$run/summary.json" $a samples)" -eq 798 "$a: samples"
    h_assert "$(check get "$run/summary.json" $a unpaired)" -eq 239 "$a: unpaired (reference gap)"
    h_assert "$(check get "$run/summary.json" $a scored)" -eq 559 "$a: scored"
done
for ax in roll:1 pitch:2 yaw:3; do
    h_assert_num "$(check get "$run/summary.json" ekf "${ax%:*}" max_abs_deg)" "==" "${ax#*:}" "ekf ${ax%:*}: max error = the offset"
    h_assert_num "$(check get "$run/summary.json" ekf "${ax%:*}" rmse_deg)" "==" "${ax#*:}" "ekf ${ax%:*}: RMSE = the offset"
done
h_assert_num "$(check get "$run/summary.json" kf heading_offset_deg)" "==" 25 "kf (6D): heading offset estimated"
h_assert_num "$(check get "$run/summary.json" kf yaw max_abs_deg)" "<" 1e-4 "kf: yaw error after the offset"
python3 -c 'import json,sys; a=json.load(open(sys.argv[1]))["algorithms"]; sys.exit(sorted(a) != ["ekf", "kf"])' \
    "$run/summary.json" || h_fail "unknown channel FOO scored: $(cat "$run/summary.json")"

# the CSV: one row per scored sample, the known errors in every row, the reference interpolated
h_assert "$(head -n 1 "$run/samples.csv")" = "utime,t_s,algorithm,est_roll_deg,est_pitch_deg,est_yaw_deg,ref_roll_deg,ref_pitch_deg,ref_yaw_deg,err_roll_deg,err_pitch_deg,err_yaw_deg,err_heading_deg,err_inclination_deg,err_total_deg" "CSV header"
h_assert "$(grep -c ',ekf,' "$run/samples.csv")" -eq 559 "CSV rows of ekf"
h_assert "$(grep -c ',kf,' "$run/samples.csv")" -eq 559 "CSV rows of kf"
bad=$(awk -F, '$3 == "ekf" && ($10 != "1.0000" || $11 != "2.0000" || $12 != "3.0000" || $6 + 0 < -180 || $6 + 0 > 180) ||
               NR > 1 && NF != 15' "$run/samples.csv" | head -n 3)
h_assert -z "$bad" "CSV rows with other errors: $bad"
# at utime T0 + 0.105 s the reference yaw is interpolated between two references: -166.85 deg
grep -q '^1767225600105000,[0-9.]*,ekf,5.0000,-8.0000,-163.8500,4.0000,-6.0000,-166.8500,' "$run/samples.csv" ||
    h_fail "interpolated row: $(grep '^1767225600105000,' "$run/samples.csv")"

# STATUS: malformed counted, DEGRADED during the gap, RUNNING again afterwards
st=$(h_log status)
grep -q "error_logger/error_logger .* running .*2 algorithms against reference" "$st" || h_fail "no running STATUS"
grep -q "error_logger .* degraded .*no reference on REFERENCE" "$st" || h_fail "not degraded while the reference was gone"
tail -n 20 "$st" | grep -q "error_logger .* running .*malformed: ATTITUDE_EKF 1 ATTITUDE_KF 1" ||
    h_fail "malformed messages not counted per channel in STATUS: $(tail -n 3 "$st")"
python3 -c 'import json,sys; m=json.load(open(sys.argv[1]))["malformed_messages"]; sys.exit(m != {"ATTITUDE_EKF": 1, "ATTITUDE_KF": 1})' \
    "$run/summary.json" || h_fail "malformed messages not in the summary: $(head -n 3 "$run/summary.json")"
awk '/error_logger/ && / degraded / {d = 1} d && /error_logger/ && / running / {r = 1} END {exit !r}' "$st" ||
    h_fail "not running again after the gap"
grep -q "ATTITUDE_EKF: a malformed message (5 bytes, not a whole attitude_t)" "$(h_log el)" || h_fail "no warning for the malformed message"

# ATTITUDE_ERROR: both algorithms, several times, running RMSE = the known offsets
check errors "$H_BUILD/gen/python" "$H_TMP/errors.lcm" >"$H_TMP/errors.txt" || h_fail "decoding ATTITUDE_ERROR"
h_assert "$(grep -c '^ekf reference' "$H_TMP/errors.txt")" -ge 10 "ATTITUDE_ERROR messages of ekf"
h_assert "$(grep -c '^kf reference' "$H_TMP/errors.txt")" -ge 10 "ATTITUDE_ERROR messages of kf"
awk '$1 == "ekf" && ($4 != "1.000000" || $5 != "2.000000" || $6 != "3.000000") {bad = 1} END {exit bad}' "$H_TMP/errors.txt" ||
    h_fail "ATTITUDE_ERROR running RMSE: $(head -n 3 "$H_TMP/errors.txt")"
awk '$1 == "ekf" && $3 < last {bad = 1} $1 == "ekf" {last = $3} END {exit bad}' "$H_TMP/errors.txt" || h_fail "running n decreases"

# the run directory is not overwritten
"$H_BIN/error_logger" --run-dir "$run" 2>"$H_TMP/used.err"
h_assert $? -eq 2 "used run directory: exit 2"
grep -q "exists already: run directory .*run1 holds an earlier run" "$H_TMP/used.err" || h_fail "used run directory message: $(cat "$H_TMP/used.err")"

# phase 2: no REFERENCE, two encoders (roll, yaw) at 100 Hz, 5 ms apart, yaw through +-180
awk 'BEGIN {
    T0 = 1767225600000000
    for (j = 0; j < 400; j++) {
        t = j * 5000
        te = t + 2000
        printf "ATTITUDE_EKF att ekf %.0f %.9f 7 %.9f\n", T0 + te, 1 + te * 2e-6 + 1, 175 + te * 1e-5 + 3
        if (j % 2 == 0) printf "ENCODER_ROLL enc %.0f 0 %.9f\n", T0 + t, 1 + t * 2e-6
        else { y = 175 + t * 1e-5; if (y >= 180) y -= 360; printf "ENCODER_YAW enc %.0f 2 %.9f\n", T0 + t, y }
        print "wait 0.005"
    }
}' >"$H_TMP/seq2.txt"
"$H_BUILD/tests/tools/seqlog" "$H_TMP/seq2.lcm" <"$H_TMP/seq2.txt" || h_fail "seqlog 2"
h_start el2 "$H_BIN/error_logger" --config "$H_TMP/el.json" --run-dir "$H_TMP/run2"
"$H_BIN/bus_monitor" --wait-instance error_logger --timeout 10 --quiet || h_fail "error_logger 2 did not start"
lcm-logplayer -s 2 "$H_TMP/seq2.lcm" >"$H_TMP/player2.out" 2>&1 || h_fail "lcm-logplayer 2"
sleep 0.5
h_stop el2 || h_fail "error_logger 2 exit status"
s2=$H_TMP/run2/summary.json
grep -q '"reference": "encoder"' "$s2" || h_fail "reference not encoder: $(cat "$s2")"
h_assert_num "$(check get "$s2" ekf roll max_abs_deg)" "<" 1.0001 "encoder roll error"
h_assert_num "$(check get "$s2" ekf roll mean_abs_deg)" ">" 0.9999 "encoder roll error"
h_assert_num "$(check get "$s2" ekf yaw max_abs_deg)" "<" 3.0001 "encoder yaw error across +-180"
h_assert_num "$(check get "$s2" ekf yaw mean_abs_deg)" ">" 2.9999 "encoder yaw error across +-180"
h_assert "$(check get "$s2" ekf scored)" -ge 395 "encoder: scored"
check get "$s2" ekf pitch >/dev/null 2>&1 && h_fail "pitch has no encoder but is in the summary"
awk -F, 'NR > 1 && $8 != "" {exit 1}' "$H_TMP/run2/samples.csv" || h_fail "CSV has a pitch reference"
grep -q "^ekf .*  -  " "$H_TMP/run2/table.txt" || h_fail "table: $(cat "$H_TMP/run2/table.txt")"
h_pass
