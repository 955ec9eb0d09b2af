#!/usr/bin/env python3
"""Posing a test character's metarig (characters.py): a pose as world rotations of bones about
their heads, the posed bones by rigid skinning of the chain, and the pose written as a one-frame
BVH with Rigify's bone names, as a clip from another skeleton would come.

STRONG is the strong pose of the retargeting checks: both arms raised and bent at the elbows,
the left knee up.
"""
import json
import math
import pathlib
import subprocess

import numpy as np

import characters

C = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # world (z up) -> BVH (y up)


def rot(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = math.radians(deg)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


# Bone -> world rotation about its head, applied root to tip (children inherit).
STRONG = {
    "upper_arm.L": rot([0, 1, 0], -100), "forearm.L": rot([0, 0, 1], 70),
    "upper_arm.R": rot([0, 1, 0], 100), "forearm.R": rot([0, 0, 1], -70),
    "thigh.L": rot([1, 0, 0], -80), "shin.L": rot([1, 0, 0], 90),
}


def pose_bones(bones, pose):
    """World rotation of every bone and the posed heads/tails (rigid skinning of the chain)."""
    order, seen = [], set()
    def visit(n):
        if n in seen:
            return
        p = bones[n]["parent"]
        if p in bones:
            visit(p)
        seen.add(n)
        order.append(n)
    for n in bones:
        visit(n)
    G, out = {}, {}
    for n in order:
        b = bones[n]
        p = b["parent"] if b["parent"] in bones else None
        Gp = G[p] if p else np.eye(3)
        head = np.array(b["head"]) if p is None else out[p]["head"] + G[p] @ (np.array(b["head"]) - np.array(bones[p]["head"]))
        Gb = pose.get(n, np.eye(3)) @ Gp if n in pose else Gp
        G[n] = Gb
        out[n] = {"head": head, "tail": head + Gb @ (np.array(b["tail"]) - np.array(b["head"])), "parent": p}
    return order, G, out


def euler_zxy(R):
    sb = max(-1.0, min(1.0, R[2, 1]))
    b = math.asin(sb)
    if abs(sb) < 1 - 1e-12:
        a, c = math.atan2(-R[0, 1], R[1, 1]), math.atan2(-R[2, 0], R[2, 2])
    else:
        a, c = math.atan2(R[1, 0], R[0, 0]), 0.0
    return [math.degrees(x) for x in (a, b, c)]


def write_pose_bvh(path, bones, pose, frame_time=0.04):
    """`pose` (one frame) or a list of poses (a clip), as a BVH of the metarig's bones, in mm."""
    frames = [pose] if isinstance(pose, dict) else list(pose)
    order, _, _ = pose_bones(bones, frames[0])
    kids = {n: [m for m in order if bones[m]["parent"] == n] for n in order}
    roots = [n for n in order if bones[n]["parent"] not in bones]
    lines, cols = ["HIERARCHY"], []
    def emit(n, depth):
        ind = "  " * depth
        b = bones[n]
        p = b["parent"] if b["parent"] in bones else None
        off = C @ (np.array(b["head"]) - (np.array(bones[p]["head"]) if p else 0)) * 1000
        lines.append(f"{ind}{'ROOT' if p is None else 'JOINT'} {n}")
        lines.append(ind + "{")
        lines.append(f"{ind}  OFFSET {off[0]:.5f} {off[1]:.5f} {off[2]:.5f}")
        lines.append(f"{ind}  CHANNELS {'6 Xposition Yposition Zposition ' if p is None else '3 '}Zrotation Xrotation Yrotation")
        cols.append(n)
        for k in kids[n]:
            emit(k, depth + 1)
        if not kids[n]:
            e = C @ (np.array(b["tail"]) - np.array(b["head"])) * 1000
            lines.extend([ind + "  End Site", ind + "  {", f"{ind}    OFFSET {e[0]:.5f} {e[1]:.5f} {e[2]:.5f}", ind + "  }"])
        lines.append(ind + "}")
    assert len(roots) == 1, roots
    emit(roots[0], 0)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time}"]
    for f in frames:
        _, G, _ = pose_bones(bones, f)
        vals = []
        for n in cols:
            p = bones[n]["parent"] if bones[n]["parent"] in bones else None
            local = (G[p].T if p else np.eye(3)) @ G[n]
            if p is None:
                vals += list(C @ np.array(bones[n]["head"]) * 1000)
            vals += euler_zxy(C @ local @ C.T)
        lines.append(" ".join(f"{v:.6f}" for v in vals))
    pathlib.Path(path).write_text("\n".join(lines) + "\n")


