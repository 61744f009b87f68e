#!/usr/bin/env bash
# Decoder throughput on one core: quad_decode alone and behind edge_merge (encoder_reader's path
# without the syscalls). Target: >= 10 million edges/s, far above any encoder a lab would wire to GPIO
# (what user space keeps up with end to end is far less: docs/hardware.md#edge-rates-user-space-can-keep-up-with).
# Report: $BUILD/bench/quad_decode.txt
set -u
cd "$(dirname "$0")/../.."
BUILD=${AHRSLAB_BUILD:-build}
bin=$BUILD/tests/bench/bench_quad_decode
[ -x "$bin" ] || { echo "bench_quad_decode: missing $bin (run make BUILD=$BUILD)"; exit 1; }
mkdir -p "$BUILD/bench"
out=$BUILD/bench/quad_decode.txt
"$bin" 20000000 >"$out" || exit 1
cat "$out"
rate=$(awk '$1 == "decode_edges_per_s" { print $2 }' "$out")
awk -v r="$rate" 'BEGIN { printf "quad_decode: %.1f M edges/s on one core (target >= 10 M): %s\n", r / 1e6, (r >= 1e7 ? "met" : "NOT MET"); exit (r < 1e7) }'
