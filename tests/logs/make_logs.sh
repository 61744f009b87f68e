#!/usr/bin/env bash
# Makes the small logs the replay tests ship (tests/replay/), from the simulator:
#   sim_short.lcm        platform_sim --log with sim_short.json: IMU_RAW 200 Hz, ENCODER and REFERENCE 50 Hz, 8 s
#   rig_recording.csv    a recording CSV (the format csv2lcm imports, docs/messages.md#recording-csv) of the
#                        simulator in rig_recording.json standing in for another rig: 100 Hz, 10 s,
#                        reference quaternion (NED) on every row, movement 0 during the rests
# Deterministic (fixed seeds): run again after a change to the simulator's model, then check the
# replay tests' bounds. AHRSLAB_BUILD selects the build directory (default build).
set -eu
cd "$(dirname "$0")"
B=../../${AHRSLAB_BUILD:-build}/bin
case "${AHRSLAB_BUILD:-}" in /*) B=$AHRSLAB_BUILD/bin ;; esac
tmp=$(mktemp -d "${TMPDIR:-/tmp}/make_logs.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

"$B/platform_sim" --config sim_short.json --log sim_short.lcm --duration 8
"$B/platform_sim" --config rig_recording.json --log "$tmp/rig.lcm" --duration 10
"$B/logdump" --channel IMU_RAW "$tmp/rig.lcm" >"$tmp/imu.csv"
"$B/logdump" --channel REFERENCE "$tmp/rig.lcm" >"$tmp/ref.csv"
python3 - "$tmp/imu.csv" "$tmp/ref.csv" rig_recording.csv <<'PY'
import csv, sys
imu = list(csv.DictReader(open(sys.argv[1])))
ref = {r["utime"]: r for r in csv.DictReader(open(sys.argv[2]))}
t0 = int(imu[0]["utime"])
with open(sys.argv[3], "w") as out:
    out.write("t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,movement\n")
    for m in imu:
        r = ref[m["utime"]]
        t = int(m["utime"])
        mag = [m[k] for k in ("mx", "my", "mz")] if m["mag_valid"] == "1" else ["nan"] * 3
        moving = 1.5 <= (t - t0) * 1e-6 < 8.5  # the rests of rig_recording.json are not scored
        vals = ["%.6f" % (t * 1e-6)] + ["%.9g" % float(m[k]) for k in ("gx", "gy", "gz", "ax", "ay", "az")]
        vals += ["nan" if v == "nan" else "%.4f" % float(v) for v in mag]
        vals += ["%.9f" % float(r[k]) for k in ("qw", "qx", "qy", "qz")] + ["1" if moving else "0"]
        out.write(",".join(vals) + "\n")
PY
ls -l sim_short.lcm rig_recording.csv
