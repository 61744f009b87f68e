#!/usr/bin/env bash
# The magnetometer's alignment to the accelerometer, fitted by mag_calibrator accel from its still
# periods, on platform_sim logs of the shipped sensor (magnetometer misalignment_deg 0.5, -0.3, 1.0):
#  1. accel with the sim profile's magnetometer part: the alignment is written (about 1.1 deg, the
#     inverse of the simulated rotation within 0.1 deg per axis) next to the accelerometer part;
#  2. applied, the field in the earth frame (the REFERENCE attitude times the calibrated field, averaged
#     over each pose's rest) holds its direction within 0.15 deg RMS over the 24 poses, against about
#     1 deg without the alignment;
#  3. the estimators' error on the default 20 s run drops with it;
#  4. without a magnetometer part accel still calibrates the accelerometer and says why it aligns
#     nothing; a new fit drops an old alignment (it aligned the old correction);
#  5. a sensor without a misalignment: "aligned already", and an old alignment in the file is dropped.
. "$(dirname "$0")/../lib/harness.sh"
. "$(dirname "$0")/mc_lib.sh"
MC=$H_BIN/mag_calibrator
cd "$H_TMP" || exit 1

python3 - "$H_ROOT/config/platform_sim.json" "$H_ROOT/config/site.json" <<'EOF' || h_fail "making the simulator configs"
import json, sys
base = json.load(open(sys.argv[1]))
poses = {"initial_rpy_deg": base["motion"]["initial_rpy_deg"], "repeat": True, "segments": [
    {"kind": "rest", "duration_s": 2.5},
    {"kind": "turn", "axis": "roll", "amplitude_deg": 120, "duration_s": 1.5},
    {"kind": "turn", "axis": "pitch", "amplitude_deg": 45, "duration_s": 1.5, "with_previous": True}]}
tumble = {"initial_rpy_deg": [0, 0, 0], "segments": [
    {"kind": "turn", "axis": "roll", "amplitude_deg": 3600, "duration_s": 40},
    {"kind": "sine", "axis": "pitch", "amplitude_deg": 85, "frequency_hz": 0.137, "duration_s": 40, "ramp_s": 1,
     "with_previous": True},
    {"kind": "turn", "axis": "yaw", "amplitude_deg": 1800, "duration_s": 37, "with_previous": True}]}
for name, motion in (("poses", poses), ("tumble", tumble), ("run", base["motion"])):
    json.dump(dict(base, motion=motion, site=sys.argv[2]), open(name + ".json", "w"))
    aligned = dict(base, motion=motion, site=sys.argv[2])
    aligned["mag"] = dict(base["mag"], misalignment_deg=[0, 0, 0])
    json.dump(aligned, open(name + "_aligned.json", "w"))
EOF
for spec in poses:96 tumble:40 run:20 poses_aligned:96 tumble_aligned:40; do
    "$H_BIN/platform_sim" --config "${spec%%:*}.json" --log "${spec%%:*}.lcm" --duration "${spec#*:}" >/dev/null 2>&1 ||
        h_fail "platform_sim ${spec%%:*}"
done
# the sim profile's calibration without an alignment
python3 - "$H_ROOT/config/sim_mag_cal.json" <<'EOF' || h_fail "cal.json"
import json, sys
c = json.load(open(sys.argv[1]))
for k in ("mag_alignment", "mag_alignment_deg"):
    c.pop(k, None)
json.dump(c, open("cal.json", "w"))
EOF
cp cal.json unaligned.json
echo '{"calibration_file": "cal.json", "site_file": ""}' >mc.json

# 1.
"$MC" --config mc.json --log poses.lcm accel >accel.out 2>&1 || h_fail "accel exit $?: $(tail -5 accel.out)"
grep "magnetometer alignment" accel.out
grep -q "^accepted: written to cal.json" accel.out || h_fail "not accepted: $(tail -3 accel.out)"
python3 - <<'EOF' || h_fail "the alignment in cal.json: $(grep mag_alignment cal.json)"
import json, math
c, old = json.load(open("cal.json")), json.load(open("unaligned.json"))
r = c["mag_alignment"]
# the rotation vector of R (small angles: the antisymmetric part)
rv = [math.degrees(x) for x in ((r[7] - r[5]) / 2, (r[2] - r[6]) / 2, (r[3] - r[1]) / 2)]
print("alignment %.3f deg, rotation %s deg" % (c["mag_alignment_deg"], " ".join("%+.3f" % x for x in rv)))
assert all(abs(a + b) < 0.1 for a, b in zip(rv, (0.5, -0.3, 1.0))), rv
assert abs(c["mag_alignment_deg"] - 1.16) < 0.1, c["mag_alignment_deg"]
for k in ("hard_iron_ut", "soft_iron", "gyro_bias_rad_s", "gyro_scale"):
    assert c[k] == old[k], "the %s part was not kept" % k
EOF

