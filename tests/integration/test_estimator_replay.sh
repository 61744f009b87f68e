#!/usr/bin/env bash
# evaluate on a log and the live estimator processes on the same log replayed with lcm-logplayer give
# the same estimates, sample by sample and bit for bit: the same code runs in both, dt comes from the
# samples' utime (not from arrival), and the published utime is the IMU sample's.
. "$(dirname "$0")/../lib/harness.sh"

algs="complementary kalman"
"$H_BIN/estimator" --help-config | grep -q '^  ekf ' && algs="$algs ekf"
cfgs=""
for a in $algs; do cfgs="$cfgs --config $H_ROOT/config/estimators/$a.json"; done

"$H_BIN/platform_sim" --log "$H_TMP/sim.lcm" --duration 6 --seed 11 >"$H_TMP/sim.out" 2>&1 ||
    h_fail "platform_sim --log: $(cat "$H_TMP/sim.out")"
# shellcheck disable=SC2086
"$H_BIN/evaluate" --log "$H_TMP/sim.lcm" $cfgs --input-channel IMU_RAW --output "$H_TMP/offline.lcm" \
    --summary "$H_TMP/offline.json" >"$H_TMP/evaluate.out" 2>&1 || h_fail "evaluate: $(cat "$H_TMP/evaluate.out")"

h_start status "$H_BIN/bus_monitor" --print-status --quiet
"$H_BIN/bus_monitor" --wait-instance bus_monitor --timeout 10 --quiet || h_fail "bus_monitor did not start"
h_start logger "$H_BUILD/tests/tools/lcmrec" "$H_TMP/live.lcm" 'ATTITUDE_.*' # lcm-logger 1.3.1 can drop at 3 kHz
for a in $algs; do h_start "$a" "$H_BIN/estimator" --config "$H_ROOT/config/estimators/$a.json" --input-channel IMU_RAW; done
for a in $algs; do # up: a STATUS from it (running, or degraded while no IMU comes)
    for ((i = 0; i < 200; i++)); do grep -q "^STATUS estimator/$a " "$(h_log status)" && break; sleep 0.05; done
    grep -q "^STATUS estimator/$a " "$(h_log status)" || h_fail "$a did not start"
done
sleep 1 # the recorder has no readiness signal
lcm-logplayer -s 1 -e IMU_RAW "$H_TMP/sim.lcm" >"$H_TMP/player.out" 2>&1 || h_fail "lcm-logplayer: $(cat "$H_TMP/player.out")"
sleep 1
for a in $algs; do h_stop "$a" || h_fail "$a exit status"; done
h_stop status
sleep 0.3 # what is still in flight
h_stop logger || h_fail "the recorder failed"

for a in $algs; do
    ch=ATTITUDE_$(echo "$a" | tr a-z A-Z)
    # utime, q, rpy, sigma, bias, flags: everything but the publisher's seq and the measured CPU time
    "$H_BIN/logdump" --channel "$ch" "$H_TMP/offline.lcm" | tail -n +2 | cut -d, -f2,4-18 >"$H_TMP/$a.offline"
    "$H_BIN/logdump" --channel "$ch" "$H_TMP/live.lcm" | tail -n +2 | cut -d, -f2,4-18 >"$H_TMP/$a.live"
    h_assert "$(wc -l <"$H_TMP/$a.offline")" -eq 6000 "$a: evaluate wrote one estimate per IMU sample"
    # the process saw every replayed sample (its last STATUS), so its state ran through all of them ...
    grep "^STATUS estimator/$a " "$(h_log status)" | tail -n 1 | grep -q " in 6000 out 6000 dropped 0 " ||
        h_fail "$a: did not process all 6000 samples: $(grep "^STATUS estimator/$a " "$(h_log status)" | tail -n 1)"
    # ... and every estimate equals evaluate's for that utime (a process that had missed or reordered
    # samples would differ from then on)
    n=$(wc -l <"$H_TMP/$a.live")
    h_assert "$n" -eq 6000 "$a: live estimates recorded"
    missing=$(comm -23 "$H_TMP/$a.live" "$H_TMP/$a.offline" | head -n 3)
    [ -z "$missing" ] || h_fail "$a: live estimates not produced offline (first differences): $missing"
    echo "$a: $n of 6000 live estimates recorded, all equal to evaluate's"
done

# the offline summary scores every algorithm against the simulator's REFERENCE
for a in $algs; do
    grep -q "\"$a\": {\"samples\": 6000, \"missing\": 0, \"skipped\": 0" "$H_TMP/offline.json" || h_fail "summary: $(cat "$H_TMP/offline.json")"
done
h_pass
