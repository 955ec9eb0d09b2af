"""Writes the malformed files the bad-input catalogue (bad_inputs.tsv) names, into a folder.

usage: make_bad_inputs.py VOXRIG OUT_DIR
Volumes are written by hand (headers as bytes), so every fault is exactly the one named.
"""
import gzip
import json
import os
import struct
import subprocess
import sys

import numpy as np

VOXRIG, OUT = os.path.abspath(sys.argv[1]), sys.argv[2]
os.makedirs(OUT, exist_ok=True)


def put(name, data):
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def nrrd(sizes, data=b"", typ="uint8", encoding="raw", extra=""):
    endian = "" if typ == "uint8" else "endian: little\n"
    return (f"NRRD0004\ntype: {typ}\ndimension: 3\nsizes: {sizes}\n{endian}encoding: {encoding}\n{extra}\n").encode() + data


ball = np.zeros((8, 8, 8), np.uint8)
ball[2:6, 2:6, 2:6] = 1
put("ok.nrrd", nrrd("8 8 8", ball.tobytes()))
put("empty.nrrd", nrrd("8 8 8", bytes(512)))
put("full.nrrd", nrrd("8 8 8", b"\x01" * 512))
put("trunc_header.nrrd", b"NRRD0004\ntype: uint8\ndimension: 3\nsiz")
put("trunc_data.nrrd", nrrd("64 64 64", bytes(100)))
put("neg_dims.nrrd", nrrd("-5 8 8", bytes(512)))
put("zero_dims.nrrd", nrrd("0 8 8", bytes(512)))
put("overflow_dims.nrrd", nrrd("99999999999999999999 8 8", bytes(512)))
put("huge_claim.nrrd", nrrd("100000 100000 100000", gzip.compress(bytes(1000)), encoding="gzip"))
put("budget_claim.nrrd", nrrd("1024 1024 1024", gzip.compress(bytes(1000)), typ="float", encoding="gzip"))
put("long_line.nrrd", nrrd("8 8 8", ball.tobytes(), extra="# " + "x" * 5_000_000))
put("long_field.nrrd", nrrd("8 8 8", ball.tobytes(), extra="space directions: " + "(1,0,0) " * 200_000))
put("long_pair.nrrd", nrrd("8 8 8", ball.tobytes(), extra="note:=" + "y" * 100_000 + "\n"))
put("long_field_with_pair.nrrd", nrrd("8 8 8", ball.tobytes(), extra="content: x:=" + "y" * 2000))
put("long_magic.nrrd", nrrd("8 8 8", ball.tobytes()).replace(b"NRRD0004", b"NRRD0004" + b"z" * 2000, 1))
put("bad_byteskip.nrrd", nrrd("8 8 8", ball.tobytes(), extra="byte skip: lots"))
put("missing_datafile.nhdr", b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 8 8 8\nencoding: raw\ndata file: nowhere.raw\n\n")
put("wrong_magic.nrrd", b"NRRX0004\ntype: uint8\n\n" + bytes(64))
put("bad_spacing.nrrd", nrrd("8 8 8", ball.tobytes(), extra="spacings: 1 0 1"))
f = np.zeros(512, np.float32)
f[:100] = 1
f[7] = np.nan
put("nan.nrrd", nrrd("8 8 8", f.tobytes(), typ="float"))
f[7] = np.inf
put("inf.nrrd", nrrd("8 8 8", f.tobytes(), typ="float"))
put("4d.nrrd", b"NRRD0004\ntype: uint8\ndimension: 4\nsizes: 2 4 4 4\nencoding: raw\n\n" + bytes(128))
# MetaImage
put("trunc.mha", b"ObjectType = Image\nNDims = 3\nDimSize = 64 64 64\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" + bytes(10))
put("neg_compressed.mha", b"ObjectType = Image\nNDims = 3\nDimSize = 8 8 8\nCompressedData = True\nCompressedDataSize = -5\n"
    b"ElementType = MET_UCHAR\nElementDataFile = LOCAL\n" + bytes(10))
put("wrong_magic.mha", b"Hello = World\n" + bytes(64))
# A slice-list pattern longer than the 80 bytes MetaIO copies each word of the value into.
put("slice_word_80.mha", b"ObjectType = Image\nNDims = 3\nDimSize = 4 4 2\nElementType = MET_UCHAR\n"
    b"ElementDataFile = " + b"s" * 90 + b"%03d.raw 1 2 1\n")
# NIfTI
put("zeros.nii", bytes(352 + 512))
put("wrong_magic.nii", b"\x01\x02" * 400)


def nifti1(dims, datatype=2, bitpix=8, data=b"", vox_offset=352.0):
    h = bytearray(348)
    struct.pack_into("<i", h, 0, 348)
    struct.pack_into("<8h", h, 40, 3, *dims, 1, 1, 1, 1)
    struct.pack_into("<hh", h, 70, datatype, bitpix)
    struct.pack_into("<8f", h, 76, 1, 1, 1, 1, 1, 1, 1, 1)
    struct.pack_into("<f", h, 108, vox_offset)
    struct.pack_into("<f", h, 112, 1.0)
    h[344:348] = b"n+1\0"
    return bytes(h) + bytes(4) + data


put("trunc.nii", nifti1((64, 64, 64), data=bytes(100)))
put("trunc.nii.gz", gzip.compress(nifti1((64, 64, 64), data=bytes(100))))
put("corrupt.nii.gz", gzip.compress(nifti1((8, 8, 8), data=ball.tobytes()))[:-30])
# A gzip bomb: 8^3 voxels claimed, 200 MB of zeros inside (200 kB on disk).
put("bomb.nii.gz", gzip.compress(nifti1((8, 8, 8), data=bytes(200_000_000)), compresslevel=1))
put("bomb_claim.nii.gz", gzip.compress(nifti1((1024, 1024, 1024), datatype=16, bitpix=32, data=bytes(1_000_000))))
h2 = bytearray(540)
struct.pack_into("<i", h2, 0, 540)
put("nifti2.nii", bytes(h2) + bytes(600))
put("neg_dims.nii", nifti1((-4, 8, 8), data=bytes(512)))
# Raw
put("ok.raw", ball.tobytes())
put("short.raw", bytes(100))
# VDB, TIFF, DICOM
put("wrong_magic.vdb", b"not a vdb file at all" * 10)
put("trunc.tif", b"II*\x00\x08\x00\x00\x00\x10\x00")
put("wrong_magic.tif", b"MM\x00\x2b" + bytes(64))
os.makedirs(os.path.join(OUT, "empty_folder"), exist_ok=True)
os.makedirs(os.path.join(OUT, "garbage_dicom"), exist_ok=True)
put("garbage_dicom/a.dcm", b"\x00" * 128 + b"DICM" + b"\xff" * 300)
# A file that ends 10 bytes into the 12-byte header of a long-form (OB) meta element.
os.makedirs(os.path.join(OUT, "cut_long_header_dicom"), exist_ok=True)
put("cut_long_header_dicom/a.dcm", b"\x00" * 128 + b"DICM" + b"\x02\x00\x00\x00UL\x04\x00\x0e\x00\x00\x00"
    + b"\x02\x00\x01\x00OB\x00\x00")
# An implicit little-endian data set (no meta group) whose Bits Stored exceeds Bits Allocated.
def implicit(group, element, value):
    return struct.pack("<HHI", group, element, len(value)) + value
os.makedirs(os.path.join(OUT, "bits_stored_dicom"), exist_ok=True)
put("bits_stored_dicom/a.dcm", implicit(0x0008, 0x0060, b"CT") + implicit(0x0028, 0x0010, struct.pack("<H", 2))
    + implicit(0x0028, 0x0011, struct.pack("<H", 2)) + implicit(0x0028, 0x0100, struct.pack("<H", 8))
    + implicit(0x0028, 0x0101, struct.pack("<H", 16)) + implicit(0x7FE0, 0x0010, bytes(4)))
os.makedirs(os.path.join(OUT, "bad_length_dicom"), exist_ok=True)
put("bad_length_dicom/a.dcm", implicit(0x0008, 0x0060, b"CT") + struct.pack("<HHI", 0x0010, 0x0010, 65282) + b"DOE^J")
# Bits Allocated, then encapsulated (undefined-length) pixel data holding a Rows element.
os.makedirs(os.path.join(OUT, "not_fragments_dicom"), exist_ok=True)
put("not_fragments_dicom/a.dcm", implicit(0x0008, 0x0060, b"CT") + implicit(0x0028, 0x0100, struct.pack("<H", 8))
    + struct.pack("<HHI", 0x7FE0, 0x0010, 0xFFFFFFFF) + implicit(0x0028, 0x0010, struct.pack("<H", 2)))
put("text.txt", "hello")
try:
    import pyopenvdb as vdb

    g = vdb.FloatGrid()
    g.fill((0, 0, 0), (2047, 2047, 2047), 1.0)  # one active tile region: 32 GiB as dense float
    vdb.write(os.path.join(OUT, "tile_claim.vdb"), grids=[g])
    g = vdb.FloatGrid()
    g.fill((0, 0, 0), (4095, 4095, 4095), 1.0)
    g["voxrig_dims"] = (-3, 16, 16)
    vdb.write(os.path.join(OUT, "bad_dims.vdb"), grids=[g])
except ImportError:
    sys.exit("python3-openvdb is missing (scripts/setup.sh --test installs it)")

# A real tree, pose and animation, then broken copies.
run = lambda *a: subprocess.run([VOXRIG, *a, "-q"], check=True, cwd=OUT, stdout=subprocess.DEVNULL)
run("generate", "ellipsoid", "-o", "ell.nrrd")
run("skeleton", "ell.nrrd", "-o", "tree.json")
tree = json.load(open(os.path.join(OUT, "tree.json")))
put("tree_trunc.json", json.dumps(tree)[:500])
put("tree_array.json", "[]")
put("tree_empty.json", "")
put("tree_parent_max.json", json.dumps({**tree, "nodes": [tree["nodes"][0], {**tree["nodes"][1], "parent": 18446744073709551615}] + tree["nodes"][2:]}))
put("tree_cycle.json", json.dumps({**tree, "nodes": [{**tree["nodes"][0], "parent": 1}, {**tree["nodes"][1], "parent": 0}] + tree["nodes"][2:]}))
put("tree_huge_grid.json", json.dumps({**tree, "grid": {**tree["grid"], "dims": [100000, 100000, 100000]}}))
put("tree_budget_grid.json", json.dumps({**tree, "grid": {**tree["grid"], "dims": [1500, 1500, 1500]}}))
put("tree_thinness.json", json.dumps({**tree, "thinness": 1e9}))
put("tree_nan.json", json.dumps(tree).replace('"dt": ' + str(tree["nodes"][3]["dt"]), '"dt": NaN', 1))
put("tree_no_nodes.json", json.dumps({**tree, "nodes": []}))
put("pose.json", json.dumps({"rotations": [{"joint": "root", "axis": [0, 0, 1], "angle": 10}]}))
put("anim.json", json.dumps({"format": "voxrig-animation", "version": 1, "fps": 4,
                             "keyframes": [{"time": 0, "pose": {}}, {"time": 1, "pose": "pose.json"}]}))
run("export", "tree.json", "--anim", "anim.json", "-o", "rig.bvh")
run("export", "tree.json", "--anim", "anim.json", "-o", "rig.glb")
put("trunc.bvh", open(os.path.join(OUT, "rig.bvh"), "rb").read()[:300])
put("trunc.glb", open(os.path.join(OUT, "rig.glb"), "rb").read()[:100])
put("garbage.glb", b"glTF garbage" * 10)

# Every required field of the three JSON formats missing, then wrongly typed, in turn.
def without(obj, path):
    o = json.loads(json.dumps(obj))
    cur = o
    for k in path[:-1]:
        cur = cur[k]
    del cur[path[-1]]
    return o


def retyped(obj, path, value):
    o = json.loads(json.dumps(obj))
    cur = o
    for k in path[:-1]:
        cur = cur[k]
    cur[path[-1]] = value
    return o


fields = {
    "tree": (tree, [["format"], ["version"], ["grid"], ["grid", "dims"], ["grid", "spacing"], ["grid", "origin"],
                    ["grid", "direction"], ["metric"], ["thinness"], ["alpha"], ["root"], ["nodes"],
                    ["nodes", 0, "id"], ["nodes", 0, "voxel"], ["nodes", 0, "position"], ["nodes", 0, "dt"],
                    ["nodes", 0, "parent"]]),
    "pose": ({"format": "voxrig-pose", "rotations": [{"joint": "root", "axis": [0, 0, 1], "angle": 10}],
              "edits": [{"type": "scale", "node": 0, "factor": 1.2}],
              "ik": [{"end": 1, "chain": 1, "target": [1, 2, 3]}]},
             [["rotations", 0, "joint"], ["rotations", 0, "angle"], ["edits", 0, "type"], ["edits", 0, "node"],
              ["edits", 0, "factor"], ["ik", 0, "end"], ["ik", 0, "target"]]),
    "anim": ({"format": "voxrig-animation", "version": 1, "fps": 4,
              "keyframes": [{"time": 0, "pose": {}}, {"time": 1, "pose": {"rotations": [{"joint": "root", "axis": [0, 0, 1], "angle": 10}]}}]},
             [["format"], ["keyframes"], ["keyframes", 0, "time"], ["keyframes", 1, "pose"]]),
}
rows = []
for kind, (obj, paths) in fields.items():
    for path in paths:
        name = "_".join(str(p) for p in path)
        put(f"{kind}_missing_{name}.json", json.dumps(without(obj, path)))
        # The wrong type: a string where a number/array/object is expected, a number for a string.
        cur = obj
        for k in path:
            cur = cur[k]
        wrong = "seven" if isinstance(cur, (int, float, list)) else 7
        put(f"{kind}_badtype_{name}.json", json.dumps(retyped(obj, path, wrong)))
        rows.append((kind, name, path[-1]))
with open(os.path.join(OUT, "json_fields.tsv"), "w") as f:
    for kind, name, leaf in rows:
        f.write(f"{kind}\t{name}\t{leaf}\n")

put("limb_far.json", json.dumps({"edits": [{"type": "add_limb", "from": 0, "to": [5000000, 30, 30]}]}))
put("unknown_joint.json", json.dumps({"rotations": [{"joint": "knee_77", "axis": [1, 0, 0], "angle": 5}]}))
put("zero_axis.json", json.dumps({"rotations": [{"joint": "root", "axis": [0, 0, 0], "angle": 5}]}))
put("anim_order.json", json.dumps({"format": "voxrig-animation", "version": 1, "fps": 4,
                                   "keyframes": [{"time": 1, "pose": {}}, {"time": 0.5, "pose": {}}]}))
# A detached data file that is a device; a .nii.gz with bytes after its gzip stream; a NaN origin.
put("data_dev_zero.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\ndata file: /dev/zero\n")
run("convert", "ok.nrrd", "-o", "trailing.nii.gz")
with open(os.path.join(OUT, "trailing.nii.gz"), "ab") as f:
    f.write(b"appended garbage")
put("nan_origin.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\nsizes: 2 2 2\n"
    "space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (nan,0,0)\nencoding: raw\n\n" + "\0" * 8)
# Frame counts past an int: 4294967300 s at 1 fps wrapped to 5 frames; 4294967.295 s at 1000 fps
# to "no frames".
put("anim_frames_wrap.json", json.dumps({"format": "voxrig-animation", "version": 1, "fps": 1,
                                         "keyframes": [{"time": 0, "pose": {}}, {"time": 4294967300, "pose": {}}]}))
put("anim_frames_uint.json", json.dumps({"format": "voxrig-animation", "version": 1, "fps": 1000,
                                         "keyframes": [{"time": 0, "pose": {}}, {"time": 4294967.295, "pose": {}}]}))
# 20,000 keyframes that edit radii: baking them is memory the budget must bound (5 kB a pose on
# the insect's tree, 200 MB for the keys and the frames).
put("anim_many_keys.json", json.dumps({"format": "voxrig-animation", "version": 1, "fps": 999,
                                       "keyframes": [{"time": i / 1000, "pose": {"edits": [{"type": "scale", "node": 0, "factor": 1.0 + (i % 7) / 100}]}}
                                                     for i in range(20000)]}))
# A root with 50,000 one-node branches: `joints` took 50 s (spurs were pruned one per round).
tree = json.load(open(os.path.join(OUT, "tree.json")))
hub = [{"id": 0, "voxel": [20, 20, 20], "position": [20, 20, 20], "world": [20, 20, 20], "parent": -1, "dt": 30}]
for i in range(1, 50001):
    v = [20 + (i % 3) - 1, 20 + (i // 3 % 3) - 1, 20 + (i // 9 % 3) - 1]
    hub.append({"id": i, "voxel": v, "position": v, "world": v, "parent": 0, "dt": 3})
tree["nodes"] = hub
tree["root"], tree["roots"] = 0, [0]
put("hub_50k.json", json.dumps(tree))
if not os.path.lexists(os.path.join(OUT, "link_to_ok.nrrd")):
    os.symlink("ok.nrrd", os.path.join(OUT, "link_to_ok.nrrd"))
run("generate", "insect", "-o", "insect.nrrd")
run("skeleton", "insect.nrrd", "-o", "ell_other.json")

# Rigs: joints and limbs by place, limits.
run("rig", "insect.nrrd", "-o", "rig_ok.json")
put("deep_pose.json", '{"rotations": ' + "[" * 100000 + "]" * 100000 + "}")
put("deep_tree.json", '{"format": "voxrig-skeleton-tree", "x": ' + "[" * 100000 + "]" * 100000 + "}")
put("at_outside.json", json.dumps({"rotations": [{"at": [1, 1, 1], "axis": [1, 0, 0], "angle": 30}]}))
put("plane_miss.json", json.dumps({"rotations": [{"plane": {"point": [500, 0, 0], "normal": [1, 0, 0]}, "axis": [1, 0, 0], "angle": 30}]}))
put("plane_zero.json", json.dumps({"rotations": [{"plane": {"point": [60, 60, 60], "normal": [0, 0, 0]}, "axis": [1, 0, 0], "angle": 30}]}))
put("label_absent.json", json.dumps({"rotations": [{"label": 5, "labels": "insect.nrrd", "axis": [1, 0, 0], "angle": 30}]}))
put("label_missing_file.json", json.dumps({"rotations": [{"label": 1, "labels": "no_labels.nrrd", "axis": [1, 0, 0], "angle": 30}]}))
put("joint_and_plane.json", json.dumps({"rotations": [{"joint": "root", "plane": {"point": [60, 60, 60], "normal": [1, 0, 0]}, "axis": [1, 0, 0], "angle": 30}]}))
rig = json.load(open(os.path.join(OUT, "rig_ok.json")))
rig["rig"]["joints"][1]["limits"] = {"cone": -5, "twist": [-10, 10]}
put("rig_bad_cone.json", json.dumps(rig))
rig["rig"]["joints"][1]["limits"] = {"cone": 30, "twist": [5, 10]}
put("rig_bad_twist.json", json.dumps(rig))
rig["rig"]["joints"][1]["limits"] = {"cone": 30, "twist": [-10, 10]}
rig["rig"]["joints"][1]["parent"] = "nobody"
put("rig_bad_parent.json", json.dumps(rig))
posed = json.load(open(os.path.join(OUT, "ell_other.json")))
posed["nodes"][3]["position"][0] += 0.5
put("posed_for_rig.json", json.dumps(posed))

# .vxs files: a good one, then damaged copies.
run("compress", "insect.nrrd", "--lossless", "-o", "good.vxs")
good = open(os.path.join(OUT, "good.vxs"), "rb").read()
put("vxs_truncated.vxs", good[: len(good) // 2])
put("vxs_header_only.vxs", good[:20])
flipped = bytearray(good)
flipped[len(good) // 2] ^= 0x10
put("vxs_flipped.vxs", bytes(flipped))
newer = bytearray(good)
newer[8:10] = struct.pack("<H", 7)
import zlib
newer[-4:] = struct.pack("<I", zlib.crc32(bytes(newer[:-4])))
put("vxs_newer.vxs", bytes(newer))
put("vxs_not.vxs", b"NRRD0004\n" + bytes(100))
put("vxs_empty.vxs", b"")

# Model files.
def model(nodes, edges, dims=(16, 16, 16)):
    return json.dumps({"format": "voxrig-model", "version": 1, "grid": {"dims": list(dims)}, "nodes": nodes, "edges": edges})
n3 = [{"id": "a", "position": [4, 4, 4], "radius": 2}, {"id": "b", "position": [10, 4, 4], "radius": 2},
      {"id": "c", "position": [7, 10, 4], "radius": 2}]
put("model_cycle.json", model(n3, [["a", "b"], ["b", "c"], ["c", "a"]]))
put("model_self.json", model(n3, [["a", "a"]]))
put("model_unknown.json", model(n3, [["a", "z"]]))
put("model_negative.json", model([{"id": "a", "position": [4, 4, 4], "radius": -2}], []))
put("model_outside.json", model([{"id": "a", "position": [400, 4, 4], "radius": 2}], []))
put("model_twice.json", model([n3[0], n3[0]], []))
put("model_zero_dims.json", model(n3, [], dims=(16, 0, 16)))
put("model_version.json", json.dumps({"format": "voxrig-model", "version": 9, "grid": {"dims": [8, 8, 8]}, "nodes": n3}))
put("model_ok.json", model(n3, [["a", "b"], ["b", "c"]]))

# Morph inputs: a ball on another grid, correspondence files.
put("ball_other_grid.nrrd", nrrd("8 8 9", bytes(8 * 8 * 9)))
put("corr_bad_node.json", json.dumps({"format": "voxrig-correspondence", "pairs": [[0, 99999]]}))
put("corr_not_pairs.json", json.dumps({"format": "voxrig-correspondence", "pairs": [[0]]}))
put("corr_negative.json", json.dumps({"pairs": [[-1, 0]]}))
