# Helpers for the mag_calibrator tests (sourced after harness.sh).

# mc_gain LOG BEFORE.json AFTER.json MIN_GAIN [EKF_MIN_GAIN]: applies each calibration file to LOG
# (mag_calibrator apply --log), runs the ekf, complementary and kalman configs over it (evaluate) and
# fails unless every estimator's total RMSE with AFTER is at least MIN_GAIN deg below that with BEFORE
# (the EKF: EKF_MIN_GAIN, default MIN_GAIN); prints both
mc_gain() {
    local cal tag
    for tag in before after; do
        [ $tag = before ] && cal=$2 || cal=$3
        echo "{\"calibration_file\": \"$cal\", \"site_file\": \"\"}" >"mc_gain_$tag.json"
        "$H_BIN/mag_calibrator" --config "mc_gain_$tag.json" --log "$1" --log-out "mc_gain_$tag.lcm" apply >/dev/null 2>&1 ||
            h_fail "apply $cal"
        "$H_BIN/evaluate" --log "mc_gain_$tag.lcm" --config "$H_ROOT/config/estimators/ekf.json" \
            --config "$H_ROOT/config/estimators/complementary.json" --config "$H_ROOT/config/estimators/kalman.json" \
            --summary "mc_gain_$tag.summary.json" --quiet || h_fail "evaluate with $cal"
    done
    python3 - "$4" "${5:-$4}" <<'PY' || h_fail "$3 did not lower the estimators' error enough against $2"
import json, sys
gain, ekf_gain = float(sys.argv[1]), float(sys.argv[2])
a, b = (json.load(open("mc_gain_%s.summary.json" % t))["algorithms"] for t in ("before", "after"))
for n in a:
    x, y = a[n]["total"]["rmse_deg"], b[n]["total"]["rmse_deg"]
    print("%-14s total RMSE %.3f -> %.3f deg" % (n, x, y))
    assert y < x - (ekf_gain if n == "ekf" else gain), n
PY
}
