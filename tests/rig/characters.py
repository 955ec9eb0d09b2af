#!/usr/bin/env python3
"""Test characters fleshed out from Rigify's metarigs (tests/data/metarigs, read from Debian's
Blender by scripts/extract_metarigs.py), as voxrig-model files, with their true joints.

A body is a union of round cones along the metarig's bones, with radii as an artist models
them (a torso wider than deep, thighs and calves that bulge, a flat palm with five fingers, feet
with heels, a wolf's deep chest and tapering tail), optionally in T-pose (the arms turned up
about the shoulders), bulkier ("stocky": clothes-like shells over the trunk and limbs) or with a
noisy surface (seeded bumps of one to two voxels). The truth of each template joint is a
metarig bone's head or tail, moved with the pose.

usage: characters.py NAME [--pose A|T] [--noise N] [--stocky F] [--voxel MM] [--seed S] -o MODEL.json TRUTH.json
"""
import argparse
import json
import math
import pathlib
import random

DATA = pathlib.Path(__file__).resolve().parent.parent / "data" / "metarigs"

# Radii in metres at a bone's head and tail, and optional bulges (fraction along, radius,
# offset (x, y, z) in metres).
HUMAN = {
    "spine": (0.115, 0.11), "spine.001": (0.11, 0.115), "spine.002": (0.115, 0.12), "spine.003": (0.12, 0.085),
    "spine.004": (0.058, 0.052), "spine.005": (0.052, 0.06),
    "shoulder": (0.045, 0.055), "upper_arm": (0.05, 0.04), "forearm": (0.042, 0.028), "hand": (0.026, 0.022),
    "palm": (0.014, 0.013), "f_": (0.0095, 0.008), "thumb": (0.012, 0.0095),
    "thigh": (0.085, 0.052), "shin": (0.05, 0.036), "foot": (0.036, 0.03), "toe": (0.026, 0.02),
}
HUMAN_BULGES = {
    "upper_arm": [(0.4, 0.05, (0, 0, 0))], "forearm": [(0.22, 0.046, (0, 0, 0))],
    "thigh": [(0.3, 0.082, (0, 0, 0))], "shin": [(0.28, 0.055, (0, 0.015, 0))],
    "spine": [(0.3, 0.11, (0.075, 0, 0)), (0.3, 0.11, (-0.075, 0, 0))],
    "spine.002": [(0.5, 0.105, (0.08, 0, 0)), (0.5, 0.105, (-0.08, 0, 0))],
    "spine.003": [(0.35, 0.1, (0.085, 0.01, 0)), (0.35, 0.1, (-0.085, 0.01, 0))],
}
HUMAN_TRUTH = {
    "pelvis": "spine.head", "spine": "spine.001.head", "spine.1": "spine.002.head", "chest": "spine.003.head",
    "neck": "spine.004.head", "head": "spine.006.head", "head.tip": "spine.006.tail",
    **{j + s: b + s + "." + e for s in (".L", ".R") for j, b, e in (
        ("clavicle", "shoulder", "head"), ("shoulder", "upper_arm", "head"), ("elbow", "forearm", "head"),
        ("wrist", "hand", "head"), ("hip", "thigh", "head"), ("knee", "shin", "head"), ("ankle", "foot", "head"),
        ("toe", "toe", "head"))},
    "toe.L.tip": "toe.L.tail", "toe.R.tip": "toe.R.tail",
}
WOLF = {
    "spine.004": (0.11, 0.12), "spine.005": (0.12, 0.125), "spine.006": (0.125, 0.135), "spine.007": (0.135, 0.15),
    "spine.008": (0.15, 0.085), "spine.009": (0.08, 0.075), "spine.010": (0.075, 0.075), "spine.011": (0.08, 0.035),
    "spine.003": (0.045, 0.038), "spine.002": (0.038, 0.03), "spine.001": (0.03, 0.022), "spine": (0.022, 0.012),
    "thigh": (0.065, 0.042), "shin": (0.038, 0.026), "foot": (0.024, 0.02), "toe": (0.021, 0.016),
    "shoulder": (0.06, 0.055), "front_thigh": (0.05, 0.036), "front_shin": (0.032, 0.024), "front_foot": (0.021, 0.019),
    "front_toe": (0.019, 0.015), "ear": (0.02, 0.008),
}
WOLF_BULGES = {"thigh": [(0.35, 0.068, (0, 0, 0))], "front_thigh": [(0.3, 0.05, (0, 0, 0))]}
WOLF_TRUTH = {
    "pelvis": "spine.004.head", "spine": "spine.006.head", "chest": "spine.008.head", "neck": "spine.009.head",
    "head": "spine.011.head", "head.tip": "spine.011.tail",
    **{j + s: b + s + ".head" for s in (".L", ".R") for j, b in (
        ("shoulder", "front_thigh"), ("elbow", "front_shin"), ("wrist", "front_foot"), ("front_toe", "front_toe"),
        ("hip", "thigh"), ("knee", "shin"), ("ankle", "foot"), ("toe", "toe"))},
}
CAT = {
    "spine": (0.045, 0.048), "spine.001": (0.048, 0.05), "spine.002": (0.05, 0.052), "spine.003": (0.052, 0.035),
    "spine.004": (0.03, 0.029), "spine.005": (0.029, 0.03), "spine.006": (0.036, 0.018),
    "tail.001": (0.013, 0.011), "tail.002": (0.011, 0.01), "tail.003": (0.01, 0.009), "tail.004": (0.009, 0.007),
    "thigh": (0.026, 0.017), "shin": (0.014, 0.011), "foot": (0.01, 0.009), "r_toe": (0.009, 0.008),
    "shoulder": (0.024, 0.02), "upper_arm": (0.018, 0.013), "forearm": (0.012, 0.01), "hand": (0.009, 0.009),
    "f_toe": (0.008, 0.007), "ear": (0.008, 0.004),
}
CAT_TRUTH = {
    "pelvis": "spine.head", "spine": "spine.002.head", "chest": "spine.003.head", "neck": "spine.004.head",
    "head": "spine.006.head", "head.tip": "spine.006.tail",
    **{j + s: b + s + ".head" for s in (".L", ".R") for j, b in (
        ("shoulder", "upper_arm"), ("elbow", "forearm"), ("wrist", "hand"), ("front_toe", "f_toe"),
        ("hip", "thigh"), ("knee", "shin"), ("ankle", "foot"), ("toe", "r_toe"))},
}
HORSE = {
    "spine.001": (0.26, 0.27), "spine.002": (0.27, 0.27), "spine.003": (0.27, 0.28), "spine.004": (0.28, 0.28),
    "spine.005": (0.28, 0.24), "spine.006": (0.22, 0.15), "abdomen": (0.2, 0.16), "chest": (0.2, 0.15),
    "neck.001": (0.15, 0.13), "neck.002": (0.13, 0.12), "neck.003": (0.12, 0.11), "neck.004": (0.11, 0.11),
    "head": (0.12, 0.07), "tail.001": (0.06, 0.05), "tail.002": (0.05, 0.045), "tail.003": (0.045, 0.04),
    "tail.004": (0.04, 0.035), "tail.005": (0.035, 0.025),
    "thigh": (0.15, 0.1), "lower_leg": (0.08, 0.055), "hind_foot": (0.045, 0.04), "r_toe": (0.04, 0.04),
    "r_hoof": (0.05, 0.05), "shoulder": (0.12, 0.1), "upper_arm": (0.1, 0.08), "forearm": (0.07, 0.05),
    "forefoot": (0.04, 0.04), "f_toe": (0.04, 0.04), "f_hoof": (0.05, 0.05), "ear": (0.03, 0.015),
}
HORSE_TRUTH = {
    "pelvis": "spine.001.head", "spine": "spine.003.head", "chest": "spine.005.head", "neck": "neck.001.head",
    "head": "head.head", "head.tip": "head.tail",
    **{j + s: b + s + ".head" for s in (".L", ".R") for j, b in (
        ("shoulder", "upper_arm"), ("elbow", "forearm"), ("wrist", "forefoot"), ("front_toe", "f_toe"),
        ("hip", "thigh"), ("knee", "lower_leg"), ("ankle", "hind_foot"), ("toe", "r_toe"))},
}
# The human and the wolf tuned the template's proportions; the cat and the horse are held out.
CHARACTERS = {"human": (HUMAN, HUMAN_BULGES, HUMAN_TRUTH, "humanoid"), "wolf": (WOLF, WOLF_BULGES, WOLF_TRUTH, "quadruped"),
              "cat": (CAT, {}, CAT_TRUTH, "quadruped"), "horse": (HORSE, {}, HORSE_TRUTH, "quadruped")}


