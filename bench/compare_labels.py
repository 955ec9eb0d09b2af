#!/usr/bin/python3
"""Lossless label-map and mask coding, voxrig's .vxs beside seung-lab's crackle, in one run.

    /usr/bin/python3 bench/compare_labels.py build/voxrig --peers DIR [--reps 5] [--json OUT.json]

DIR holds the peers' sources with their build script (crackle's C++ core and a small driver that
times crackle::compress and crackle::decompress on a raw uint8 volume); the script builds them
into a scratch folder (never into the project). Without --peers it prints voxrig alone.

The volumes are those the tests use: Debian's T1 brain segmentation (insighttoolkit5-examples),
tissue classes of the T1 (quartiles inside the brain), bands of the head CT (invesalius-examples:
air, fat, soft tissue, bone, dense bone), the CT's bone mask and the brain mask, the built-in
insect and trachea masks, and a dense generated label map of 200 labels (generate labels).
Each row: bytes of crackle (Markov orders 0 and 5, the smaller), crackle + xz -9e, and voxrig
compress --lossless (the bytes of the CLI's file); the speeds are Mvoxel/s, the fastest of --reps
runs in one process for both: crackle's driver, and voxrig.compress / voxrig.decompress of the
Python module (the same library calls, the .vxs bytes in memory; decompress builds the object mask
besides the labels).
"""
import argparse
import json
import lzma
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import peers
from peers import nrrd_u8

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "tests", "data", "debian")


def read_back(voxrig, path, tmp):
    """A volume as uint8 [z, y, x], through voxrig convert to a raw NRRD."""
    out = os.path.join(tmp, "conv.nhdr")
    subprocess.run([voxrig, "convert", path, "-o", out, "-q"], check=True)
    head = open(out).read()
    sizes = [int(v) for v in head.split("sizes:")[1].split("\n")[0].split()]
    data = [l.split(":", 1)[1].strip() for l in head.splitlines() if l.startswith("data file:")][0]
    types = {"uint8": np.uint8, "unsigned char": np.uint8, "int16": np.int16, "short": np.int16, "signed short": np.int16,
             "uint16": np.uint16, "unsigned short": np.uint16, "float": np.float32}
    t = [l.split(":", 1)[1].strip() for l in head.splitlines() if l.startswith("type:")][0]
    a = np.fromfile(os.path.join(tmp, data), types[t]).reshape(sizes[2], sizes[1], sizes[0])
    return a


def volumes(voxrig, tmp):
    vols = {}
    t1 = os.path.join(DATA, "t1", "KmeansTest_T1UCharRaw.nii.gz")
    strip = os.path.join(DATA, "t1", "KmeansTest_T1RawSkullStrip.nii.gz")
    ct = os.path.join(DATA, "cranium", "matrix.dat")
    if os.path.exists(strip):
        s = read_back(voxrig, strip, tmp).astype(np.uint8)
        g = read_back(voxrig, t1, tmp)
        vols["T1 segmentation (Debian, 4 labels)"] = s
        brain = s > 0
        q = np.zeros(s.shape, np.uint8)
        q[brain] = 1 + np.digitize(g[brain], np.percentile(g[brain], [25, 50, 75]))
        vols["T1 tissue quartiles (5 labels)"] = q
        vols["T1 brain mask"] = brain.astype(np.uint8)
    if os.path.exists(ct):
        raw = os.path.join(tmp, "ct.nrrd")
        subprocess.run([voxrig, "convert", ct, "--dims", "256,256,108", "--type", "int16", "-o", raw, "-q"], check=True)
        c = read_back(voxrig, raw, tmp)
        bands = np.zeros(c.shape, np.uint8)
        for i, t in enumerate((-200, 100, 226, 700)):
            bands[c > t] = i + 1
        vols["head CT bands (Debian, 5 labels)"] = bands
        vols["head CT bone mask (226 HU)"] = (c > 226).astype(np.uint8)
    for name in ("insect", "trachea"):
        p = os.path.join(tmp, name + ".nrrd")
        subprocess.run([voxrig, "generate", name, "-o", p, "-q"], check=True)
        vols[name + " mask"] = read_back(voxrig, p, tmp).astype(np.uint8)
    p = os.path.join(tmp, "cells.nrrd")
    subprocess.run([voxrig, "generate", "labels", "--size", "128", "--cells", "200", "-o", p, "-q"], check=True)
    vols["200 dense cells, 128^3"] = read_back(voxrig, p, tmp).astype(np.uint8)
    return vols


