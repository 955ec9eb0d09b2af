#!/usr/bin/python3
"""voxrig beside its peers, every row measured in one run on this machine.

    /usr/bin/python3 bench/compare_peers.py build --peers DIR [--reps 5] [--sizes 256,512] [--json OUT]

BUILD is voxrig's build folder (voxrig, voxrig_peer_driver). DIR holds the peers' sources with
their build script: seung-lab's euclidean-distance-transform-3d (github.com/seung-lab/
euclidean-distance-transform-3d, header-only C++) and its small driver, built into a scratch
folder, never into the project. Without --peers only voxrig's columns are printed.

Rows:
  * exact Euclidean DT of a ball (radius 0.45 n, so no side of the grid matters to either) at
    n^3, isotropic and 1 x 1 x 2 mm, one thread and all: the fastest of --reps runs in one
    process each (both drivers time the call alone, the input in memory), and the outputs
    compared bit for bit;
  * the same as whole processes: `voxrig distance --metric euclidean` from and to NRRD files,
    its wall time and peak memory in bytes a voxel (the peer's driver reads raw and writes
    nothing, so its peak is the floor: its 1-byte input and 4-byte output);
  * the uint8 > 0 threshold in GB/s of voxels, one thread;
  * process start: `voxrig --version` and `voxrig info` of a small NRRD (medians of --reps).
Exit 1 when a result differs from the peer's.
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import peers
from peers import nrrd_u8


def ball(n):
    c = (n - 1) / 2
    z, y, x = np.ogrid[:n, :n, :n]
    return (((x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2) <= (0.45 * n) ** 2).astype(np.uint8)


def run_json(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads([l for l in out.splitlines() if l.startswith("{")][-1])


def timed_process(cmd):
    """Wall seconds and peak resident bytes of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return wall, peak * 1024 if peak > before else None


def peak_of(cmd):
    """Peak resident bytes of one run, through /usr/bin/time (each run measured alone)."""
    r = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, check=True, capture_output=True, text=True)
    return int(r.stderr.strip().splitlines()[-1]) * 1024


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--peers", help="folder of the peers' sources with build.sh")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--sizes", default="256,512")
    ap.add_argument("--json", help="also write the rows here")
    a = ap.parse_args()
    build = os.path.abspath(a.build)
    voxrig, driver = os.path.join(build, "voxrig"), os.path.join(build, "voxrig_peer_driver")
    rows, same = [], True
    with tempfile.TemporaryDirectory() as tmp:
        peer_edt = None
        if a.peers:
            out = peers.build(a.peers, tmp)
            peer_edt = os.path.join(out, "edt")
        print("| row | voxrig | seung-lab edt | ratio |")
        print("|---|---|---|---|")
        for n in [int(s) for s in a.sizes.split(",")]:
            v = ball(n)
            raw = os.path.join(tmp, f"ball{n}.raw")
            v.tofile(raw)
            dims = [str(n)] * 3
            for sp in ((1, 1, 1), (1, 1, 2)):
                spacing = [str(s) for s in sp]
                label = f"{n}^3 ball, {sp[0]}x{sp[1]}x{sp[2]} mm"
                for threads in (1, 0):
                    ours_f, peer_f = os.path.join(tmp, "ours.f32"), os.path.join(tmp, "peer.f32")
                    ours = run_json([driver, "edt", raw, *dims, *spacing, str(threads), str(a.reps), ours_f])
                    row = {"row": f"EDT {label}, {'1 thread' if threads == 1 else 'all threads'}",
                           "voxrig_s": ours["seconds_min"], "voxrig_median_s": ours["seconds_median"]}
                    if peer_edt:
                        peer_threads = str(os.cpu_count() if threads == 0 else 1)
                        peer = run_json([peer_edt, raw, *dims, *spacing, peer_threads, str(a.reps), peer_f])
                        row["peer_s"] = peer["seconds_min"]
                        equal = open(ours_f, "rb").read() == open(peer_f, "rb").read()
                        row["bit_equal"] = equal
                        same &= equal
                    rows.append(row)
                # The whole process, from and to files.
                nrrd, out = os.path.join(tmp, "in.nrrd"), os.path.join(tmp, "out.nrrd")
                nrrd_u8(nrrd, v, sp)
                cmd = [voxrig, "distance", nrrd, "-o", out, "--metric", "euclidean", "-q"]
                walls = [timed_process(cmd)[0] for _ in range(max(1, a.reps // 2))]
                peak = peak_of(cmd)
                row = {"row": f"voxrig distance --metric euclidean, {label} (NRRD in and out; peak bytes/voxel)",
                       "voxrig_s": min(walls), "voxrig_bytes_per_voxel": peak / v.size}
                if peer_edt:
                    t0 = time.perf_counter()
                    subprocess.run([peer_edt, raw, *dims, *spacing, "1", "1"], check=True, capture_output=True)
                    row["peer_s"] = time.perf_counter() - t0
                    row["peer_bytes_per_voxel"] = peak_of([peer_edt, raw, *dims, *spacing, "1", "1"]) / v.size
                rows.append(row)
            thr = run_json([driver, "threshold", raw, *dims, "1", str(a.reps)])
            rows.append({"row": f"uint8 > 0 threshold, {n}^3, 1 thread (GB/s)", "voxrig_gbs": v.size / thr["seconds_min"] / 1e9})
        # Process start.
        small = os.path.join(tmp, "small.nrrd")
        nrrd_u8(small, ball(32), (1, 1, 1))
        for name, cmd in (("voxrig --version", [voxrig, "--version"]), ("voxrig info of a 32^3 NRRD", [voxrig, "info", small])):
            walls = [timed_process(cmd)[0] for _ in range(max(5, a.reps))]
            rows.append({"row": f"start: {name} (ms, median)", "voxrig_ms": statistics.median(walls) * 1e3,
                         "voxrig_peak_mib": peak_of(cmd) / 2**20})
    for r in rows:
        if "voxrig_gbs" in r:
            print(f"| {r['row']} | {r['voxrig_gbs']:.2f} GB/s | - | - |")
        elif "voxrig_ms" in r:
            print(f"| {r['row']} | {r['voxrig_ms']:.1f} ms, peak {r['voxrig_peak_mib']:.0f} MiB | - | - |")
        else:
            ours = f"{r['voxrig_s'] * 1e3:.1f} ms"
            if "voxrig_bytes_per_voxel" in r:
                ours += f", {r['voxrig_bytes_per_voxel']:.2f} B/voxel"
            peer = ratio = "-"
            if "peer_s" in r:
                peer = f"{r['peer_s'] * 1e3:.1f} ms"
                if "peer_bytes_per_voxel" in r:
                    peer += f", {r['peer_bytes_per_voxel']:.2f} B/voxel"
                if "bit_equal" in r:
                    peer += ", equal" if r["bit_equal"] else ", DIFFERENT"
                ratio = f"{r['peer_s'] / r['voxrig_s']:.2f}x"
            print(f"| {r['row']} | {ours} | {peer} | {ratio} |")
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)
    if not a.peers:
        print("(no --peers: voxrig alone)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
