#!/usr/bin/env bash
# A reference that may be wrong is never scored as if it were right (logs forged with logforge from a
# simulator run, scored by evaluate --encoder and by error_logger live on lcm-logplayer's replay):
#  - the encoder reports 3 lost edges from its 300th message on (10000 IMU samples, 1000 encoder
#    readings, no index): an integrity event; every sample after it is scored apart as unverified, the
#    summary says so per algorithm and overall, the table prints a warning naming the event, --strict
#    exits 1 (before: scored as usual, "lost_edges" never read);
#  - the same with an index zero at message 500: verified again from there;
#  - the clean log: no event, --strict exits 0.
. "$(dirname "$0")/../lib/harness.sh"
B=$H_BIN
F=$H_BUILD/tests/tools/logforge
C=$H_ROOT/config
"$B/platform_sim" --config "$C/platform_sim.json" --log "$H_TMP/clean.lcm" --duration 10 >/dev/null 2>&1 || h_fail "platform_sim"
# encoder_t: lost_edges is the int64 at byte 41, flags the int32 at 49 (after the fingerprint and
# utime, seq, count, angle, axis)
"$F" "$H_TMP/clean.lcm" "$H_TMP/lost.lcm" set64on:ENCODER:300:41:3 || h_fail "logforge lost"
"$F" "$H_TMP/clean.lcm" "$H_TMP/index.lcm" set64on:ENCODER:300:41:3 set32:ENCODER:500:49:9 || h_fail "logforge index"
ev() { # log summary [options]
    "$B/evaluate" --log "$1" --config "$C/estimators/ekf.json" --input-channel IMU_RAW --encoder --summary "$2" "${@:3}"
}
ev "$H_TMP/clean.lcm" "$H_TMP/clean.json" --strict >"$H_TMP/clean.out" 2>&1 || h_fail "clean log with --strict: exit $?"
ev "$H_TMP/lost.lcm" "$H_TMP/lost.json" >"$H_TMP/lost.out" 2>&1 || h_fail "evaluate lost: $(cat "$H_TMP/lost.out")"
grep -q "WARNING: reference integrity: 1 events (1 lost edges) from utime 1767225603000000: [0-9]* samples scored apart as unverified" \
    "$H_TMP/lost.out" || h_fail "no warning line: $(cat "$H_TMP/lost.out")"
h_expect 1 "--strict: 1 reference integrity events (the first at utime 1767225603000000)" \
    ev "$H_TMP/lost.lcm" "$H_TMP/strict.json" --strict
ev "$H_TMP/index.lcm" "$H_TMP/index.json" >/dev/null 2>&1 || h_fail "evaluate index"
python3 - "$H_TMP/clean.json" "$H_TMP/lost.json" "$H_TMP/index.json" <<'PY' || h_fail "summaries"
import json, sys
clean, lost, index = (json.load(open(f)) for f in sys.argv[1:])
c, l, i = (d["algorithms"]["ekf"] for d in (clean, lost, index))
assert clean["reference_integrity"] == {"events": 0, "unverified_samples": 0, "first_event_utime": -1}, clean
ri = lost["reference_integrity"]
assert ri["events"] == 1 and ri["first_event_utime"] == 1767225603000000 and ri["lost edges"] == 1, ri
assert l["reference_integrity"]["events"] == 1, l
# from 3.0 s to the end (7 s of 1 kHz samples) unverified; the rest scored as before
assert 6900 <= l["reference_integrity"]["unverified_samples"] <= 7000, l["reference_integrity"]
assert l["scored"] == c["scored"] and "unverified" in l and "roll" in l["unverified"], l
assert l["roll"]["rmse_deg"] != c["roll"]["rmse_deg"]  # the figures hold only the verified samples
# an index zero at 5.0 s: unverified from 3 to 5 s only
assert 1990 <= i["reference_integrity"]["unverified_samples"] <= 2020, i["reference_integrity"]  # and the samples up to that reading
print("unverified samples: %d without an index, %d with the index at 5 s" % (
    l["reference_integrity"]["unverified_samples"], i["reference_integrity"]["unverified_samples"]))
PY

# error_logger live, on the replay of the forged log: the same event, and --strict exits 1
h_start el "$B/error_logger" --run-dir "$H_TMP/run" --strict
"$B/bus_monitor" --wait-instance error_logger --timeout 10 --quiet || h_fail "error_logger did not start"
h_start ekf "$B/estimator" --config "$C/estimators/ekf.json" --input-channel IMU_RAW
"$B/bus_monitor" --wait-instance ekf --state running,degraded --timeout 10 --quiet || h_fail "estimator did not start"
lcm-logplayer -s 2 -e 'IMU_RAW|ENCODER' "$H_TMP/lost.lcm" >/dev/null 2>&1 || h_fail "lcm-logplayer"
sleep 1
h_stop ekf
h_stop el 10
h_assert $? -eq 1 "error_logger --strict exit status after an integrity event"
grep -q "WARNING: reference integrity: 1 events (1 lost edges)" "$H_TMP/run/table.txt" || h_fail "table: $(cat "$H_TMP/run/table.txt")"
python3 -c 'import json,sys; r=json.load(open(sys.argv[1]))["reference_integrity"]; assert r["events"] == 1 and r["unverified_samples"] > 5000, r' \
    "$H_TMP/run/summary.json" || h_fail "live summary: $(head -n 4 "$H_TMP/run/summary.json")"
h_pass