def run_json(cmd):
    r = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(r.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("voxrig")
    ap.add_argument("--peers", help="folder of the peers' sources with build.sh")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--json", help="also write the rows here")
    a = ap.parse_args()
    voxrig = os.path.abspath(a.voxrig)
    sys.path.insert(0, os.path.join(os.path.dirname(voxrig), "python"))
    global vx
    import voxrig as vx
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        comp = None
        if a.peers:
            out = peers.build(a.peers, tmp)
            comp = os.path.join(out, "comp")
        for name, v in volumes(voxrig, tmp).items():
            n = v.size
            path = os.path.join(tmp, "v.nrrd")
            nrrd_u8(path, v)
            c = run_json([voxrig, "compress", path, "--lossless", "-o", os.path.join(tmp, "v.vxs"), "--json", "-q",
                          "--no-anchors"])
            size = c["bytes"]
            best_c = best_d = 1e30
            for _ in range(a.reps):
                t0 = time.perf_counter()
                z = vx.compress(v)
                t1 = time.perf_counter()
                back = vx.decompress(z)
                t2 = time.perf_counter()
                best_c, best_d = min(best_c, t1 - t0), min(best_d, t2 - t1)
            assert len(z) == size and np.array_equal(back.array, v), name
            row = {"volume": name, "voxels": n, "labels": int(len(np.unique(v))), "voxrig_bytes": size,
                   "voxrig_payload": c["payload"], "voxrig_compress_mvox_s": n / best_c * 1e-6,
                   "voxrig_decompress_mvox_s": n / best_d * 1e-6}
            if comp:
                raw = os.path.join(tmp, "v.raw")
                v.tofile(raw)
                res = subprocess.run([comp, raw, str(v.shape[2]), str(v.shape[1]), str(v.shape[0]), str(a.reps),
                                      os.path.join(tmp, "peer")], check=True, capture_output=True, text=True).stdout
                results = [json.loads(l) for l in res.splitlines() if l.startswith("{")]
                cr = [p for p in results if p["codec"].startswith("crackle")]
                best = min(cr, key=lambda p: p["bytes"])
                xz = min(len(lzma.compress(open(os.path.join(tmp, "peer." + p["codec"]), "rb").read(),
                                           preset=9 | lzma.PRESET_EXTREME)) for p in cr)
                row.update({"crackle_bytes": best["bytes"], "crackle_xz_bytes": xz,
                            "crackle_compress_mvox_s": n / min(p["compress_s"] for p in cr) * 1e-6,
                            "crackle_decompress_mvox_s": n / min(p["decompress_s"] for p in cr) * 1e-6})
            rows.append(row)
    print("| volume | voxels | labels | crackle | crackle + xz | voxrig .vxs | vs crackle + xz | compress Mvox/s (crackle) | decompress Mvox/s (crackle) |")
    print("|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for r in rows:
        if "crackle_bytes" in r:
            ratio = r["voxrig_bytes"] / r["crackle_xz_bytes"]
            worst = max(worst, r["voxrig_bytes"] / min(r["crackle_bytes"], r["crackle_xz_bytes"]))
            print(f"| {r['volume']} | {r['voxels']:,} | {r['labels']} | {r['crackle_bytes']:,} | {r['crackle_xz_bytes']:,} | "
                  f"{r['voxrig_bytes']:,} | {ratio:.2f}x | {r['voxrig_compress_mvox_s']:.0f} ({r['crackle_compress_mvox_s']:.0f}) | "
                  f"{r['voxrig_decompress_mvox_s']:.0f} ({r['crackle_decompress_mvox_s']:.0f}) |")
        else:
            print(f"| {r['volume']} | {r['voxels']:,} | {r['labels']} | - | - | {r['voxrig_bytes']:,} | - | "
                  f"{r['voxrig_compress_mvox_s']:.0f} | {r['voxrig_decompress_mvox_s']:.0f} |")
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)
    if any("crackle_bytes" in r for r in rows):
        print(f"largest voxrig / min(crackle, crackle + xz): {worst:.3f}")
        return 0 if worst < 1 else 1
    print("(no --peers: voxrig alone)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
