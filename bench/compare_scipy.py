#!/usr/bin/python3
"""Distance transform speed against SciPy on the same 256^3 ball, in one run, one core each:
voxrig's <3,4,5> two-pass DT against scipy.ndimage.distance_transform_cdt (metric='taxicab'), and
voxrig's exact Euclidean DT against scipy.ndimage.distance_transform_edt with sampling=spacing.

Usage: /usr/bin/python3 bench/compare_scipy.py [build/voxrig_bench]
Prints the medians and ratios; exits 1 if the chamfer ratio is below 2 or the Euclidean below 10.
"""
import json
import statistics
import subprocess
import sys
import time

import numpy as np
from scipy import ndimage

bench = sys.argv[1] if len(sys.argv) > 1 else "build/voxrig_bench"
n = 256
c = (n - 1) / 2
z, y, x = np.ogrid[:n, :n, :n]
ball = ((x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2 <= (n / 2) ** 2).astype(np.uint8)
# SciPy treats outside the array as object; pad with one background layer so both see the same
# boundary (outside = background), as voxrig does.
padded = np.pad(ball, 1)

def median_time(f, reps=5):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def voxrig_median(name):
    out = subprocess.run(
        [bench, f"--benchmark_filter={name}", "--benchmark_repetitions=5", "--benchmark_format=json"],
        check=True, capture_output=True, text=True).stdout
    runs = [b for b in json.loads(out)["benchmarks"] if b.get("run_type") == "iteration"]
    return statistics.median(b["real_time"] for b in runs) / 1e3  # ms -> s


vox = n ** 3
print(f"256^3 ball ({vox} voxels), medians on one core")
ok = True
cdt = median_time(lambda: ndimage.distance_transform_cdt(padded, metric="taxicab"))
ours = voxrig_median("BM_Chamfer345_TwoPass_Ball256/")
print(f"  voxrig chamfer345 two-pass : {ours * 1e3:8.1f} ms  {vox / ours / 1e6:7.0f} Mvoxel/s")
print(f"  scipy cdt taxicab          : {cdt * 1e3:8.1f} ms  {vox / cdt / 1e6:7.0f} Mvoxel/s")
print(f"  ratio                      : {cdt / ours:.1f}x")
ok &= cdt / ours >= 2
edt = median_time(lambda: ndimage.distance_transform_edt(padded, sampling=(1.0, 1.0, 1.0)), reps=3)
ours_e = voxrig_median("BM_Euclidean_Ball256/")
print(f"  voxrig euclidean (exact)   : {ours_e * 1e3:8.1f} ms  {vox / ours_e / 1e6:7.0f} Mvoxel/s")
print(f"  scipy edt (sampling)       : {edt * 1e3:8.1f} ms  {vox / edt / 1e6:7.0f} Mvoxel/s")
print(f"  ratio                      : {edt / ours_e:.1f}x")
ok &= edt / ours_e >= 10
sys.exit(0 if ok else 1)
