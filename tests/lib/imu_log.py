#!/usr/bin/env python3
"""Test helper: writes LCM logs of synthetic IMU_RAW data and reads logs back, with nothing but the
standard library and the generated Python bindings (build/gen/python; no lcm module needed).

  imu_log.py make OUT.lcm --scenario tumble|planar|rest|tilt|spin [options]
      a sensor with a known hard iron b and soft iron S (raw = S m_body + b + noise) in a field
      m_ned; prints the correction the fit should find, W = S^-1 scaled to det 1, as JSON
  imu_log.py calmsg OUT.lcm --hard-iron x,y,z --soft-iron 9 numbers [--rejected] [--source NAME]
             [--detail TEXT] [--fit-error PCT]
      one MAG_CALIBRATION message
  imu_log.py dump LOG --channel IMU
      one line per imu_t: utime seq flags mag_valid gx gy gz ax ay az mx my mz
"""
import argparse
import json
import math
import os
import random
import struct
import sys

SYNC = 0xEDA1DA01


def bindings(pydir):
    sys.path.insert(0, pydir)
    import ahrslab  # noqa: E402  (generated at build time)
    return ahrslab


def write_log(path, events):
    """events: (utime, channel, encoded bytes)"""
    with open(path, "wb") as f:
        for i, (t, chan, data) in enumerate(events):
            c = chan.encode()
            f.write(struct.pack(">Iqqii", SYNC, i, t, len(c), len(data)))
            f.write(c)
            f.write(data)


def read_log(path):
    with open(path, "rb") as f:
        buf = f.read()
    pos = 0
    while pos + 28 <= len(buf):
        sync, _, t, clen, dlen = struct.unpack_from(">Iqqii", buf, pos)
        if sync != SYNC:
            raise SystemExit(f"{path}: bad sync word at byte {pos}")
        pos += 28
        chan = buf[pos:pos + clen].decode()
        pos += clen
        yield t, chan, buf[pos:pos + dlen]
        pos += dlen


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def qconj(q):
    return (q[0], -q[1], -q[2], -q[3])


def qrot_inv(q, v):
    """earth -> body for q body -> earth"""
    r = qmul(qmul(qconj(q), (0.0,) + tuple(v)), q)
    return r[1:]


def q_euler(roll, pitch, yaw):
    """ZYX: R = Rz(yaw) Ry(pitch) Rx(roll)"""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def q_two_vectors(a, b):
    """shortest rotation taking unit a onto unit b"""
    c = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    w = 1.0 + sum(x * y for x, y in zip(a, b))
    n = math.sqrt(w * w + sum(x * x for x in c))
    return (w / n, c[0] / n, c[1] / n, c[2] / n)


def attitude(scenario, t, duration, field):
    """body -> NED quaternion at time t"""
    if scenario == "tumble":
        # every orientation: the field's direction in the sensor spirals from one pole of the sphere
        # to the other over the run, one turn per 1.5 s, while the sensor also spins about the field
        th, ph = math.pi * min(t / duration, 1.0), 2 * math.pi * t / 1.5
        d_body = (math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th))
        f = math.sqrt(sum(x * x for x in field))
        d_ned = tuple(x / f for x in field)
        spin = (math.cos(0.2 * t), *(math.sin(0.2 * t) * x for x in d_ned))
        return qmul(spin, q_two_vectors(d_body, d_ned))
    if scenario == "planar":  # one axis: a turn on the table
        return q_euler(0.0, 0.0, 2 * math.pi * t / 8.0)
    if scenario == "tilt":  # at rest but slowly tipped: 2 deg in 10 s
        return q_euler(math.radians(0.2) * t, 0.0, 0.5)
    if scenario == "spin":  # a slow steady turn about the vertical, 0.6 deg/s
        return q_euler(0.0, 0.0, 0.5 + 0.01 * t)
    return q_euler(0.02, -0.01, 0.5)  # rest


def mat_inv(m):
    a, b, c, d, e, f, g, h, i = m
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    inv = [(e * i - f * h), -(b * i - c * h), (b * f - c * e), -(d * i - f * g), (a * i - c * g), -(a * f - c * d),
           (d * h - e * g), -(a * h - b * g), (a * e - b * d)]
    return [x / det for x in inv], det


def floats(s, n, name):
    v = [float(x) for x in s.split(",")]
    if len(v) != n:
        raise SystemExit(f"--{name}: expected {n} comma-separated numbers")
    return v


