#!/usr/bin/env python3
"""Quality of a folder of label centrelines (voxrig skeleton LABELS --all-labels --format swc).

Usage: swc_quality.py LABELS DIR [--json]

Per label: whether every SWC node lies inside its own label, and the fraction of the label's voxels
that lie within 2 x the nearest node's radius + 3 voxels of it (the nearest node in world
distance). Prints the mean and worst coverage over the labels with a file, nodes per label, and the
labels whose nodes leave them. Needs numpy, scipy and the voxrig module.
"""
import json
import os
import sys

import numpy as np
from scipy.spatial import cKDTree

import voxrig


def read_swc(path):
    rows = [l.split() for l in open(path) if l.strip() and not l.startswith("#")]
    a = np.array(rows, dtype=float).reshape(-1, 7)
    return a[:, 2:5], a[:, 5], a[:, 6].astype(int)


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    volume, folder = argv[0], argv[1]
    g = voxrig.read(volume)
    v = np.asarray(g).transpose(2, 1, 0)  # [x, y, z]
    spacing = np.array(g.spacing, dtype=float)
    origin = np.array(g.origin, dtype=float)
    index = json.load(open(os.path.join(folder, "labels.json")))
    voxel = float(spacing.min())
    flat = v.reshape(-1)
    order = np.argsort(flat, kind="stable")
    values = flat[order]
    cover, outside, nodes = [], [], 0
    worst = (2.0, None)
    for e in index["labels"]:
        if "file" not in e:
            continue
        L = e["label"]
        lo, hi = np.searchsorted(values, L), np.searchsorted(values, L, side="right")
        idx = np.stack(np.unravel_index(order[lo:hi], v.shape), axis=1).astype(float)  # (i, j, k)
        world = origin + idx * spacing  # axis-aligned grids (the generator's)
        xyz, r, _ = read_swc(os.path.join(folder, e["file"]))
        nodes += len(r)
        ijk = np.rint((xyz - origin) / spacing).astype(int)
        ok = np.all((ijk >= 0) & (ijk < np.array(v.shape)), axis=1)
        inside = np.zeros(len(r), bool)
        inside[ok] = v[ijk[ok, 0], ijk[ok, 1], ijk[ok, 2]] == L
        if not inside.all():
            outside.append(L)
        d, near = cKDTree(xyz).query(world)
        c = float(np.mean(d <= 2 * r[near] + 3 * voxel))
        cover.append(c)
        if c < worst[0]:
            worst = (c, L)
    out = {"labels": len(cover), "nodes": nodes, "mean_coverage": float(np.mean(cover)),
           "worst_coverage": worst[0], "worst_label": worst[1], "labels_with_nodes_outside": outside[:20],
           "outside_count": len(outside)}
    if "--json" in argv:
        print(json.dumps(out))
    else:
        for k, val in out.items():
            print(f"{k}: {val}")


if __name__ == "__main__":
    main(sys.argv[1:])
