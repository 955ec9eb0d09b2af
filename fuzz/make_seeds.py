"""Writes the fuzzers' seed corpora into fuzz/corpus/<fuzzer>/ (committed; rerun to refresh).

Small valid files of every format, written by independent writers (numpy, gzip, pydicom,
tifffile, pyopenvdb) or by voxrig itself for its own formats (trees, BVH, glb).
usage: make_seeds.py path/to/voxrig
"""
import gzip
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

import numpy as np

VOXRIG = os.path.abspath(sys.argv[1])
HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "corpus")
sys.path.insert(0, os.path.join(HERE, "..", "tests", "io"))
import make_scans  # noqa: E402  (the scan tests' independent DICOM/TIFF writers)


def put(fuzzer, name, data):
    d = os.path.join(OUT, fuzzer)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def ball(n=8):
    z, y, x = np.mgrid[0:n, 0:n, 0:n]
    return (((x - 3.5) ** 2 + (y - 3.5) ** 2 + (z - 3.5) ** 2) < 10).astype(np.uint8)


def nrrd(v, encoding="raw", extra=""):
    data = v.tobytes()
    if encoding == "gzip":
        data = gzip.compress(data)
    t = {np.uint8: "uint8", np.int16: "int16", np.float32: "float"}[v.dtype.type]
    head = (f"NRRD0004\ntype: {t}\ndimension: 3\nsizes: {v.shape[2]} {v.shape[1]} {v.shape[0]}\n"
            f"spacings: 1 1 2\nendian: little\nencoding: {encoding}\n{extra}\n")
    return head.encode() + data


def mha(v, compressed=False):
    data = v.tobytes()
    extra = ""
    if compressed:
        import zlib
        data = zlib.compress(data)
        extra = f"CompressedData = True\nCompressedDataSize = {len(data)}\n"
    t = {np.uint8: "MET_UCHAR", np.int16: "MET_SHORT", np.float32: "MET_FLOAT"}[v.dtype.type]
    head = (f"ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n{extra}"
            f"ElementSpacing = 1 1 1\nDimSize = {v.shape[2]} {v.shape[1]} {v.shape[0]}\nElementType = {t}\n"
            f"ElementDataFile = LOCAL\n")
    return head.encode() + data


def nifti1(v, code=2):
    h = bytearray(348)
    struct.pack_into("<i", h, 0, 348)
    struct.pack_into("<8h", h, 40, 3, v.shape[2], v.shape[1], v.shape[0], 1, 1, 1, 1)
    struct.pack_into("<hh", h, 70, code, 8 * v.dtype.itemsize)
    struct.pack_into("<8f", h, 76, 1, 1, 1, 2, 1, 1, 1, 1)
    struct.pack_into("<f", h, 108, 352.0)
    struct.pack_into("<f", h, 112, 1.0)
    struct.pack_into("<hh", h, 252, 0, 1)  # qform 0, sform 1
    struct.pack_into("<12f", h, 280, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 2, 0)
    h[344:348] = b"n+1\0"
    return bytes(h) + b"\0" * 4 + v.tobytes()


def nifti2(v):
    h = bytearray(540)
    struct.pack_into("<i", h, 0, 540)
    h[4:12] = b"n+2\0\r\n\x1a\n"
    struct.pack_into("<hh", h, 12, 2, 8)  # datatype uint8, bitpix
    struct.pack_into("<8q", h, 16, 3, v.shape[2], v.shape[1], v.shape[0], 1, 1, 1, 1)
    struct.pack_into("<8d", h, 104, 1, 1, 1, 1, 1, 1, 1, 1)
    struct.pack_into("<q", h, 168, 544)
    struct.pack_into("<d", h, 176, 1.0)
    struct.pack_into("<ii", h, 344, 0, 1)
    struct.pack_into("<12d", h, 400, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0)
    return bytes(h) + b"\0" * 4 + v.astype(np.uint8).tobytes()


