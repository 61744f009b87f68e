#!/usr/bin/env bash
# The AK8963 stops answering while the MPU-9250 goes on (the fake NACKs the magnetometer alone):
# imu_reader keeps publishing every gyro/accel sample (no seq gap, no gap flag) without mag_valid,
# says DEGRADED naming the magnetometer, retries the AK8963 alone with back-off, initialises it again
# when it answers (it comes back at its reset values) and is RUNNING again with correct magnetometer
# readings. Then the AK8963 browns out: it still answers but sits in power-down, so nothing new ever
# comes; the reader notices within 0.1 s (five periods + 50 ms), says so, and initialises it again. Then, under valgrind at 200 Hz, a board whose AK8963 is silent from the start: it streams
# 6-axis at once and takes the magnetometer on when it appears; no leak, clean exit.
. "$(dirname "$0")/../lib/harness.sh"
. "$(dirname "$0")/imu_lib.sh"

imu_sim "$H_TMP/sim.json"
export FAKE_I2C_SIM=$H_TMP/sim.json
imu_config "$H_TMP/imu.json"   # retry_min_s 0.1, retry_max_s 0.5

imu_record_start "$H_TMP/imu.json"
sleep 1
imu_control mag_present=0
imu_wait_log reader "degraded: magnetometer lost: reading register 0x02 of 0x0c: Remote I/O error \(the device does not answer\); gyro and accel stream on without it \(mag_valid false\); retrying in 0.1 s"
sleep 1.5 # retries after 0.1, 0.2, 0.4, 0.5, ... s
h_wait_channel IMU_RAW 2 100 || h_fail "no IMU_RAW while the magnetometer is away"
imu_control mag_present=1
imu_wait_log reader "magnetometer back: AK8963 answers again \(ASA b0 b2 a5\)" 5
sleep 1
imu_control mag_reset=1
imu_wait_log reader "magnetometer lost: no new magnetometer reading for 0\.1[0-9] s \(one is due every 10 ms\); CNTL1 is 0x00 \(set to 0x16\): the AK8963 was reset or powered down" 5
imu_wait_log reader "magnetometer back" 5 2
sleep 1
imu_record_stop

imu_facts "$H_TMP/run.lcm" --truth "$FAKE_I2C_TRUTH"
cat "$H_TMP/facts"
h_assert "$(imu_fact seq_jumps)" -eq 0 "no gyro/accel sample lost while the magnetometer was away"
h_assert "$(imu_fact gap_flags)" -eq 0 "no gap flag"
h_assert "$(imu_fact status_dropped)" -eq 0 "STATUS dropped"
h_assert "$(imu_fact mag_gaps_long)" -eq 2 "two stretches without magnetometer readings (NACK, brown-out)"
h_assert_num "$(imu_fact mag_gap_long_last)" "<" 400 "samples without mag_valid after the brown-out (0.1 s to notice, 0.1 s back-off)"
h_assert_num "$(imu_fact mag_gap_max)" ">=" 1400 "samples without mag_valid while the AK8963 was silent (~1.5 s)"
h_assert_num "$(imu_fact mag_gap_max)" "<" 4000 "samples without mag_valid"
h_assert_num "$(imu_fact mag_valid_after_gap)" ">=" 50 "magnetometer readings after it came back (~1 s at 100 Hz)"
h_assert "$(imu_fact mag_hofl_mismatch)" -eq 0 "the published readings are the ones the fake sent"
h_assert_num "$(imu_fact mag_err_lsb)" "<=" 1 "magnetometer values, before and after its new init"
h_assert "$(imu_fact accel_spread_lsb)" = 0.000 "gyro/accel frames aligned throughout"
states=$(imu_fact states)
[[ $states =~ ^(starting,)?running,degraded,running,degraded,running(,stopping)?$ ]] || h_fail "STATUS states: $states"
details=$(imu_fact degraded_details_all)
for d in "magnetometer lost: " "retrying in 0.1 s" "retrying in 0.2 s" "retrying in 0.4 s" "the AK8963 was reset or powered down"; do
    grep -qF "$d" <<<"$details" || h_fail "DEGRADED details lack '$d': $details"
done
grep -qF "no AK8963 magnetometer at 0x0c" <<<"$details" || h_fail "DEGRADED detail of the retries: $details"
grep -q VIOLATION "$FAKE_I2C_LOG" && h_fail "AK8963 protocol violation: $(grep VIOLATION "$FAKE_I2C_LOG")"

# silent from the start, under memcheck
: >"$FAKE_I2C_CONTROL"
imu_vg_start FAKE_I2C_MAG_PRESENT=0
imu_wait_log vg "degraded: magnetometer lost: no AK8963 magnetometer at 0x0c in bypass mode" 30
h_wait_channel IMU_RAW 10 || h_fail "no IMU_RAW from a board without a working magnetometer"
imu_control mag_present=1
imu_wait_log vg "magnetometer back" 20
imu_wait_log vg "running" 10
sleep 0.5
imu_vg_stop
h_pass
