#!/usr/bin/python3
"""Distance transform speed: voxrig's <3,4,5> two-pass DT against SciPy's chamfer DT
(scipy.ndimage.distance_transform_cdt, metric='taxicab') on the same 256^3 ball, in one run.

Usage: /usr/bin/python3 bench/compare_scipy.py [build/voxrig_bench]
Prints both medians (one core each) and the ratio; exits 1 if the ratio is below 2.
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

scipy_times = []
for _ in range(5):
    t0 = time.perf_counter()
    ndimage.distance_transform_cdt(padded, metric="taxicab")
    scipy_times.append(time.perf_counter() - t0)
scipy_s = statistics.median(scipy_times)

out = subprocess.run(
    [bench, "--benchmark_filter=BM_Chamfer345_TwoPass_Ball256", "--benchmark_repetitions=5",
     "--benchmark_format=json"], check=True, capture_output=True, text=True).stdout
runs = [b for b in json.loads(out)["benchmarks"] if b.get("run_type") == "iteration"]
ours_s = statistics.median(b["real_time"] for b in runs) / 1e3  # ms -> s

vox = n ** 3
ratio = scipy_s / ours_s
print(f"256^3 ball ({vox} voxels), medians on one core")
print(f"  voxrig chamfer345 two-pass : {ours_s * 1e3:8.1f} ms  {vox / ours_s / 1e6:7.0f} Mvoxel/s")
print(f"  scipy cdt taxicab          : {scipy_s * 1e3:8.1f} ms  {vox / scipy_s / 1e6:7.0f} Mvoxel/s")
print(f"  ratio                      : {ratio:.1f}x")
sys.exit(0 if ratio >= 2 else 1)
