"""voxrig.dask against the in-memory calls on a 512^3 volume in 64^3 chunks: seconds and bytes moved.

Usage: PYTHONPATH=build/python /usr/bin/python3 bench/bench_dask.py [--size 512] [--chunk 64] [--repeat 1]
                                                                     [--compression none|auto]

The volume is a thick torus (tube radius 70 voxels around a circle of radius 160) and a ball:
radii of up to 70 voxels, so distances cross two chunks. For each of the Euclidean DT, the chamfer
DT and the skeleton tree it times the in-memory call, then the Dask call on a LocalCluster of one
and of two worker processes (one thread each), checks that the results are equal, and reads the
bytes the workers sent each other (distributed's transfer_outgoing_bytes_total). For the distance
transforms it also times the result left on the workers (persist), without the trip to the client.
Prints one JSON object. Timing goals belong here, not in the tests.

--compression sets distributed's comm compression for the cluster: "none" (the default here) or
"auto" (distributed's own default, lz4 when python3-lz4 is installed). Between processes of one
machine lz4 costs more than it saves: the 512^3 Euclidean DT in 128^3 chunks moves 1.3 GB, and took
4.3 s with lz4 against 2.4 s without at 384^3.
"""
import argparse
import gc
import json
import os
import statistics
import time

import numpy as np

import dask
import dask.array as da
from distributed import Client, LocalCluster, wait

import voxrig
import voxrig.dask as vd


def volume(n):
    z, y, x = np.ogrid[:n, :n, :n]
    c = (n - 1) / 2
    s = n / 512
    q = np.sqrt((x - c) ** 2 + (y - c) ** 2) - 160 * s
    torus = q ** 2 + (z - c) ** 2 <= (70 * s) ** 2
    ball = (x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2 <= (60 * s) ** 2
    return np.ascontiguousarray(torus | ball)


def timed(f, repeat, settle=0.0):
    """The median time of `repeat` calls, and the last call's result. `settle` seconds pass, untimed,
    after each call: Dask names the keys of the same graph alike, and the cluster must have dropped a
    run's results (the chamfer rounds persist theirs) before the next, or it would reuse them."""
    times, out = [], None
    for _ in range(repeat):
        out = None
        gc.collect()
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
        if settle:
            gc.collect()
            time.sleep(settle)
    return statistics.median(times), out


def moved(client):
    return sum(client.run(lambda dask_worker: dask_worker.transfer_outgoing_bytes_total).values())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--chunk", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--compression", choices=("none", "auto"), default="none")
    args = ap.parse_args()
    # The workers are spawned processes: they read the setting from the environment.
    os.environ["DASK_DISTRIBUTED__COMM__COMPRESSION"] = "None" if args.compression == "none" else "auto"
    dask.config.refresh()
    a = volume(args.size)
    report = {"size": args.size, "chunk": args.chunk, "object_voxels": int(a.sum()), "cpus": os.cpu_count(),
              "repeat": args.repeat, "compression": args.compression, "runs": {}}
    ref = {}
    jobs = {
        "euclidean_dt": (lambda: voxrig.distance(a, metric="euclidean"),
                         lambda x: vd.distance(x, metric="euclidean").compute()),
        "chamfer_dt": (lambda: voxrig.distance(a, metric="chamfer"),
                       lambda x: vd.distance(x, metric="chamfer").compute()),
        "skeleton_tree": (lambda: voxrig.skeleton(a), lambda x: vd.skeleton(x)),
    }
    for name, (mem, _) in jobs.items():
        t, ref[name] = timed(mem, args.repeat)
        report["runs"].setdefault(name, {})["in_memory_s"] = round(t, 3)
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            x = da.from_array(a, chunks=args.chunk).persist()
            for name, (_, dsk) in jobs.items():
                before = moved(client)
                t, out = timed(lambda: dsk(x), args.repeat, settle=0.5)
                if name == "skeleton_tree":
                    equal = bool(np.array_equal(out.nodes, ref[name].nodes) and out.total_weight == ref[name].total_weight)
                else:
                    equal = bool(np.array_equal(out, ref[name]))
                r = report["runs"][name]
                r[f"dask_{workers}_workers_s"] = round(t, 3)
                r[f"dask_{workers}_workers_bytes_moved"] = int((moved(client) - before) / args.repeat)
                r["equal"] = r.get("equal", True) and equal
                r["last_run"] = dict(vd.last_run)
                if name != "skeleton_tree":
                    metric = "euclidean" if name == "euclidean_dt" else "chamfer"

                    def kept():
                        wait(vd.distance(x, metric=metric).persist())
                    t, _ = timed(kept, args.repeat, settle=0.5)
                    r[f"dask_{workers}_workers_persist_s"] = round(t, 3)
    for r in report["runs"].values():
        r["speedup_2_over_1_worker"] = round(r["dask_1_workers_s"] / r["dask_2_workers_s"], 2)
        r["speedup_2_workers_over_in_memory"] = round(r["in_memory_s"] / r["dask_2_workers_s"], 2)
        r["dask_2_workers_over_in_memory"] = round(r["dask_2_workers_s"] / r["in_memory_s"], 2)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
