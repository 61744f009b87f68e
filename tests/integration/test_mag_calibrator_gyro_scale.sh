#!/usr/bin/env bash
# mag_calibrator gyro-scale on platform_sim logs (the shipped sensor: scale errors 0.5, -0.8, 1.0 %,
# with its cross-axis errors, noise and bias drift), calibrated with the sim profile's file:
#  1. two whole turns about z, x and y with rests between: each axis's scale error within 0.05 % of the
#     simulator's, added to the file with the other parts kept (the old file is the .bak);
#  2. with it applied the estimators' error on the default 20 s motion (which ends with a 360 deg turn)
#     drops: total RMSE of complementary and kalman at least 0.3 deg lower, every estimator lower;
#  3. turns about z only: refused with the axes that lack rotation, nothing written;
#  4. a gate out of range in the config exits 2 naming the key.
. "$(dirname "$0")/../lib/harness.sh"
. "$(dirname "$0")/mc_lib.sh"
MC=$H_BIN/mag_calibrator
cd "$H_TMP" || exit 1

python3 - "$H_ROOT/config/platform_sim.json" "$H_ROOT/config/site.json" <<'EOF' || h_fail "making the simulator configs"
import json, sys
base = json.load(open(sys.argv[1]))
rest = {"kind": "rest", "duration_s": 3}
def turns(*axes):
    segs = [rest]
    for a in axes:
        segs += [{"kind": "turn", "axis": a, "amplitude_deg": 720, "duration_s": 8}, rest]
    return {"initial_rpy_deg": base["motion"]["initial_rpy_deg"], "segments": segs}
for name, motion in (("turns", turns("yaw", "roll", "pitch")), ("yaw_only", turns("yaw", "yaw")),
                     ("run", base["motion"])):
    json.dump(dict(base, motion=motion, site=sys.argv[2]), open(name + ".json", "w"))
EOF
for spec in turns:36 yaw_only:25 run:20; do
    "$H_BIN/platform_sim" --config "${spec%%:*}.json" --log "${spec%%:*}.lcm" --duration "${spec#*:}" >/dev/null 2>&1 ||
        h_fail "platform_sim ${spec%%:*}"
done
# the sim profile's calibration without its gyro scale: what a user has before this step
python3 - "$H_ROOT/config/sim_mag_cal.json" <<'EOF' || h_fail "cal.json"
import json, sys
c = json.load(open(sys.argv[1]))
for k in [k for k in c if k.startswith("gyro_scale")]:
    del c[k]
json.dump(c, open("cal.json", "w"))
EOF
cp cal.json before.json
echo "{\"calibration_file\": \"cal.json\", \"site_file\": \"$H_ROOT/config/site.json\"}" >mc.json

# 1. the fit
"$MC" --config mc.json --log turns.lcm gyro-scale >fit.out 2>&1 || h_fail "gyro-scale exit $?: $(tail -5 fit.out)"
cat fit.out | tail -7
grep -q "^accepted: written to cal.json" fit.out || h_fail "not accepted: $(tail -3 fit.out)"
grep -q "gyro scale from 3 turns between 4 rests (gravity and field directions)" fit.out || h_fail "$(grep 'gyro scale' fit.out)"
cmp -s cal.json.bak before.json || h_fail "the previous file is not cal.json.bak"
python3 - <<'EOF' || h_fail "calibration file: $(cat cal.json)"
import json
c, old = json.load(open("cal.json")), json.load(open("before.json"))
truth = [0.5, -0.8, 1.0]
err = [100 * (1 / s - 1) for s in c["gyro_scale"]]
print("gyro scale error %s %% (simulator: %s)" % (" ".join("%+.3f" % e for e in err), truth))
assert all(abs(e - t) < 0.05 for e, t in zip(err, truth)), err
assert all(abs(t - 2) < 0.05 for t in c["gyro_scale_turns"]), c["gyro_scale_turns"]
assert c["gyro_scale_residual_deg"] < 0.2, c["gyro_scale_residual_deg"]
for k in ("hard_iron_ut", "soft_iron", "gyro_bias_rad_s", "accel_offset_m_s2", "accel_correction"):
    assert c[k] == old[k], "the %s part was not kept" % k
EOF

# 2. the estimators with and without it
mc_gain run.lcm before.json cal.json 0.3 0

# 3. refused, nothing written
sums() { sha256sum cal.json cal.json.bak; }
before=$(sums)
"$MC" --config mc.json --log yaw_only.lcm gyro-scale >yaw.out 2>&1
rc=$?
[ $rc -eq 1 ] || h_fail "yaw only: exit $rc, expected 1: $(tail -3 yaw.out)"
grep -q "gyro scale refused: too little rotation about x 0.0[0-9], y 0.0[0-9] turns (needs 1 about each axis)" yaw.out ||
    h_fail "yaw only: $(grep refused yaw.out)"
[ "$(sums)" = "$before" ] || h_fail "a refused calibration changed the files"

# 4. a bad gate
echo '{"calibration_file": "cal.json", "gyro_scale": {"gates": {"min_turns": 0}}}' >bad.json
"$MC" --config bad.json --log turns.lcm gyro-scale >bad.out 2>&1
rc=$?
[ $rc -eq 2 ] || h_fail "bad config: exit $rc, expected 2"
grep -q 'bad.json: $.gyro_scale.gates.min_turns' bad.out || h_fail "bad config: $(cat bad.out)"
h_pass
