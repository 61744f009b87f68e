#!/usr/bin/env bash
# sim_calibration.sh [--output FILE]
#
# Makes the calibration of the *simulated* sensor, config/sim_mag_cal.json, which the sim profile's
# mag_calibrator applies (config/mag_calibrator_sim.json), the way a lab user calibrates the real one:
# platform_sim (config/platform_sim.json, its sensor errors unchanged) is tumbled through every
# orientation for `mag_calibrator fit`, held still for `mag_calibrator gyro-bias`, and held still in
# 24 poses (20 distinct orientations: faces, edges, corners) for `mag_calibrator accel`, and turned
# twice about z, x and y with rests in between for `mag_calibrator gyro-scale`, all on logs
# written as fast as possible (deterministic: the same config gives the same calibration; only the
# times in the file differ). Run it again after changing the simulated sensor in
# config/platform_sim.json.
# Exit status: 0 written, 1 a step failed (its output is shown), 2 bad usage.
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${AHRSLAB_BUILD:-build}
case "$BUILD" in /*) ;; *) BUILD=$ROOT/$BUILD ;; esac
out=$ROOT/config/sim_mag_cal.json
case "${1:-}" in
--output) [ $# -eq 2 ] || { echo "usage: sim_calibration.sh [--output FILE]" >&2; exit 2; }; out=$2 ;;
"") ;;
-h | --help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
*) echo "usage: sim_calibration.sh [--output FILE]" >&2; exit 2 ;;
esac
for p in platform_sim mag_calibrator; do
    [ -x "$BUILD/bin/$p" ] || { echo "sim_calibration.sh: $BUILD/bin/$p is missing: run make first" >&2; exit 1; }
done
tmp=$(mktemp -d "${TMPDIR:-/tmp}/sim_calibration.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
step() { # name cmd...: runs cmd, shows its output if it fails
    "${@:2}" >"$tmp/$1.out" 2>&1 || { echo "sim_calibration.sh: $1 failed:" >&2; cat "$tmp/$1.out" >&2; exit 1; }
}

# the shipped simulator with three motions: a tumble (roll turning, pitch swinging, yaw turning), rest,
# and poses: 2.5 s still, then roll +120 deg and pitch +45 deg together in 1.5 s, again and again (24
# poses in 96 s; pitch through 90 deg makes four of them repeats)
python3 - "$ROOT/config/platform_sim.json" "$tmp" <<'PY' || exit 1
import json, os, sys
base, tmp = json.load(open(sys.argv[1])), sys.argv[2]
site = os.path.join(os.path.dirname(sys.argv[1]), base["site"]) if base.get("site") else ""
open(tmp + "/site_path", "w").write(site)
tumble = {"initial_rpy_deg": [0, 0, 0], "segments": [
    {"kind": "turn", "axis": "roll", "amplitude_deg": 3600, "duration_s": 40},
    {"kind": "sine", "axis": "pitch", "amplitude_deg": 85, "frequency_hz": 0.137, "duration_s": 40, "ramp_s": 1,
     "with_previous": True},
    {"kind": "turn", "axis": "yaw", "amplitude_deg": 1800, "duration_s": 37, "with_previous": True}]}
rest = {"initial_rpy_deg": base["motion"]["initial_rpy_deg"], "segments": [{"kind": "rest", "duration_s": 12}]}
turns = {"initial_rpy_deg": base["motion"]["initial_rpy_deg"], "segments": [
    {"kind": "rest", "duration_s": 3},
    {"kind": "turn", "axis": "yaw", "amplitude_deg": 720, "duration_s": 8}, {"kind": "rest", "duration_s": 3},
    {"kind": "turn", "axis": "roll", "amplitude_deg": 720, "duration_s": 8}, {"kind": "rest", "duration_s": 3},
    {"kind": "turn", "axis": "pitch", "amplitude_deg": 720, "duration_s": 8}, {"kind": "rest", "duration_s": 3}]}
poses = {"initial_rpy_deg": base["motion"]["initial_rpy_deg"], "repeat": True, "segments": [
    {"kind": "rest", "duration_s": 2.5},
    {"kind": "turn", "axis": "roll", "amplitude_deg": 120, "duration_s": 1.5},
    {"kind": "turn", "axis": "pitch", "amplitude_deg": 45, "duration_s": 1.5, "with_previous": True}]}
for name, motion in (("tumble", tumble), ("rest", rest), ("poses", poses), ("turns", turns)):
    c = dict(base, motion=motion, site=site)  # paths in a config are relative to it
    json.dump(c, open("%s/%s.json" % (tmp, name), "w"))
PY
# the simulator's site: the fit's field check compares against its WMM field
echo "{\"calibration_file\": \"$out\", \"site_file\": \"$(cat "$tmp/site_path")\"}" >"$tmp/mc.json"
step tumble "$BUILD/bin/platform_sim" --config "$tmp/tumble.json" --log "$tmp/tumble.lcm" --duration 40
step rest "$BUILD/bin/platform_sim" --config "$tmp/rest.json" --log "$tmp/rest.lcm" --duration 12
step poses "$BUILD/bin/platform_sim" --config "$tmp/poses.json" --log "$tmp/poses.lcm" --duration 96
step turns "$BUILD/bin/platform_sim" --config "$tmp/turns.json" --log "$tmp/turns.lcm" --duration 36
rm -f "$out"
step fit "$BUILD/bin/mag_calibrator" --config "$tmp/mc.json" --log "$tmp/tumble.lcm" fit
step gyro-bias "$BUILD/bin/mag_calibrator" --config "$tmp/mc.json" --log "$tmp/rest.lcm" gyro-bias
step accel "$BUILD/bin/mag_calibrator" --config "$tmp/mc.json" --log "$tmp/poses.lcm" accel
step gyro-scale "$BUILD/bin/mag_calibrator" --config "$tmp/mc.json" --log "$tmp/turns.lcm" gyro-scale
rm -f "$out.bak"
grep -E "hard iron|soft iron|gyro bias|gyro scale|accelerometer calibration|magnetometer alignment|offset|scale error|residual|misfit|accepted" \
    "$tmp/fit.out" "$tmp/gyro-bias.out" "$tmp/accel.out" "$tmp/gyro-scale.out" | sed 's/^[^:]*://'
echo "sim_calibration.sh: wrote $out"