def run_cycle(frames=8):
    """A quadruped's run on the spot, after Rigify's wolf metarig (it faces -y): the legs swing
    about the body's left-right axis, the diagonal pairs in turn (a trot), each lower leg folding
    as its leg swings forward, the back flexing and the tail swinging. Rotations of bones about
    their heads in world axes, on top of their parents' (as pose_bones takes them), one dict per
    frame."""
    out = []
    for k in range(frames):
        ph = 2 * math.pi * k / frames
        pose = {}
        for side, lat in ((".L", 0.0), (".R", math.pi)):
            for leg, shift in (("front_", 0.0), ("", math.pi)):
                a = ph + lat + shift  # L front with R hind, R front with L hind
                swing = 30 * math.sin(a)  # > 0: the paw back (+y)
                fold = 45 * max(0.0, -math.sin(a))
                thigh = rot([1, 0, 0], swing)
                if leg:  # the front shin folds back at the wrist's side
                    pose["front_thigh" + side] = thigh
                    pose["front_shin" + side] = rot([1, 0, 0], fold)
                else:  # the hind shin folds forward at the hock's side
                    pose["thigh" + side] = thigh
                    pose["shin" + side] = rot([1, 0, 0], -fold)
        pose["spine.006"] = rot([1, 0, 0], 6 * math.sin(2 * ph))
        pose["spine.003"] = rot([0, 0, 1], 15 * math.sin(ph))
        out.append(pose)
    return out


def body_bones(name):
    table = characters.CHARACTERS[name][0]
    bones = {b["name"]: dict(b) for b in json.loads((characters.DATA / (name + ".json")).read_text())["bones"]}
    return {n: b for n, b in bones.items() if characters.radius_class(n, table) is not None}


def strong_pose_case(voxrig, work, voxel):
    """The A-pose human at rest (rest.nrrd), its template rig (rig.json), the strong pose as a
    Rigify-named BVH (strong.bvh), and the truth: the body posed by rigid skinning of its round
    cones, voxelised on the rest's lattice (truth.nrrd). Also the posed bones, in metres."""
    work = pathlib.Path(work)
    run = lambda cmd: subprocess.run(cmd, check=True, capture_output=True, text=True)
    bones = body_bones("human")
    model, _ = characters.build("human", pose="A", voxel=voxel, margin_mm=700)
    (work / "rest.json").write_text(json.dumps(model))
    run([voxrig, "model", str(work / "rest.json"), "-o", str(work / "rest.nrrd"), "-q"])
    _, _, posed = pose_bones(bones, STRONG)
    pm, _ = characters.build("human", pose="A", voxel=voxel,
                             bones_override={n: {"head": list(b["head"]), "tail": list(b["tail"])} for n, b in posed.items()})
    pm["grid"] = model["grid"]  # one lattice for rest and posed
    (work / "posed_model.json").write_text(json.dumps(pm))
    run([voxrig, "model", str(work / "posed_model.json"), "-o", str(work / "truth.nrrd"), "-q"])
    write_pose_bvh(work / "strong.bvh", bones, STRONG)
    run([voxrig, "rig", str(work / "rest.nrrd"), "-o", str(work / "rig.json"), "-q"])
    return {"rest": work / "rest.nrrd", "rig": work / "rig.json", "clip": work / "strong.bvh",
            "truth": work / "truth.nrrd", "posed_bones": posed}


def wolf_bones():
    """The wolf metarig's body bones, its ears hung from the head (their parent, the face, has no
    flesh of its own), so that the whole skeleton is one tree."""
    bones = body_bones("wolf")
    for e in ("ear.L", "ear.R"):
        if e in bones:
            bones[e]["parent"] = "spine.011"
    return bones


def run_case(voxrig, work, voxel, frames=8):
    """The wolf at rest (rest.nrrd), its template rig (rig.json), run_cycle() as a Rigify-named
    BVH (run.bvh), and each frame's truth: the body posed by rigid skinning of its round cones,
    voxelised on the rest's lattice (truth_K.nrrd, K from 0)."""
    work = pathlib.Path(work)
    run = lambda cmd: subprocess.run(cmd, check=True, capture_output=True, text=True)
    bones, cycle = wolf_bones(), run_cycle(frames)
    model, _ = characters.build("wolf", voxel=voxel, margin_mm=300)
    (work / "rest.json").write_text(json.dumps(model))
    run([voxrig, "model", str(work / "rest.json"), "-o", str(work / "rest.nrrd"), "-q"])
    write_pose_bvh(work / "run.bvh", bones, cycle)
    truths = []
    for k, pose in enumerate(cycle):
        _, _, posed = pose_bones(bones, pose)
        pm, _ = characters.build("wolf", voxel=voxel,
                                 bones_override={n: {"head": list(b["head"]), "tail": list(b["tail"])} for n, b in posed.items()})
        pm["grid"] = model["grid"]
        (work / "posed_model.json").write_text(json.dumps(pm))
        run([voxrig, "model", str(work / "posed_model.json"), "-o", str(work / f"truth_{k}.nrrd"), "-q"])
        truths.append(work / f"truth_{k}.nrrd")
    run([voxrig, "rig", str(work / "rest.nrrd"), "-o", str(work / "rig.json"), "-q"])
    return {"rest": work / "rest.nrrd", "rig": work / "rig.json", "clip": work / "run.bvh", "truths": truths}
