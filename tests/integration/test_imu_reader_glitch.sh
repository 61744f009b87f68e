#!/usr/bin/env bash
# A short bus glitch costs about as long as the glitch, not seconds: a reader that was streaming retries
# at once (retry_immediate), then after delays doubling from one drain period up to retry_recent_max_s. With the shipped retry settings
# (not the quick ones of the other tests), one NACK and then five NACKs in a row on the fake MPU-9250
# lose a few dozen samples each at 1 kHz (before: the five cost 0.25 + 0.5 + 1 + 2 + 4 s, 7.5 s of data).
. "$(dirname "$0")/../lib/harness.sh"
. "$(dirname "$0")/imu_lib.sh"

imu_sim "$H_TMP/sim.json"
export FAKE_I2C_SIM=$H_TMP/sim.json
echo '{}' >"$H_TMP/imu.json" # the built-in retry defaults
imu_record_start "$H_TMP/imu.json"
sleep 1
imu_control nack=1
imu_wait_log reader "recovered: streaming again" 5
sleep 0.5
: >"$FAKE_I2C_CONTROL"
imu_control nack=5
imu_wait_log reader "recovered: streaming again" 5 2
sleep 1
imu_record_stop
imu_facts "$H_TMP/run.lcm"
cat "$H_TMP/facts"
h_assert "$(imu_fact seq_jumps)" -eq 2 "two gaps, one per glitch"
h_assert "$(imu_fact jumps_unflagged)" -eq 0 "both flagged"
h_assert_num "$(imu_fact lost)" "<" 200 "samples lost in both glitches at 1 kHz"
h_pass