# 2. the field in the earth frame, with and without the alignment
spread() { # spread CAL: RMS angle of the earth-frame field from its mean direction over the poses, deg
    echo "{\"calibration_file\": \"$1\", \"site_file\": \"\"}" >apply.json
    "$MC" --config apply.json --log poses.lcm --log-out applied.lcm apply >/dev/null 2>&1 || h_fail "apply $1"
    python3 - "$H_ROOT/tests/lib" "$H_BUILD/gen/python" <<'EOF'
import math, sys
sys.path.insert(0, sys.argv[1])
import imu_log
ahrslab = imu_log.bindings(sys.argv[2])
ref, mags, ned = {}, [], []
def rot(q, v):  # q v q*
    w, x, y, z = q
    t = [2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])]
    return [v[0] + w * t[0] + y * t[2] - z * t[1], v[1] + w * t[1] + z * t[0] - x * t[2], v[2] + w * t[2] + x * t[1] - y * t[0]]
for _, ch, d in imu_log.read_log("applied.lcm"):
    if ch == "REFERENCE":
        a = ahrslab.attitude_t.decode(d)
        ref[a.utime] = a.q
    elif ch == "IMU":
        m = ahrslab.imu_t.decode(d)
        if m.mag_valid:
            mags.append((m.utime, m.mag))
# the mean of each pose's rest (the middle of its 2.5 s), so that the field's noise averages out
poses = {}
for t, mag in mags:  # REFERENCE follows the IMU_RAW of its utime in the log
    s = (t - 1767225600000000) * 1e-6
    if 0.5 < s % 4 < 2.3:
        f = rot(ref[t], mag)
        p = poses.setdefault(int(s // 4), [0, 0, 0])
        for i in range(3):
            p[i] += f[i]
for p in poses.values():
    n = math.sqrt(sum(x * x for x in p))
    ned.append([x / n for x in p])
mean = [sum(v[i] for v in ned) / len(ned) for i in range(3)]
n = math.sqrt(sum(x * x for x in mean))
mean = [x / n for x in mean]
a = [math.acos(min(1, sum(v[i] * mean[i] for i in range(3)))) for v in ned]
print("%.4f" % math.degrees(math.sqrt(sum(x * x for x in a) / len(a))))
EOF
}
before=$(spread unaligned.json) && after=$(spread cal.json) || h_fail "spread"
echo "earth-frame field direction, RMS spread over the poses: $before deg without the alignment, $after deg with it"
h_assert_num "$before" ">" 0.4 "spread without the alignment"
h_assert_num "$after" "<" 0.15 "spread with the alignment"

# 3. the estimators
mc_gain run.lcm unaligned.json cal.json 0.1

# 4. no magnetometer part; a new fit drops the alignment
python3 -c "
import json
c = json.load(open('unaligned.json'))
for k in [k for k in c if k in ('hard_iron_ut', 'soft_iron', 'field_ut', 'expected_field_ut', 'fit_error_pct', 'coverage_pct', 'n_samples', 'mag_time')]:
    del c[k]
json.dump(c, open('nomag.json', 'w'))"
echo '{"calibration_file": "nomag.json", "site_file": ""}' >nomag_mc.json
"$MC" --config nomag_mc.json --log poses.lcm accel >nomag.out 2>&1 || h_fail "accel without a magnetometer part: $(tail -3 nomag.out)"
grep -q "magnetometer alignment: not made: no magnetometer calibration in nomag.json (run mag_calibrator fit first)" nomag.out ||
    h_fail "$(grep alignment nomag.out)"
grep -q '"mag_alignment"' nomag.json && h_fail "an alignment without a magnetometer part"
grep -q accel_offset_m_s2 nomag.json || h_fail "the accelerometer part was not written"
"$MC" --config mc.json --log tumble.lcm fit >fit.out 2>&1 || h_fail "fit: $(tail -3 fit.out)"
grep -q "the magnetometer alignment of the previous calibration is dropped: run mag_calibrator accel again" fit.out ||
    h_fail "fit: $(tail -3 fit.out)"
grep -q '"mag_alignment"' cal.json && h_fail "the new fit kept the old alignment"

# 5.
echo '{"calibration_file": "al.json", "site_file": ""}' >al_mc.json
"$MC" --config al_mc.json --log tumble_aligned.lcm fit >al_fit.out 2>&1 || h_fail "fit: $(tail -3 al_fit.out)"
python3 - <<'EOF' || h_fail "al.json"
import json
c, old = json.load(open("al.json")), json.load(open("cal.json.bak"))
c["mag_alignment"], c["mag_alignment_deg"] = old["mag_alignment"], old["mag_alignment_deg"]
json.dump(c, open("al.json", "w"))
EOF
"$MC" --config al_mc.json --log poses_aligned.lcm accel >al.out 2>&1 || h_fail "accel: $(tail -3 al.out)"
grep "magnetometer alignment" al.out
grep -q "magnetometer alignment: not written: aligned already: the rotation" al.out || h_fail "$(grep alignment al.out)"
grep -q "magnetometer alignment: the previous one (1.10[0-9] deg) is dropped" al.out || h_fail "$(grep alignment al.out)"
grep -q '"mag_alignment"' al.json && h_fail "the old alignment was kept"
grep -q "warning" al.out && h_fail "a warning for a sensor that needs no alignment: $(grep warning al.out)"
h_pass
