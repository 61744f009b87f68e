#!/usr/bin/env bash
# A run that could not write what it should have ends non-zero and says exactly what was written:
#  - error_logger with a full disk (a 64 kB file-size limit): exit 1, its last line says samples.csv is
#    incomplete and how many rows it holds, and the file holds exactly that many whole rows (before: exit
#    1 but "16000 rows in samples.csv, summary.json, table.txt", the CSV ending mid-row);
#  - launch.sh when the recorder dies during the run: the run stops, says why and exits 1 (before: 0);
#  - launch.sh --check, estimator and mag_calibrator --check-config load what a config names (a broken
#    site or calibration file), as a start would: exit 2 (before: "ready" / valid).
. "$(dirname "$0")/../lib/harness.sh"
B=$H_BIN
C=$H_ROOT/config
"$B/platform_sim" --config "$C/platform_sim.json" --log "$H_TMP/sim.lcm" --duration 4 >/dev/null 2>&1 || h_fail "platform_sim"
"$B/evaluate" --log "$H_TMP/sim.lcm" --config "$C/estimators/ekf.json" --input-channel IMU_RAW --output "$H_TMP/est.lcm" \
    --summary "$H_TMP/e.json" --quiet || h_fail "evaluate"
"$H_BUILD/tests/tools/logforge" --merge "$H_TMP/sim.lcm" "$H_TMP/est.lcm" "$H_TMP/run.lcm" || h_fail "logforge"

# ---- a full disk under error_logger
h_start el bash -c "ulimit -f 64; exec '$B/error_logger' --run-dir '$H_TMP/full'"
"$B/bus_monitor" --wait-instance error_logger --timeout 10 --quiet || h_fail "error_logger did not start"
lcm-logplayer -s 4 "$H_TMP/run.lcm" >/dev/null 2>&1 || h_fail "lcm-logplayer"
sleep 0.5
h_stop el 10
h_assert $? -eq 1 "error_logger exit status with a full disk"
last=$(grep "samples.csv INCOMPLETE" "$(h_log el)" | tail -n 1)
[[ $last =~ samples.csv\ INCOMPLETE:\ ([0-9]+)\ of\ ([0-9]+)\ rows\ written ]] || h_fail "last line: $last"
written=${BASH_REMATCH[1]} all=${BASH_REMATCH[2]}
h_assert "$written" -lt "$all" "fewer rows written ($written) than scored ($all)"
h_assert "$(($(wc -l <"$H_TMP/full/samples.csv") - 1))" -eq "$written" "samples.csv holds the rows it says"
h_assert "$(tail -c 1 "$H_TMP/full/samples.csv" | od -An -c | tr -d ' ')" = '\n' "samples.csv ends with a whole row"
grep -q "; summary.json; table.txt;" <<<"$last" || h_fail "summary and table (small) should be written: $last"

# ---- the recorder dies during a launch run
bash "$H_ROOT/scripts/launch.sh" sim --duration 6 --run-dir "$H_TMP/rec" --no-plots >"$H_TMP/launch.out" 2>&1 &
lpid=$!
for ((i = 0; i < 100; i++)); do grep -q "all .* services up" "$H_TMP/launch.out" && break; sleep 0.1; done
pkill -KILL -f "lcm-logger .*$H_TMP/rec/session.lcm" || h_fail "no recorder to kill: $(cat "$H_TMP/launch.out")"
wait $lpid
h_assert $? -eq 1 "launch.sh exit status when the recorder died"
grep -q "the recorder (lcm-logger) stopped" "$H_TMP/launch.out" || h_fail "no reason given: $(tail -n 20 "$H_TMP/launch.out")"
grep -q "the run FAILED" "$H_TMP/launch.out" || h_fail "no failure line"

# ---- --check-config loads what a config names
cd "$H_TMP" || exit 1
echo '{"latitude_deg": 95, "longitude_deg": 10}' >badsite.json
echo '{"name": "e", "algorithm": "ekf", "site": "badsite.json"}' >e.json
h_expect 2 'badsite.json: $.latitude_deg: 95 is out of range' "$B/estimator" --check-config --config e.json
echo '{"latitude_deg": 45, "longitude_deg": 10}' >site.json
echo '{broken' >cal.json
echo '{"calibration_file": "cal.json", "site_file": "site.json"}' >mc.json
h_expect 2 "cal.json: line 1, column" "$B/mag_calibrator" --check-config --config mc.json
h_expect 2 "badsite.json: \$.latitude_deg" bash "$H_ROOT/scripts/launch.sh" sim --check --config ekf="$H_TMP/e.json"
h_pass
