#!/usr/bin/env bash
# The seed corpus of each fuzz target, made from the files the repository ships: seeds.sh OUT BUILD
# writes OUT/config (every JSON config), OUT/csv (the head of every recording CSV), OUT/logreader (a
# short simulator log, whole and cut) and OUT/messages (its messages as the records fuzz_messages reads).
set -eu
out=$1 bin=$2/bin
root=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$out"/config "$out"/csv "$out"/logreader "$out"/messages
i=0
for f in "$root"/config/*.json "$root"/config/*/*.json "$root"/tests/logs/*.json; do
    cp "$f" "$out/config/$((i++))-$(basename "$f")"
done
for f in "$root"/tests/data/broad/*.csv "$root"/tests/logs/*.csv; do head -n 40 "$f" >"$out/csv/$(basename "$f")"; done
"$bin/platform_sim" --config "$root/config/platform_sim.json" --log "$out/logreader/sim.lcm" --duration 0.05 >/dev/null 2>&1
head -c 3000 "$out/logreader/sim.lcm" >"$out/logreader/cut.lcm"
python3 - "$out/logreader/sim.lcm" "$out/messages" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
kind = {"IMU_RAW": 0, "REFERENCE": 2, "ENCODER": 3}
recs, pos = [], 0
while pos + 28 <= len(data):
    _, _, _, clen, dlen = struct.unpack(">IqqII", data[pos:pos + 28])
    ch = data[pos + 28:pos + 28 + clen].decode()
    msg = data[pos + 28 + clen:pos + 28 + clen + dlen]
    pos += 28 + clen + dlen
    if ch in kind:
        recs.append(bytes([kind[ch]]) + struct.pack(">H", len(msg)) + msg)
        if ch == "REFERENCE":  # the same attitude as an estimate
            recs.append(bytes([1]) + struct.pack(">H", len(msg)) + msg)
open(sys.argv[2] + "/sim.bin", "wb").write(b"".join(recs))
open(sys.argv[2] + "/first.bin", "wb").write(b"".join(recs[:8]))
PY