def main():
    shutil.rmtree(OUT, ignore_errors=True)
    b = ball()
    ct = make_scans.ct_volume()[:4, :12, :16].copy()
    put("fuzz_nrrd", "ball_raw.nrrd", nrrd(b))
    put("fuzz_nrrd", "ball_gzip.nrrd", nrrd(b, "gzip"))
    put("fuzz_nrrd", "ct_int16.nrrd", nrrd(ct, extra="space: left-posterior-superior\nspace origin: (-5,3,7)\n"
                                          "space directions: (1,0,0) (0,1,0) (0,0,2)\n").replace(b"spacings: 1 1 2\n", b""))
    put("fuzz_nrrd", "float.nrrd", nrrd(b.astype(np.float32) * 0.5))
    put("fuzz_mha", "ball.mha", mha(b))
    put("fuzz_mha", "ball_z.mha", mha(b, compressed=True))
    put("fuzz_mha", "ct.mha", mha(ct))
    put("fuzz_nifti", "ball1.nii", nifti1(b))
    put("fuzz_nifti", "ball2.nii", nifti2(b))
    put("fuzz_nifti_gz", "ball1.nii.gz", gzip.compress(nifti1(b)))
    put("fuzz_nifti_gz", "ball2.nii.gz", gzip.compress(nifti2(b)))
    raw = b.tobytes()
    put("fuzz_raw", "ball_u8", struct.pack("<3HBBxxI", 10, 10, 10, 0, 0, 0) + raw)
    put("fuzz_raw", "ct_i16_be", struct.pack("<3HBBxxI", 18, 14, 6, 3, 1, 16) + b"\0" * 16 + ct.byteswap().tobytes())
    with tempfile.TemporaryDirectory() as t:
        np.save(os.path.join(t, "ct.npy"), ct)
        make_scans.write_dicom(ct, os.path.join(t, "dcm"), "1.2.826.0.1.3680043.8.498.7")
        for i, f in enumerate(sorted(os.listdir(os.path.join(t, "dcm")))[:2]):
            put("fuzz_dicom", f"slice{i}.dcm", open(os.path.join(t, "dcm", f), "rb").read())
        import tifffile
        tifffile.imwrite(os.path.join(t, "s.tif"), ct, photometric="minisblack")
        put("fuzz_tiff", "stack_i16.tif", open(os.path.join(t, "s.tif"), "rb").read())
        tifffile.imwrite(os.path.join(t, "b.tif"), b * 255, compression="zlib", photometric="minisblack")
        put("fuzz_tiff", "ball_zlib.tif", open(os.path.join(t, "b.tif"), "rb").read())
        import pyopenvdb as vdb
        g = vdb.FloatGrid()
        g.fill((0, 0, 0), (7, 7, 7), 1.0)
        g.name = "density"
        vdb.write(os.path.join(t, "tile.vdb"), grids=[g])
        put("fuzz_vdb", "tile.vdb", open(os.path.join(t, "tile.vdb"), "rb").read())
        with open(os.path.join(t, "ball.nrrd"), "wb") as f:
            f.write(nrrd(b))
        run = lambda *a: subprocess.run([VOXRIG, *a, "-q"], check=True, cwd=t, stdout=subprocess.DEVNULL)
        run("convert", "ball.nrrd", "-o", "ball.vdb")
        put("fuzz_vdb", "voxrig.vdb", open(os.path.join(t, "ball.vdb"), "rb").read())
        # voxrig's own formats, for the ellipsoid the JSON and import harnesses rig.
        run("generate", "ellipsoid", "-o", "e.nrrd")
        run("skeleton", "e.nrrd", "-o", "tree.json")
        run("skeleton", "ball.nrrd", "-o", "small_tree.json", "--lossless")
        put("fuzz_tree", "ellipsoid.json", open(os.path.join(t, "tree.json"), "rb").read())
        put("fuzz_tree", "ball.json", open(os.path.join(t, "small_tree.json"), "rb").read())
        joints = json.loads(subprocess.run([VOXRIG, "joints", "tree.json", "--json"], check=True, cwd=t,
                                           capture_output=True).stdout)["joints"]
        names = [j["name"] for j in joints]
        end = [j["name"] for j in joints if j["kind"] == "end"][0]
        pose = {"format": "voxrig-pose",
                "rotations": [{"joint": names[1], "axis": [1, 0, 0], "angle": -60},
                              {"joint": 3, "quaternion": [0.966, 0.259, 0, 0]},
                              {"joint": "root", "euler": [10, 20, 30], "order": "ZXY"}],
                "root_translation": [0, 0, 5],
                "edits": [{"type": "bulge", "node": 0, "factor": 1.4, "falloff": 12},
                          {"type": "pinch", "node": end, "factor": 0.6, "falloff": 6},
                          {"type": "ripple", "from": "root", "to": end, "amplitude": 0.2, "wavelength": 8},
                          {"type": "add_limb", "from": end, "to": [5, 30, 30], "tip_radius": 6, "step": 1}],
                "ik": [{"end": end, "chain": 2, "target": [40, 30, 30]}]}
        put("fuzz_pose", "pose.json", json.dumps(pose).encode())
        anim = {"format": "voxrig-animation", "version": 1, "fps": 4, "interpolation": "smooth",
                "keyframes": [{"time": 0, "pose": {}}, {"time": 1.0, "pose": {"rotations": pose["rotations"][:1]}}],
                "edits": [pose["edits"][3]]}
        put("fuzz_animation", "anim.json", json.dumps(anim).encode())
        with open(os.path.join(t, "anim.json"), "w") as f:
            json.dump({k: v for k, v in anim.items() if k != "edits"}, f)
        run("export", "tree.json", "--anim", "anim.json", "-o", "rig.bvh")
        run("export", "tree.json", "--anim", "anim.json", "-o", "rig.glb")
        put("fuzz_bvh", "rig.bvh", open(os.path.join(t, "rig.bvh"), "rb").read())
        put("fuzz_gltf", "rig.glb", open(os.path.join(t, "rig.glb"), "rb").read())


main()
