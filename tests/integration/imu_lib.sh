# Helpers for the imu_reader tests (sourced after harness.sh): the fake MPU-9250, configs, facts.
IMU_FAKE=$H_BUILD/lib/libfake_i2c.so
[ -f "$IMU_FAKE" ] || h_fail "$IMU_FAKE is missing (build it: make BUILD=$H_BUILD)"
IMU_READER=$H_BIN/imu_reader
# 1 kHz for lcm-logger on a loaded machine: a receive buffer of seconds, not a fraction of one
export LCM_DEFAULT_URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
export FAKE_I2C_CONTROL=$H_TMP/fake.ctl FAKE_I2C_LOG=$H_TMP/fake.log FAKE_I2C_TRUTH=$H_TMP/truth.txt
: >"$FAKE_I2C_CONTROL"

# imu_sim FILE [MOTION-JSON]: platform_sim settings with an ideal sensor (no noise, bias, scale or iron
# errors), so the readings are the truth quantised; the default motion is a static tilted pose
imu_sim() {
    local motion=${2:-'{"initial_rpy_deg": [10, -5, 30], "segments": []}'}
    cat >"$1" <<JSON
{"seed": 7, "temperature_c": 31.5, "motion": $motion,
 "gyro": {"noise_density_dps_rthz": 0, "bias_dps": [0, 0, 0], "bias_walk_dps_rts": 0, "scale_pct": [0, 0, 0],
          "cross_axis_pct": [0, 0, 0, 0, 0, 0]},
 "accel": {"noise_density_ug_rthz": 0, "bias_mg": [0, 0, 0], "scale_pct": [0, 0, 0], "cross_axis_pct": [0, 0, 0, 0, 0, 0]},
 "mag": {"noise_ut": 0, "hard_iron_ut": [0, 0, 0], "soft_iron": [1, 0, 0, 0, 1, 0, 0, 0, 1], "scale_pct": [0, 0, 0],
         "misalignment_deg": [0, 0, 0]}}
JSON
}

# imu_config FILE [EXTRA-KEYS]: a reader config (default bus /dev/i2c-1, which the fake emulates), quick retries
imu_config() {
    echo "{\"retry_min_s\": 0.1, \"retry_max_s\": 0.5 ${2:+, $2}}" >"$1"
}

# imu_control WORDS...: rewrite the fake's control file (atomically, so it is read whole)
imu_control() {
    echo "$*" >"$FAKE_I2C_CONTROL.tmp" && mv "$FAKE_I2C_CONTROL.tmp" "$FAKE_I2C_CONTROL"
}

# imu_log_count NAME REGEX: lines of NAME's log matching REGEX
imu_log_count() { grep -Ec -- "$2" "$(h_log "$1")" 2>/dev/null || true; }

# imu_wait_log NAME REGEX [SECONDS] [COUNT]: wait until NAME's log has COUNT (1) lines matching REGEX
imu_wait_log() {
    local i
    for ((i = 0; i < ${3:-10} * 20; i++)); do
        [ "$(imu_log_count "$1" "$2")" -ge "${4:-1}" ] && return 0
        sleep 0.05
    done
    h_fail "$1 did not log /$2/ ${4:-1} time(s) within ${3:-10} s"
}

# imu_facts LCMLOG [imu_check.py options]: writes $H_TMP/facts; imu_fact KEY prints one
imu_facts() {
    python3 "$H_ROOT/tests/integration/imu_check.py" "$@" --types "$H_BUILD/gen/python" >"$H_TMP/facts" ||
        h_fail "imu_check.py failed"
}
imu_fact() {
    local v
    v=$(sed -n "s/^$1=//p" "$H_TMP/facts")
    [ -n "$v" ] || h_fail "no fact $1 in $(cat "$H_TMP/facts")"
    echo "$v"
}

# imu_stop_logger NAME: let the recorder take what is still in flight, then stop it (it writes the log)
imu_stop_logger() {
    sleep 0.3
    h_stop "$1" || h_fail "the recorder failed: $(tail -2 "$(h_log "$1")")"
}

# imu_record_start CONFIG: the recorder into $H_TMP/run.lcm ("logger"; tests/tools/lcmrec, which does
# not drop at 1 kHz on a busy machine as lcm-logger 1.3.1 can), then the reader ("reader") on the fake
# with CONFIG, until it streams
imu_record_start() {
    h_start logger "$H_BUILD/tests/tools/lcmrec" "$H_TMP/run.lcm"
    sleep 0.3
    LD_PRELOAD=$IMU_FAKE h_start reader "$IMU_READER" --config "$1"
    h_wait_channel IMU_RAW 10 || h_fail "no IMU_RAW"
}

# imu_record_stop: the reader is still alive and stops cleanly; lcm-logger writes out what it has
imu_record_stop() {
    h_alive reader || h_fail "imu_reader died"
    h_stop reader || h_fail "imu_reader did not stop cleanly"
    imu_stop_logger logger
}

# imu_vg_start [VAR=VALUE...]: the reader under memcheck ("vg") at 200 Hz, which valgrind keeps up with
imu_vg_start() {
    imu_config "$H_TMP/slow.json" '"sample_rate_hz": 200, "drain_hz": 125, "rt_priority": 0'
    h_start vg env "$@" LD_PRELOAD="$IMU_FAKE" $H_VALGRIND "$IMU_READER" --config "$H_TMP/slow.json"
}

# imu_vg_stop: it stops cleanly with no leak and no memory error
imu_vg_stop() {
    h_stop vg 20
    local rc=$?
    h_assert "$rc" -eq 0 "imu_reader under valgrind: exit $rc (99 = leak or memory error)"
}
