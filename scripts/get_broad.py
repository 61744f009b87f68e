"""Download BROAD trials and convert them to the project's recording CSV format (run by get_broad.sh).

BROAD (Laidig, Caruso, Cereatti, Seel, Data 6(7):72, 2021; CC BY 4.0) publishes every trial as a MATLAB
file in data_mat/ of https://github.com/dlaidig/broad, with the keys imu_gyr, imu_acc, imu_mag (N x 3:
rad/s, m/s^2, uT, IMU frame), opt_quat (N x 4, w x y z: IMU frame -> ENU, NaN where the markers dropped
out), movement (N, 0/1) and sampling_rate (Hz). Each becomes OUT/<trial>.csv with the columns
t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,movement: t = i / sampling_rate, the values as stored (9
significant digits), "nan" where BROAD has NaN. csv2lcm --ref-frame enu imports it.
"""
import argparse
import json
import os
import sys
import urllib.error
import urllib.request

import numpy as np
import scipy.io

# the trials `make bench` reports: slow and fast rotation, fast translation, a stationary magnet
BENCH_TRIALS = ["02_undisturbed_slow_rotation_B", "07_undisturbed_fast_rotation_B",
                "16_undisturbed_fast_translation_B", "30_disturbed_stationary_magnet_C"]
COLUMNS = "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz,movement"


def fail(msg):
    print(f"get_broad: {msg}", file=sys.stderr)
    sys.exit(1)


def download(url, path):
    tmp = path + ".part"
    try:
        with urllib.request.urlopen(url, timeout=60) as r, open(tmp, "wb") as f:
            while chunk := r.read(1 << 20):
                f.write(chunk)
    except (urllib.error.URLError, OSError) as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        reason = getattr(e, "reason", e)
        fail(f"cannot download {url}: {reason}\n"
             "  Offline? Fetch the data_mat/*.mat files of https://github.com/dlaidig/broad some other way, then\n"
             "  convert them with: scripts/get_broad.sh --from DIR_WITH_THE_MAT_FILES OUT_DIR")
    os.replace(tmp, path)


def column(d, key, width, name):
    if key not in d:
        fail(f"{name}: no '{key}' (not a BROAD trial file?)")
    a = np.asarray(d[key], dtype=float)
    if width == 1:
        a = a.reshape(-1)
    elif a.ndim != 2 or a.shape[1] != width:
        fail(f"{name}: '{key}' has shape {a.shape}, expected N x {width}")
    return a


def convert(mat, out):
    d = scipy.io.loadmat(mat)
    gyr, acc, mag = (column(d, k, 3, mat) for k in ("imu_gyr", "imu_acc", "imu_mag"))
    quat = column(d, "opt_quat", 4, mat)
    movement = column(d, "movement", 1, mat)
    rate = float(np.asarray(d.get("sampling_rate", np.nan)).reshape(-1)[0])
    n = len(gyr)
    if not (rate > 0):
        fail(f"{mat}: no positive sampling_rate")
    if not all(len(a) == n for a in (acc, mag, quat, movement)):
        fail(f"{mat}: the arrays differ in length")
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.write(COLUMNS + "\n")
        for i in range(n):
            vals = ",".join("nan" if np.isnan(v) else "%.9g" % v for v in (*gyr[i], *acc[i], *mag[i], *quat[i]))
            f.write("%.6f,%s,%d\n" % (i / rate, vals, int(movement[i] > 0.5)))
    os.replace(tmp, out)
    return n, rate


def main():
    ap = argparse.ArgumentParser(prog="scripts/get_broad.sh", description=__doc__.split("\n")[0])
    ap.add_argument("out", help="folder for the CSVs (created); then run AHRSLAB_BROAD=OUT make bench")
    ap.add_argument("trials", nargs="*", help="trial names (default: the four of the benchmark)")
    ap.add_argument("--all", action="store_true", help="every trial of the dataset")
    ap.add_argument("--from", dest="src", help="convert the .mat files in this folder instead of downloading")
    ap.add_argument("--url", default=os.environ.get("BROAD_URL", "https://github.com/dlaidig/broad/raw/HEAD"),
                    help="where the dataset is published (default: %(default)s)")
    a = ap.parse_args()
    src = a.src or os.path.join(a.out, "mat")
    for d in (a.out, src):
        try:
            os.makedirs(d, exist_ok=True)
        except OSError as e:
            fail(f"{d}: {e.strerror}")
    trials = a.trials or BENCH_TRIALS
    if a.all:
        if a.src:
            trials = sorted(f[:-4] for f in os.listdir(src) if f.endswith(".mat"))
        else:
            index = os.path.join(src, "trials.json")
            download(a.url + "/data_mat/trials.json", index)
            trials = sorted(json.load(open(index))["trials"])
    for t in trials:
        mat = os.path.join(src, t + ".mat")
        if not os.path.exists(mat):
            if a.src:
                fail(f"{mat}: no such file")
            print(f"get_broad: downloading {t}.mat", flush=True)
            download(f"{a.url}/data_mat/{t}.mat", mat)
        n, rate = convert(mat, os.path.join(a.out, t + ".csv"))
        print(f"get_broad: {a.out}/{t}.csv: {n} rows at {rate:.3f} Hz", flush=True)
    print(f"get_broad: done; BROAD is CC BY 4.0 (cite Laidig et al., Data 6(7):72, 2021). "
          f"Benchmark: AHRSLAB_BROAD={a.out} make bench")


if __name__ == "__main__":
    main()
