#!/usr/bin/python3
"""Makes docs/images/grey_values.png: a CT-like arm bent at the elbow, regrown with the paper's
forward mapping and with voxrig's inverse mapping, mid slice side by side, and prints the
figures quoted in docs/real-scans.md.

usage: /usr/bin/python3 scripts/grey_values_figure.py build/voxrig docs/images
"""
import json
import os
import struct
import subprocess
import sys
import tempfile
import zlib

import numpy as np

voxrig, outdir = sys.argv[1], sys.argv[2]
os.makedirs(outdir, exist_ok=True)
tmp = tempfile.mkdtemp()


def run(*args):
    return subprocess.run([voxrig, *args], check=True, capture_output=True, text=True).stdout


def write_nrrd(path, arr):
    with open(path, "wb") as f:
        f.write(("NRRD0004\ntype: short\ndimension: 3\nsizes: %d %d %d\nspacings: 1 1 1\n"
                 "encoding: raw\nendian: little\n\n" % arr.shape[::-1]).encode())
        f.write(arr.astype("<i2").tobytes())


def png(path, rgb):
    h, w, _ = rgb.shape
    raw = b"".join(b"\0" + rgb[y].tobytes() for y in range(h))
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


# A CT-like forearm along x: soft tissue (with a fine texture), a bone with cortex and marrow.
nz, ny, nx = 64, 96, 176
z, y, x = np.mgrid[0:nz, 0:ny, 0:nx].astype(float)
r = np.hypot(y - 32, z - 32)
inside = (r < 22) & (x > 8) & (x < 168)
vol = np.full((nz, ny, nx), -1000, np.int16)
tissue = 40 + 25 * np.sin(x / 2.1) * np.cos(y / 1.7) + 15 * np.sin(z / 1.3)
vol[inside] = tissue[inside].astype(np.int16)
bone = inside & (r < 8)
vol[bone] = 1300
vol[inside & (r < 4.5)] = 350
arm = os.path.join(tmp, "arm.nrrd")
write_nrrd(arm, vol)
tree = os.path.join(tmp, "arm.json")
run("skeleton", arm, "--threshold", "-500", "--thinness", "0.9", "--metric", "euclidean", "-o", tree, "-q")
nodes = json.load(open(tree))["nodes"]
elbow = min(range(len(nodes)), key=lambda i: sum((a - b) ** 2 for a, b in zip(nodes[i]["voxel"], (88, 32, 32))))
pose = os.path.join(tmp, "bend.json")
json.dump({"format": "voxrig-pose", "rotations": [{"joint": elbow, "axis": [0, 0, 1], "angle": 50}]}, open(pose, "w"))
posed = os.path.join(tmp, "posed.json")
run("pose", tree, "--pose", pose, "-o", posed, "-q")
frames = {}
for name, extra in (("forward", ["--forward"]), ("inverse", [])):
    out = os.path.join(tmp, name + ".nrrd")
    run("reconstruct", posed, "--values", arm, "--background", "-1000", "-o", out, "-q", *extra)
    raw = os.path.join(tmp, name + ".raw")
    run("convert", out, "-o", raw, "-q")
    frames[name] = np.fromfile(raw, np.int16).reshape(vol.shape)
mask_out = os.path.join(tmp, "mask.nrrd")
run("reconstruct", posed, "-o", mask_out, "-q")
run("convert", mask_out, "-o", mask_out + ".raw", "-q")
posed_mask = np.fromfile(mask_out + ".raw", np.uint8).reshape(vol.shape) > 0


def window(s):
    g = np.clip((s.astype(float) + 200) / 1600, 0, 1)
    return (np.stack([g, g, g], -1) * 255).astype(np.uint8)


k = 32
panels = [window(vol[k])]
stats = {}
for name in ("forward", "inverse"):
    f = frames[name]
    holes = posed_mask & (f == -1000)
    p = window(f[k])
    p[holes[k]] = (230, 40, 40)
    panels.append(p)
    stats[name] = {"holes": int(holes.sum()), "object": int(posed_mask.sum())}
# Where both limbs' balls overlap at the elbow the forward mapping averages bone with tissue: the
# voxels whose value differs from the inverse result by more than 200 HU, holes aside.
diff = posed_mask & (frames["forward"] != -1000) & (np.abs(frames["forward"].astype(int) - frames["inverse"]) > 200)
stats["forward"]["blurred_over_200HU"] = int(diff.sum())
gap = np.full((ny, 4, 3), 255, np.uint8)
img = np.concatenate([panels[0], gap, panels[1], gap, panels[2]], axis=1)
img = np.repeat(np.repeat(img, 3, 0), 3, 1)
png(os.path.join(outdir, "grey_values.png"), img)
print(json.dumps({"elbow_node": elbow, **stats}, indent=1))