def radius_class(name, table):
    base = name[:-2] if name.endswith((".L", ".R")) else name
    if base in table:
        return base
    for k in table:
        if k.endswith("_") and name.startswith(k) or (k in ("palm", "thumb") and name.startswith(k)):
            return k
    return None


def rotate(v, axis, ang):
    ax = [a / math.sqrt(sum(c * c for c in axis)) for a in axis]
    c, s = math.cos(ang), math.sin(ang)
    d = sum(a * b for a, b in zip(ax, v))
    cr = [ax[1] * v[2] - ax[2] * v[1], ax[2] * v[0] - ax[0] * v[2], ax[0] * v[1] - ax[1] * v[0]]
    return [v[i] * c + cr[i] * s + ax[i] * d * (1 - c) for i in range(3)]


def descendants(bones, root):
    out, kids = {root}, {}
    for b in bones:
        kids.setdefault(b["parent"], []).append(b["name"])
    todo = [root]
    while todo:
        for k in kids.get(todo.pop(), []):
            out.add(k)
            todo.append(k)
    return out


def build(name, pose="A", noise=0, stocky=1.0, voxel=5.0, seed=1, bones_override=None, margin_mm=None):
    """The model (voxrig-model, mm) and the truth (template, extent, joints in world mm).
    bones_override: {bone: {"head", "tail"}} in metres, after the pose (a posed body);
    margin_mm: room around the body (default three voxels)."""
    table, bulges, truth_map, template = CHARACTERS[name]
    bones = {b["name"]: dict(b) for b in json.loads((DATA / (name + ".json")).read_text())["bones"]}
    if pose == "T" and name == "human":
        for side, sx in ((".L", 1), (".R", -1)):
            ua = bones["upper_arm" + side]
            d = [ua["tail"][i] - ua["head"][i] for i in range(3)]
            target = [sx, 0, 0]
            n = math.sqrt(sum(c * c for c in d))
            ang = math.acos(max(-1, min(1, sum(a * b for a, b in zip(d, target)) / n)))
            axis = [d[1] * target[2] - d[2] * target[1], d[2] * target[0] - d[0] * target[2], d[0] * target[1] - d[1] * target[0]]
            piv = ua["head"]
            for bn in descendants(list(bones.values()), "upper_arm" + side):
                b = bones[bn]
                for key in ("head", "tail"):
                    rel = [b[key][i] - piv[i] for i in range(3)]
                    b[key] = [piv[i] + c for i, c in enumerate(rotate(rel, axis, ang))]
    if bones_override:
        for bn, v in bones_override.items():
            if bn in bones:
                bones[bn]["head"], bones[bn]["tail"] = list(v["head"]), list(v["tail"])
    nodes, edges = [], []
    def node(p, r):
        nodes.append({"position": [c * 1000 for c in p], "radius": r * 1000})
        return len(nodes) - 1
    for b in bones.values():
        k = radius_class(b["name"], table)
        if k is None:
            continue
        ra, rb = table[k]
        grow = stocky if not k.startswith(("f_", "thumb", "palm", "toe", "front_toe")) else 1.0
        a = node(b["head"], ra * grow)
        c = node(b["tail"], rb * grow)
        edges.append([a, c])
        for f, r, off in bulges.get(k, []):
            p = [b["head"][i] + f * (b["tail"][i] - b["head"][i]) + off[i] for i in range(3)]
            q = [b["head"][i] + min(1, f + 0.3) * (b["tail"][i] - b["head"][i]) + off[i] for i in range(3)]
            e0, e1 = node(p, r * grow), node(q, 0.85 * r * grow)
            edges.append([e0, e1])
    if name == "human":  # the skull and the heels
        h = bones["spine.006"]
        top = [h["head"][0], h["head"][1] - 0.01, h["head"][2] + 0.09]
        nodes.append({"position": [c * 1000 for c in top], "radius": 0.1 * 1000})
        jaw = node([h["head"][0], h["head"][1] - 0.03, h["head"][2] + 0.03], 0.07)
        edges.append([len(nodes) - 2, jaw])
        for s in (".L", ".R"):
            f = bones["foot" + s]
            heel = node([f["head"][0], f["head"][1] + 0.04, f["head"][2] - 0.05], 0.035)
            ank = node(f["head"], 0.036)
            edges.append([heel, ank])
    lo = [min(n["position"][i] - n["radius"] for n in nodes) for i in range(3)]
    hi = [max(n["position"][i] + n["radius"] for n in nodes) for i in range(3)]
    rnd = random.Random(seed)
    if noise:
        # Bumps of one to two voxels on the surface of random round cones.
        base = list(edges)
        for _ in range(noise):
            a, c = base[rnd.randrange(len(base))]
            t = rnd.random()
            pa, pc = nodes[a]["position"], nodes[c]["position"]
            r = nodes[a]["radius"] + t * (nodes[c]["radius"] - nodes[a]["radius"])
            d = [rnd.gauss(0, 1) for _ in range(3)]
            n = math.sqrt(sum(x * x for x in d))
            p = [pa[i] + t * (pc[i] - pa[i]) + r * d[i] / n for i in range(3)]
            nodes.append({"position": p, "radius": voxel * (1 + rnd.random())})
    margin = 3 * voxel if margin_mm is None else margin_mm
    origin = [lo[i] - margin for i in range(3)]
    dims = [int(math.ceil((hi[i] - lo[i] + 2 * margin) / voxel)) + 1 for i in range(3)]
    model = {"format": "voxrig-model", "version": 1, "units": "mm",
             "grid": {"dims": dims, "spacing": [voxel] * 3, "origin": origin}, "nodes": nodes, "edges": edges}
    truth = {}
    for j, ref in truth_map.items():
        bn, end = ref.rsplit(".", 1)
        truth[j] = [c * 1000 for c in bones[bn][end]]
    extent = max(hi[i] - lo[i] for i in range(3))
    out = {"template": template, "extent_mm": extent, "joints": truth}
    if name == "human":
        # The fingers' joints (--detail hands): each finger's three bones' heads and the last tail.
        fingers = {}
        for s in (".L", ".R"):
            for finger, bone in (("thumb", "thumb"), ("index", "f_index"), ("middle", "f_middle"), ("ring", "f_ring"),
                                 ("pinky", "f_pinky")):
                for k in (1, 2, 3):
                    fingers[f"{finger}{s}.{k}"] = [c * 1000 for c in bones[f"{bone}.0{k}{s}"]["head"]]
                fingers[f"{finger}{s}.tip"] = [c * 1000 for c in bones[f"{bone}.03{s}"]["tail"]]
        out["fingers"] = fingers
    return model, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("name", choices=sorted(CHARACTERS))
    ap.add_argument("--pose", default="A", choices=["A", "T"])
    ap.add_argument("--noise", type=int, default=0)
    ap.add_argument("--stocky", type=float, default=1.0)
    ap.add_argument("--voxel", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("-o", nargs=2, required=True, metavar=("MODEL", "TRUTH"))
    a = ap.parse_args()
    model, truth = build(a.name, a.pose, a.noise, a.stocky, a.voxel, a.seed)
    pathlib.Path(a.o[0]).write_text(json.dumps(model))
    pathlib.Path(a.o[1]).write_text(json.dumps(truth, indent=1))


if __name__ == "__main__":
    main()
