#!/usr/bin/env python3
"""Template rigs on characters fleshed out from Rigify's metarigs (tests/rig/characters.py):
per-joint error against the metarig, the seconds `voxrig rig` takes, and the Dice of a strong
pose retargeted from a BVH onto the scan against the same body posed by rigid bone skinning.

The pose: arms raised and bent at the elbows, the left knee up; the clip is the metarig's own
skeleton (Rigify's bone names) in BVH, read through the Rigify map like any clip.

usage: bench/rig_templates.py VOXRIG [--voxel MM] [--work DIR]
"""
import argparse
import json
import math
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "rig"))
import characters  # noqa: E402
import eval_template  # noqa: E402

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


def write_pose_bvh(path, bones, pose):
    order, G, _ = pose_bones(bones, pose)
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
    vals = []
    for n in cols:
        p = bones[n]["parent"] if bones[n]["parent"] in bones else None
        local = (G[p].T if p else np.eye(3)) @ G[n]
        if p is None:
            h = C @ np.array(bones[n]["head"]) * 1000
            vals += list(h)
        vals += euler_zxy(C @ local @ C.T)
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.04", " ".join(f"{v:.6f}" for v in vals)]
    pathlib.Path(path).write_text("\n".join(lines) + "\n")


def body_bones(name):
    table = characters.CHARACTERS[name][0]
    bones = {b["name"]: dict(b) for b in json.loads((characters.DATA / (name + ".json")).read_text())["bones"]}
    return {n: b for n, b in bones.items() if characters.radius_class(n, table) is not None}


def run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("voxrig")
    ap.add_argument("--voxel", type=float, default=5.0)
    ap.add_argument("--work")
    a = ap.parse_args()
    work = pathlib.Path(a.work or tempfile.mkdtemp(prefix="rig_templates_"))
    work.mkdir(parents=True, exist_ok=True)
    V = a.voxrig
    print(f"voxel {a.voxel} mm, work {work}")
    print("| character | template | within 5 % | mean % | rig s (median of 3) |")
    print("|---|---|---|---|---|")
    for tag, kw in (("human T", dict(name="human", pose="T")), ("human A", dict(name="human", pose="A")),
                    ("human A bumps", dict(name="human", pose="A", noise=400, seed=3)),
                    ("wolf", dict(name="wolf")), ("cat (held out)", dict(name="cat")), ("horse (held out)", dict(name="horse"))):
        vox = a.voxel if kw["name"] != "cat" else min(a.voxel, 2.0)
        vox = vox if kw["name"] != "horse" else max(a.voxel, 10.0)
        model, truth = characters.build(voxel=vox, **kw)
        stem = tag.replace(" ", "_").replace("(", "").replace(")", "")
        (work / f"{stem}.json").write_text(json.dumps(model))
        (work / f"{stem}.truth.json").write_text(json.dumps(truth))
        run([V, "model", str(work / f"{stem}.json"), "-o", str(work / f"{stem}.nrrd"), "-q"])
        r = eval_template.evaluate(V, work / f"{stem}.nrrd", work / f"{stem}.truth.json", work)
        secs = []
        for _ in range(3):
            secs.append(json.loads(run([V, "rig", str(work / f"{stem}.nrrd"), "-o", str(work / "t.json"), "--json", "-q"]))["timings"]["total"])
        print(f"| {tag} ({vox:g} mm) | {r.get('template')} | {r.get('within5')} / {r.get('major')} | "
              f"{r['mean']:.2f} | {sorted(secs)[1]:.3f} |")
    # The strong pose, retargeted.
    bones = body_bones("human")
    model, _ = characters.build("human", pose="A", voxel=a.voxel, margin_mm=700)
    (work / "rest.json").write_text(json.dumps(model))
    run([V, "model", str(work / "rest.json"), "-o", str(work / "rest.nrrd"), "-q"])
    _, _, posed = pose_bones(bones, STRONG)
    pm, _ = characters.build("human", pose="A", voxel=a.voxel, bones_override={n: {"head": list(b["head"]), "tail": list(b["tail"])} for n, b in posed.items()})
    pm["grid"] = model["grid"]  # one lattice for rest and posed
    (work / "posed_model.json").write_text(json.dumps(pm))
    run([V, "model", str(work / "posed_model.json"), "-o", str(work / "truth.nrrd"), "-q"])
    write_pose_bvh(work / "strong.bvh", bones, STRONG)
    run([V, "rig", str(work / "rest.nrrd"), "-o", str(work / "rig.json"), "-q"])
    info = json.loads(run([V, "pose", str(work / "rig.json"), "--anim", str(work / "strong.bvh"), "--frame", "0", "--blend",
                           "-o", str(work / "posed.json"), "--volume", str(work / "posed.nrrd"), "--json", "-q"]))
    dice = json.loads(run([V, "compare", str(work / "truth.nrrd"), str(work / "posed.nrrd"), "--json"]))["dice"]
    run([V, "reconstruct", str(work / "rig.json"), "-o", str(work / "rest_rebuilt.nrrd"), "-q"])
    rest = json.loads(run([V, "compare", str(work / "truth.nrrd"), str(work / "rest_rebuilt.nrrd"), "--json"]))["dice"]
    at_rest = json.loads(run([V, "compare", str(work / "rest.nrrd"), str(work / "rest_rebuilt.nrrd"), "--json"]))["dice"]
    print()
    print(f"strong pose (arms raised and bent, left knee up), map {info['retarget']['map']}, "
          f"{len(info['retarget']['mapped'])} joints mapped, {len(info['retarget']['skipped'])} skipped")
    print(f"| Dice against the posed body | retargeted regrowth {dice:.3f} | the rest regrowth {rest:.3f} | "
          f"the rig's regrowth at rest against the rest body {at_rest:.3f} |")


if __name__ == "__main__":
    main()
