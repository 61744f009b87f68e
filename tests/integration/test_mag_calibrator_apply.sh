#!/usr/bin/env bash
# mag_calibrator apply: IMU_RAW -> IMU. Without a calibration file it passes the data through and
# says so on STATUS; with one it applies hard/soft iron, gyro bias and accelerometer offset/scale and
# sets the calibrated flag;
# SIGHUP reloads the file (a broken one is refused, the old calibration kept, STATUS degraded); an
# accepted MAG_CALIBRATION takes effect at once; silence on IMU_RAW is DEGRADED until data return.
# Runs under valgrind (exit 99 on a leak or memory error).
. "$(dirname "$0")/../lib/harness.sh"
MC=$H_BIN/mag_calibrator
helper() { python3 "$H_ROOT/tests/lib/imu_log.py" --pydir "$H_BUILD/gen/python" "$@"; }
cd "$H_TMP" || exit 1

echo '{"calibration_file": "cal.json", "site_file": "", "input_timeout_s": 1}' >mc.json
T0=1782993600000000
for p in 0 1 2 3; do # one input log per phase, 200 samples each, told apart by their utime
    helper make "raw$p.lcm" --scenario rest --duration 2 --hard-iron 30,-45,12 --gyro-bias 0.01,0.02,0.03 \
        --start-utime $((T0 + p * 10000000)) --seed $p >/dev/null || h_fail "generating raw$p.lcm"
done

# every IMU message of a phase against its IMU_RAW: expected calibration as JSON, or "none"
check_phase() { # phase cal.json|none
    python3 - "$H_ROOT/tests/lib" "$H_BUILD/gen/python" "raw$1.lcm" rec.lcm "$2" <<'EOF'
import json, sys
sys.path.insert(0, sys.argv[1])
import imu_log
ahrslab = imu_log.bindings(sys.argv[2])
raw = {}
for _, ch, d in imu_log.read_log(sys.argv[3]):
    m = ahrslab.imu_t.decode(d)
    raw[m.utime] = m
cal = None if sys.argv[5] == "none" else json.load(open(sys.argv[5]))
n = 0
for _, ch, d in imu_log.read_log(sys.argv[4]):
    if ch != "IMU":
        continue
    m = ahrslab.imu_t.decode(d)
    r = raw.get(m.utime)
    if r is None:
        continue
    n += 1
    if cal is None:
        ok = m.mag == r.mag and m.gyro == r.gyro and m.flags == r.flags
    else:
        def correct(v, b, w):  # w (v - b)
            d3 = [v[i] - b[i] for i in range(3)]
            return [sum(w[3 * i + j] * d3[j] for j in range(3)) for i in range(3)]
        ident = [1, 0, 0, 0, 1, 0, 0, 0, 1]
        mag = correct(r.mag, cal.get("hard_iron_ut", [0, 0, 0]), cal.get("soft_iron", ident))
        acc = correct(r.accel, cal.get("accel_offset_m_s2", [0, 0, 0]), cal.get("accel_correction", ident))
        g = cal.get("gyro_bias_rad_s", [0, 0, 0])
        ok = (all(abs(mag[i] - m.mag[i]) < 1e-9 for i in range(3))
              and all(abs(acc[i] - m.accel[i]) < 1e-12 for i in range(3))
              and all(abs(r.gyro[i] - g[i] - m.gyro[i]) < 1e-12 for i in range(3))
              and m.flags == r.flags | ahrslab.imu_t.FLAG_CALIBRATED and m.seq == r.seq)
    if not ok:
        sys.exit(f"utime {m.utime}: IMU {m.mag} {m.gyro} {m.accel} flags {m.flags} vs IMU_RAW {r.mag} {r.gyro} {r.accel}")
if n != len(raw):
    sys.exit(f"{n} of {len(raw)} IMU_RAW samples came out on IMU")
print(n)
EOF
}
play() { # phase: plays its 200 samples and waits until apply has handled all of them
    lcm-logplayer -s 10 "raw$1.lcm" >/dev/null 2>&1 || h_fail "lcm-logplayer raw$1.lcm"
    local n=$((($1 + 1) * 200))
    wait_status " in $n out $n " 10
}
mark() { wc -l <"$(h_log status)"; }
wait_status() { # pattern seconds [only after line]
    local i
    for ((i = 0; i < $2 * 10; i++)); do
        tail -n +$((${3:-0} + 1)) "$(h_log status)" | grep -q "$1" && return 0
        sleep 0.1
    done
    h_fail "no STATUS matching '$1': $(grep mag_calibrator "$(h_log status)" | tail -3)"
}

h_start status stdbuf -oL "$H_BIN/bus_monitor" --print-status --quiet
h_start logger lcm-logger -q -f rec.lcm
h_start apply $H_VALGRIND "$MC" --config mc.json apply
"$H_BIN/bus_monitor" --wait-instance mag_calibrator --timeout 20 --quiet || h_fail "apply not running"

