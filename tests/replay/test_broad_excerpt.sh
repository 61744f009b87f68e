#!/usr/bin/env bash
# A quick accuracy check on real data: the BROAD excerpt of trial 07 (tests/data/broad: 4.5 s at rest,
# then 13.5 s of fast rotation with optical ground truth), imported with csv2lcm and run through
# evaluate as `make bench` runs the full trials (IMU_RAW against REFERENCE, BROAD's error definition,
# movement rows only, no declination). Every movement row is scored, and the three main estimators stay
# within bounds about 30 % above what they give today (total 1.92-1.94 deg, heading 1.22-1.25,
# inclination 1.46-1.50): a broken estimator, importer or scorer is off by far more.
. "$(dirname "$0")/../lib/harness.sh"
B=$H_BIN
C=$H_ROOT/config/estimators
csv=$H_ROOT/tests/data/broad/07_undisturbed_fast_rotation_B_22-40s.csv
"$B/csv2lcm" --input "$csv" --output "$H_TMP/broad07.lcm" --ref-frame enu >/dev/null 2>&1 || h_fail "csv2lcm exit $?"
"$B/evaluate" --log "$H_TMP/broad07.lcm" --config "$C/complementary.json" --config "$C/kalman.json" \
    --config "$C/ekf.json" --input-channel IMU_RAW --no-site --summary "$H_TMP/summary.json" --quiet ||
    h_fail "evaluate exit $?"
movement=$(awk -F, 'NR > 1 && $15 == 1' "$csv" | wc -l)
python3 - "$H_TMP/summary.json" "$movement" <<'PY' || h_fail "accuracy on the BROAD excerpt: $(cat "$H_TMP/summary.json")"
import json, sys
algs = json.load(open(sys.argv[1]))["algorithms"]
movement = int(sys.argv[2])
assert sorted(algs) == ["complementary", "ekf", "kalman"], sorted(algs)
for name, a in algs.items():
    assert a["scored"] == movement and a["skipped"] == 0, (name, a["scored"], movement, a["skipped"])
    e = {k: a[k]["rmse_deg"] for k in ("total", "heading", "inclination")}
    print("%-14s scored %d, RMSE total %.3f heading %.3f inclination %.3f deg" % (name, a["scored"], e["total"],
                                                                             e["heading"], e["inclination"]))
    assert e["total"] < 2.5 and e["heading"] < 1.6 and e["inclination"] < 1.95, (name, e)
PY
h_pass
