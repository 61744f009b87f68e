#!/usr/bin/env bash
# csv2lcm imports the BROAD excerpts of tests/data/broad (a leading block of NaN references, dropouts
# during movement, movement 0/1 edges, numbers in exponent notation): one IMU_RAW and one REFERENCE per
# row, utime = t, the reference of every 97th row equal to the NED quaternion computed here from the
# CSV's ENU one, NaN rows NaN, movement-0 rows NOT_SCORED; malformed CSVs fail with their line and column
# and leave the output.
. "$(dirname "$0")/../lib/harness.sh"
C=$H_BIN/csv2lcm
D=$H_BIN/logdump
BROAD=$H_ROOT/tests/data/broad
ls "$BROAD"/*.csv >/dev/null || h_fail "no BROAD excerpts in $BROAD"
nan_total=0

for csv in "$BROAD"/*.csv; do
    name=$(basename "$csv" .csv)
    log=$H_TMP/$name.lcm
    "$C" --input "$csv" --output "$log" --ref-frame enu 2>"$H_TMP/err" || h_fail "$name: $(cat "$H_TMP/err")"
    rows=$(($(wc -l <"$csv") - 1))
    "$D" "$log" >"$H_TMP/table"
    grep -Eq "^IMU_RAW +imu_t +$rows +285.71[0-9] +0$" "$H_TMP/table" || h_fail "$name: IMU_RAW != $rows rows: $(cat "$H_TMP/table")"
    grep -Eq "^REFERENCE +attitude_t +$rows +285.71[0-9] +0$" "$H_TMP/table" || h_fail "$name: REFERENCE != $rows rows"

    "$D" --channel REFERENCE "$log" >"$H_TMP/ref.csv"
    "$D" --channel IMU_RAW "$log" >"$H_TMP/imu.csv"
    # every row, against the CSV: utime = t in us, IMU values, NaN and NOT_SCORED rows; and for every
    # 97th row with a reference: q_ned = q(ENU->NED) * q_enu with q(ENU->NED) = (0, 1, 1, 0) / sqrt 2,
    # sign w >= 0, which must also map body vectors like the ENU->NED axis swap (x, y, z) -> (y, x, -z)
    awk -F, '
    function rot(w, x, y, z, v1, v2, v3, o,   t1, t2, t3) { # o = q v q*, via v + 2w (u x v) + 2 u x (u x v)
        t1 = 2 * (y * v3 - z * v2); t2 = 2 * (z * v1 - x * v3); t3 = 2 * (x * v2 - y * v1)
        o[1] = v1 + w * t1 + y * t3 - z * t2; o[2] = v2 + w * t2 + z * t1 - x * t3; o[3] = v3 + w * t3 + x * t2 - y * t1 }
    function near(a, b) { return (a - b < 1e-12 && b - a < 1e-12) }
    FNR == 1 { next }
    FILENAME ~ /ref.csv$/ { n = FNR - 1; ut[n] = $2; fl[n] = $18; for (i = 5; i <= 8; i++) q[n, i - 4] = $i; next }
    FILENAME ~ /imu.csv$/ { g[FNR - 1] = $4 " " $8; next }
    {   r = FNR - 1
        if (ut[r] != sprintf("%.0f", $1 * 1e6)) { print "row " r ": utime " ut[r] " for t " $1; bad++ }
        split(g[r], gv, " "); if (gv[1] != $2 + 0 || gv[2] != $6 + 0) { print "row " r ": IMU values"; bad++ }
        if (($15 == 0) != (fl[r] == 64)) { print "row " r ": movement " $15 " flags " fl[r]; bad++ }
        if ($11 == "nan") { if (q[r, 1] != "nan" && q[r, 1] != "-nan") { print "row " r ": NaN reference not NaN"; bad++ }; nan++; next }
        if (r % 97) next
        nq = sqrt($11 * $11 + $12 * $12 + $13 * $13 + $14 * $14); $11 /= nq; $12 /= nq; $13 /= nq; $14 /= nq
        s = sqrt(0.5); w = -s * ($12 + $13); x = s * ($11 + $14); y = s * ($11 - $14); z = s * ($13 - $12)
        if (w < 0) { w = -w; x = -x; y = -y; z = -z }
        if (!near(q[r, 1], w) || !near(q[r, 2], x) || !near(q[r, 3], y) || !near(q[r, 4], z)) {
            print "row " r ": REFERENCE " q[r, 1] " " q[r, 2] " " q[r, 3] " " q[r, 4] ", expected " w " " x " " y " " z; bad++ }
        rot($11, $12, $13, $14, 0.3, -0.5, 0.8, e); rot(q[r, 1], q[r, 2], q[r, 3], q[r, 4], 0.3, -0.5, 0.8, m)
        if (!near(m[1], e[2]) || !near(m[2], e[1]) || !near(m[3], -e[3])) { print "row " r ": not the ENU->NED axis swap"; bad++ }
        checked++ }
    END { print "checked " checked + 0 " quaternions, " nan + 0 " NaN rows"; exit (bad > 0 || checked < (r - nan) / 97 - 1) }' \
        "$H_TMP/ref.csv" "$H_TMP/imu.csv" "$csv" >"$H_TMP/check.out" ||
        h_fail "$name: $(head -n 20 "$H_TMP/check.out")"
    nan=$(grep -c ',nan,nan,nan,nan,' "$csv")
    grep -q " $nan NaN rows$" "$H_TMP/check.out" || h_fail "$name: $nan NaN rows in the CSV: $(tail -n 1 "$H_TMP/check.out")"
    nan_total=$((nan_total + nan))
    echo "$name: $rows rows, $(tail -n 1 "$H_TMP/check.out")"
done
h_assert $nan_total -gt 400 "the excerpts lost their NaN rows"

# --ref-frame ned takes the quaternion as it is; a CSV without reference needs no frame
printf 't,gx,gy,gz,ax,ay,az,qw,qx,qy,qz\n0.5,0,0,0,0,0,-9.8,0.5,0.5,0.5,0.5\n' >"$H_TMP/ned.csv"
"$C" --input "$H_TMP/ned.csv" --output "$H_TMP/ned.lcm" --ref-frame ned 2>/dev/null || h_fail "ned import"
"$D" --channel REFERENCE "$H_TMP/ned.lcm" | awk -F, 'NR == 2 && $2 == 500000 && $5 == 0.5 && $6 == 0.5 && $7 == 0.5 && $8 == 0.5 { ok = 1 } END { exit !ok }' ||
    h_fail "--ref-frame ned changed the quaternion: $("$D" --channel REFERENCE "$H_TMP/ned.lcm")"
printf 't,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,-9.8\n0.01,0,0,0,0,0,-9.8\n' >"$H_TMP/imu_only.csv"
"$C" --input "$H_TMP/imu_only.csv" --output "$H_TMP/imu_only.lcm" 2>/dev/null || h_fail "import without reference"
"$D" "$H_TMP/imu_only.lcm" | grep -Eq '^IMU_RAW +imu_t +2 ' || h_fail "IMU-only import: $("$D" "$H_TMP/imu_only.lcm")"
"$D" "$H_TMP/imu_only.lcm" | grep -q REFERENCE && h_fail "REFERENCE without a reference column"

trial=$BROAD/07_undisturbed_fast_rotation_B_22-40s.csv
# a copy of the first rows with one field broken at line 17, column 5 (ax)
head -n 30 "$trial" | awk -F, -v OFS=, 'NR == 17 { $5 = "1.2.3" } { print }' >"$H_TMP/bad.csv"
echo old >"$H_TMP/bad.lcm"
h_expect 2 "csv2lcm: $H_TMP/bad.csv: line 17, column 5 (ax): \"1.2.3\" is not a number" \
    "$C" --input "$H_TMP/bad.csv" --output "$H_TMP/bad.lcm" --ref-frame enu
h_assert "$(cat "$H_TMP/bad.lcm")" = old "a failed import replaced the output"
head -n 30 "$trial" | awk -F, -v OFS=, 'NR == 9 { NF = 14 } { print }' >"$H_TMP/short.csv"
h_expect 2 "short.csv: line 9, column 15: missing (the row has 14 fields, the header 15)" \
    "$C" --input "$H_TMP/short.csv" --output "$H_TMP/x.lcm" --ref-frame enu
h_expect 2 "has a reference (qw, qx, qy, qz): --ref-frame enu|ned is required" \
    "$C" --input "$trial" --output "$H_TMP/x.lcm"
h_expect 2 "--ref-frame: \"nwu\" is not a frame (expected enu or ned)" \
    "$C" --input "$trial" --output "$H_TMP/x.lcm" --ref-frame nwu
h_expect 2 "--input X.csv and --output X.lcm are required" "$C" --input "$trial"
h_expect 2 "/nonexistent.csv: cannot open: No such file or directory" \
    "$C" --input /nonexistent.csv --output "$H_TMP/x.lcm"
h_assert ! -e "$H_TMP/x.lcm" "a failed import wrote a log"
h_assert "$(ls "$H_TMP" | grep -c tmp-)" -eq 0 "temporary file left behind"
h_pass