# no file: data pass through, and STATUS says it
wait_status " uncalibrated: no calibration file .*cal.json; passing IMU_RAW through" 5
play 0

# a file and SIGHUP: calibrated
cat >cal.json <<'EOF'
{"hard_iron_ut": [30, -45, 12], "soft_iron": [1.02, 0.03, -0.01, 0.03, 0.97, 0.02, -0.01, 0.02, 1.01],
 "gyro_bias_rad_s": [0.01, 0.02, 0.03],
 "accel_offset_m_s2": [0.25, -0.39, 0.59], "accel_correction": [0.994, -0.0012, 0.0016, -0.0012, 1.004, -0.0015, 0.0016, -0.0015, 0.991]}
EOF
kill -HUP "${H_PIDS[apply]}"
wait_status " calibrated (hard/soft iron, gyro bias, accel offset/scale) from .*cal.json" 5
play 1

# a broken file on SIGHUP: refused, the previous calibration stays, STATUS degraded
cp cal.json good.json
echo '{"hard_iron_ut": [1, 2, 3]}' >cal.json
kill -HUP "${H_PIDS[apply]}"
wait_status "degraded .* reload failed, previous calibration kept: .*cal.json: \$.soft_iron: missing" 5

# forged calibrations are not applied: from another source than the configured one, or one that fails
# the fit gates; the text they carry is logged as text, never as a line of its own
helper calmsg evil.lcm --hard-iron 50,60,70 --soft-iron 0.99,0,0,0,1.01,0,0,0,1.0 --source intruder \
    --detail $'forged\nSTATUS launch/x running' || h_fail "calmsg"
helper calmsg bad.lcm --hard-iron 50,60,70 --soft-iron 0.99,0,0,0,1.01,0,0,0,1.0 --fit-error 30 || h_fail "calmsg"
lcm-logplayer evil.lcm >/dev/null 2>&1
lcm-logplayer bad.lcm >/dev/null 2>&1
for ((i = 0; i < 50; i++)); do [ "$(grep -c "calibration ignored" "$(h_log apply)")" -ge 2 ] && break; sleep 0.1; done
grep -q 'MAG_CALIBRATION: calibration ignored: from "intruder", not from the configured calibration_source "mag_calibrator"' \
    "$(h_log apply)" || h_fail "a calibration from another source: $(tail -n 5 "$(h_log apply)")"
grep -q "MAG_CALIBRATION: calibration ignored: fit error 30.0* % > 5" "$(h_log apply)" ||
    h_fail "a calibration failing the gates: $(tail -n 5 "$(h_log apply)")"
grep -q "^STATUS" "$(h_log apply)" && h_fail "a forged detail wrote a line of its own"

# an accepted MAG_CALIBRATION of the configured source takes effect at once (the gyro and
# accelerometer parts from the file stay)
helper calmsg cal.lcm --hard-iron 5,6,7 --soft-iron 0.99,0,0,0,1.01,0,0,0,1.0 || h_fail "calmsg"
lcm-logplayer cal.lcm >/dev/null 2>&1
wait_status " calibrated (hard/soft iron, gyro bias, accel offset/scale) from MAG_CALIBRATION (mag_calibrator, from the test helper)" 5
python3 -c 'import json; c = json.load(open("good.json")); c.update(hard_iron_ut=[5, 6, 7], soft_iron=[0.99, 0, 0, 0, 1.01, 0, 0, 0, 1.0]); json.dump(c, open("msg.json", "w"))'
play 2

# silence on IMU_RAW: degraded; data again: running
wait_status "degraded .* no IMU_RAW for [0-9]* s; calibrated" 5
m=$(mark)
play 3
wait_status "running .* dropped 0 calibrated" 5 "$m"

# lcm-logger 1.3.1 drops what it has not written yet when it stops (docs/developing.md#lcm-131-pitfalls, 10)
sleep 0.5
h_stop apply 20 || h_fail "apply exit $? (99: valgrind found a leak or memory error)"
h_stop logger
n0=$(check_phase 0 none) || h_fail "pass-through: $n0"
n1=$(check_phase 1 good.json) || h_fail "calibrated: $n1"
n2=$(check_phase 2 msg.json) || h_fail "after MAG_CALIBRATION: $n2"
n3=$(check_phase 3 msg.json) || h_fail "after the silence: $n3"
echo "IMU checked sample by sample: $n0 passed through, $n1 + $n2 + $n3 calibrated"

# a broken file at start is a config error: exit 2 naming the key, before touching the bus
"$MC" --config mc.json apply >bad.out 2>&1
[ $? -eq 2 ] && grep -q "cal.json: \$.soft_iron: missing" bad.out || h_fail "broken file at start: $(cat bad.out)"
h_pass
