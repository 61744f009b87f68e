#!/usr/bin/env bash
# scripts/get_broad.sh: offline (this test's namespace has no network) it fails at the first download,
# names the URL and says how to convert files fetched by other means; --from converts BROAD's .mat
# files into the recording CSV format: a .mat made here from the trial-07 excerpt in tests/data/broad
# (BROAD's keys and shapes) comes back as the same values, text for text, with t = i / sampling_rate,
# and csv2lcm imports it.
. "$(dirname "$0")/../lib/harness.sh"
PY=$H_BUILD/pyenv/bin/python
[ -x "$PY" ] || h_fail "no $PY: run make pyenv (make deps does)"
G=$H_ROOT/scripts/get_broad.sh
export AHRSLAB_BUILD=$H_BUILD

h_expect 1 "cannot download https://github.com/dlaidig/broad/raw/HEAD/data_mat/02_undisturbed_slow_rotation_B.mat" \
    "$G" "$H_TMP/dl"
grep -q "scripts/get_broad.sh --from DIR_WITH_THE_MAT_FILES OUT_DIR" "$H_TMP/out" || h_fail "no offline advice: $(cat "$H_TMP/out")"
h_assert ! -e "$H_TMP/dl/mat/02_undisturbed_slow_rotation_B.mat.part" "a partial download was left behind"
h_expect 1 "$H_TMP/out: File exists" "$G" "$H_TMP/out"

csv=$H_ROOT/tests/data/broad/07_undisturbed_fast_rotation_B_22-40s.csv
mkdir -p "$H_TMP/mat"
"$PY" - "$csv" "$H_TMP/mat/07_test.mat" <<'PY' || h_fail "making the .mat"
import sys, numpy as np, scipy.io
a = np.genfromtxt(sys.argv[1], delimiter=",", skip_header=1)
scipy.io.savemat(sys.argv[2], {"imu_gyr": a[:, 1:4], "imu_acc": a[:, 4:7], "imu_mag": a[:, 7:10],
                               "opt_quat": a[:, 10:14], "movement": a[:, 14:15], "sampling_rate": 2000 / 7})
PY
"$G" --from "$H_TMP/mat" "$H_TMP/conv" 07_test >"$H_TMP/conv.out" 2>&1 || h_fail "--from: $(cat "$H_TMP/conv.out")"
grep -q "07_test.csv: 5143 rows at 285.714 Hz" "$H_TMP/conv.out" || h_fail "conversion: $(cat "$H_TMP/conv.out")"
head -n 1 "$csv" | cmp -s - <(head -n 1 "$H_TMP/conv/07_test.csv") || h_fail "header: $(head -n 1 "$H_TMP/conv/07_test.csv")"
awk -F, 'NR == FNR { if (FNR > 1) row[FNR] = substr($0, index($0, ",")); next }
    FNR > 1 { if (substr($0, index($0, ",")) != row[FNR]) { print "line " FNR ": " $0; bad++ }
              if ($1 != sprintf("%.6f", (FNR - 2) * 0.0035)) { print "line " FNR ": t " $1; bad++ } }
    END { exit bad > 0 }' "$csv" "$H_TMP/conv/07_test.csv" >"$H_TMP/diff" || h_fail "values differ: $(head "$H_TMP/diff")"
"$H_BIN/csv2lcm" --input "$H_TMP/conv/07_test.csv" --output "$H_TMP/07.lcm" --ref-frame enu >/dev/null 2>&1 ||
    h_fail "csv2lcm of the converted trial"

h_expect 1 "$H_TMP/mat/nope.mat: no such file" "$G" --from "$H_TMP/mat" "$H_TMP/conv" nope
"$PY" -c "import scipy.io; scipy.io.savemat('$H_TMP/mat/bad.mat', {'x': 1})"
h_expect 1 "$H_TMP/mat/bad.mat: no 'imu_gyr' (not a BROAD trial file?)" "$G" --from "$H_TMP/mat" "$H_TMP/conv" bad
h_pass