def cmd_make(a, ahrslab):
    rng = random.Random(a.seed)
    S = floats(a.soft_iron, 9, "soft-iron")
    b = floats(a.hard_iron, 3, "hard-iron")
    field = floats(a.field_ned, 3, "field-ned")
    bias = floats(a.gyro_bias, 3, "gyro-bias")
    n = int(round(a.duration * a.rate))
    dt = 1.0 / a.rate
    t0 = a.start_utime
    events = []
    q_prev = attitude(a.scenario, -dt, a.duration, field)
    for k in range(n):
        t = k * dt
        q = attitude(a.scenario, t, a.duration, field)
        dq = qmul(qconj(q_prev), q)  # body rate from the attitude change
        sgn = 1.0 if dq[0] >= 0 else -1.0
        rate = [2 * sgn * x / dt for x in dq[1:]]
        q_prev = q
        mb = qrot_inv(q, field)
        raw = [sum(S[3 * i + j] * mb[j] for j in range(3)) + b[i] + rng.gauss(0, a.noise_ut) for i in range(3)]
        acc = [x + rng.gauss(0, 0.03) for x in qrot_inv(q, (0.0, 0.0, -9.80665))]
        m = ahrslab.imu_t()
        m.utime = t0 + int(round(t * 1e6))
        m.seq = k
        m.gyro = [rate[i] + bias[i] + rng.gauss(0, a.gyro_noise) for i in range(3)]
        m.accel = acc
        m.mag_valid = True
        m.mag = [float("nan")] * 3 if a.nan_at >= 0 and k >= a.nan_at and k < a.nan_at + 3 else raw
        m.temperature_c = 30.0
        events.append((m.utime, a.channel, m.encode()))
    write_log(a.out, events)
    w, det = mat_inv(S)
    s = (1.0 / det) ** (1.0 / 3.0)  # det(S^-1) = 1/det(S)
    print(json.dumps({"samples": n, "hard_iron_ut": b, "soft_iron": [x / s for x in w],
                      "field_ut": math.sqrt(sum(x * x for x in field)) * det ** (1.0 / 3.0)}))


def cmd_calmsg(a, ahrslab):
    m = ahrslab.mag_calibration_t()
    m.utime = a.start_utime
    m.hard_iron = floats(a.hard_iron, 3, "hard-iron")
    m.soft_iron = floats(a.soft_iron, 9, "soft-iron")
    m.field_ut = 50.0
    m.expected_field_ut = 50.0
    m.fit_error_pct = a.fit_error
    m.coverage_pct = 95.0
    m.n_samples = 1000
    m.accepted = not a.rejected
    m.detail = a.detail
    m.source = a.source
    write_log(a.out, [(m.utime, a.channel, m.encode())])


def cmd_dump(a, ahrslab):
    for _, chan, data in read_log(a.log):
        if chan != a.channel:
            continue
        m = ahrslab.imu_t.decode(data)
        print(m.utime, m.seq, m.flags, int(m.mag_valid), *("%.9g" % x for x in (*m.gyro, *m.accel, *m.mag)))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pydir", default=os.path.join(os.environ.get("AHRSLAB_BUILD", "build"), "gen", "python"))
    sub = p.add_subparsers(dest="cmd", required=True)
    mk = sub.add_parser("make")
    mk.add_argument("out")
    mk.add_argument("--scenario", choices=["tumble", "planar", "rest", "tilt", "spin"], default="tumble")
    mk.add_argument("--duration", type=float, default=60.0, help="s")
    mk.add_argument("--rate", type=float, default=100.0, help="Hz")
    mk.add_argument("--hard-iron", default="0,0,0", help="uT")
    mk.add_argument("--soft-iron", default="1,0,0,0,1,0,0,0,1")
    mk.add_argument("--field-ned", default="18.6,1.7,46.5", help="uT")
    mk.add_argument("--noise-ut", type=float, default=0.3)
    mk.add_argument("--gyro-bias", default="0,0,0", help="rad/s")
    mk.add_argument("--gyro-noise", type=float, default=0.002, help="rad/s per sample")
    mk.add_argument("--nan-at", type=int, default=-1, help="samples k..k+2 carry NaN magnetometer values")
    mk.add_argument("--seed", type=int, default=1)
    mk.add_argument("--start-utime", type=int, default=1782993600000000)
    mk.add_argument("--channel", default="IMU_RAW")
    cm = sub.add_parser("calmsg")
    cm.add_argument("out")
    cm.add_argument("--hard-iron", required=True)
    cm.add_argument("--soft-iron", required=True)
    cm.add_argument("--rejected", action="store_true")
    cm.add_argument("--source", default="mag_calibrator")
    cm.add_argument("--detail", default="from the test helper")
    cm.add_argument("--fit-error", type=float, default=0.5)
    cm.add_argument("--start-utime", type=int, default=1782993600000000)
    cm.add_argument("--channel", default="MAG_CALIBRATION")
    du = sub.add_parser("dump")
    du.add_argument("log")
    du.add_argument("--channel", default="IMU")
    a = p.parse_args()
    ahrslab = bindings(a.pydir)
    {"make": cmd_make, "calmsg": cmd_calmsg, "dump": cmd_dump}[a.cmd](a, ahrslab)


if __name__ == "__main__":
    main()
