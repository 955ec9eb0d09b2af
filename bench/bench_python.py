#!/usr/bin/python3
"""The Python module's call overhead on the insect pipeline, against the C++ benchmark, in one run.

The same work on both sides: the <3,4,5> DT, the skeletal voxels at thinness 2, the skeleton tree
(alpha 0.9) and one regrown frame, from the insect's mask in memory (a bool view of the volume
voxrig read: no copy). voxrig's side is BM_Insect_Pipeline; the Python side is
voxrig.skeleton(mask, thinness=2.0).regrow(), each call releasing the GIL.

Usage: PYTHONPATH=build/python /usr/bin/python3 bench/bench_python.py [build]
Prints both medians and the overhead; exits 1 when it is 5 % or more.
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

build = sys.argv[1] if len(sys.argv) > 1 else "build"
sys.path.insert(0, os.path.join(build, "python"))
import voxrig  # noqa: E402

with tempfile.TemporaryDirectory() as d:
    path = os.path.join(d, "insect.nrrd")
    subprocess.run([os.path.join(build, "voxrig"), "generate", "insect", "-o", path, "-q"], check=True)
    mask = voxrig.read(path).array.view(bool)


def python_median(reps=7, inner=40):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(inner):
            voxrig.skeleton(mask, thinness=2.0).regrow()
        times.append((time.perf_counter() - t0) / inner)
    return statistics.median(times)


def cpp_median():
    out = subprocess.run([os.path.join(build, "voxrig_bench"), "--benchmark_filter=^BM_Insect_Pipeline/",
                          "--benchmark_repetitions=7", "--benchmark_format=json"],
                         check=True, capture_output=True, text=True).stdout
    runs = [b["real_time"] for b in json.loads(out)["benchmarks"] if b.get("run_type") == "iteration"]
    return statistics.median(runs) / 1000.0  # ms -> s


# Interleaved, so that both sides see the same load on the shared cores.
cpp, py = [], []
for _ in range(3):
    cpp.append(cpp_median())
    py.append(python_median())
c, p = statistics.median(cpp), statistics.median(py)
overhead = p / c - 1
print(f"insect pipeline: C++ {c * 1e3:.3f} ms, Python {p * 1e3:.3f} ms, overhead {overhead * 100:+.1f} %")
sys.exit(1 if overhead >= 0.05 else 0)
