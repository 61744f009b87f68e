#!/usr/bin/env bash
# The simulated sensor's calibration that the sim profile applies (config/sim_mag_cal.json) is what
# scripts/sim_calibration.sh makes from config/platform_sim.json now: a change to the simulated
# sensor without a new calibration fails here, with the command that fixes it.
. "$(dirname "$0")/../lib/harness.sh"
AHRSLAB_BUILD=$H_BUILD bash "$H_ROOT/scripts/sim_calibration.sh" --output "$H_TMP/cal.json" >"$H_TMP/out" 2>&1 ||
    h_fail "sim_calibration.sh: $(cat "$H_TMP/out")"
python3 - "$H_ROOT/config/sim_mag_cal.json" "$H_TMP/cal.json" <<'PY' ||
import json, sys
old, new = (json.load(open(f)) for f in sys.argv[1:])
for k, tol in (("hard_iron_ut", 0.01), ("soft_iron", 1e-5), ("gyro_bias_rad_s", 1e-6), ("accel_offset_m_s2", 1e-5),
               ("accel_correction", 1e-6), ("gyro_scale", 1e-6), ("mag_alignment", 1e-6)):
    d = max(abs(a - b) for a, b in zip(old[k], new[k]))
    assert d <= tol, "%s differs by %g: %s now, %s committed" % (k, d, new[k], old[k])
PY
    h_fail "config/sim_mag_cal.json is not the calibration of the simulated sensor any more: run scripts/sim_calibration.sh"
h_pass
