"""Blender bones <-> voxrig joints, with NumPy only (no bpy), so it is testable outside Blender.

Layout. Every joint of the rig but the root is the tail of one bone whose head is its parent
joint, and the bone has the joint's name (as ``voxrig joints`` names them). A bone whose parent
joint is not a root is *connected* to its parent bone (its head is the parent's tail). A root
joint gets a bone of its own, from the joint one ball radius up (+z); the bones leaving the root
hang from it, unconnected. Positions are world mm (voxrig's LPS frame), one Blender unit per mm.

Template rigs (a humanoid or a quadruped, `voxrig rig --template`) are built as a Rigify
metarig instead (rigify_layout): bones under Rigify's names for the segment they span (the
library's ``tree.bone_names()``: "forearm.L" from the elbow to the wrist), with Rigify's rig types
after its human and wolf metarigs, rolls that bend the elbows forward and the knees back, and a
heel bone under each human foot that Rigify's leg needs. The root joint gets no bone of its own:
the trunk's first bone ("spine", Rigify's hips) carries the whole body, and the bones that leave
the root (the pelvis to each hip, the tail) hang from it, as in Rigify's metarigs. Each layout
entry names its voxrig joint ("joint"; None for the heel), and the root's entry is the trunk bone
again, not built a second time ("build": False).

Pose. A bone's deformation in armature space is D = pose_matrix @ rest_matrix^-1 (4x4). voxrig's
forward kinematics is T[j] = T[parent] * (rotation q_j about the parent joint's rest position),
and for the first root T[0] = translate(t) * (rotation q_0 about the root). So
q_j = rotation(D_parent^-1 D_j), q_0 = rotation(D_root) and t = D_root(root) - root, computed in
float64 from Blender's float32 matrices, the rotation taken as the nearest orthonormal matrix
(polar decomposition: bone scale and shear are dropped). Rotations under 1e-5 rad are the
identity: Blender's rest matrices round-trip through float32, and a pose that was not touched
must regrow the rest object. The same pose dict is what ``regrow`` poses and what
``export_pose`` writes, so the Blender volume and ``voxrig pose`` + ``voxrig reconstruct`` of the
exported file hold the same voxels.
"""

import math

import numpy as np

#: Rotations smaller than this (radians) are written as no rotation at all.
ANGLE_EPS = 1e-5
#: Root translations shorter than this (mm) are dropped (float32 noise at 100 mm is ~1e-5 mm).
MOVE_EPS = 1e-4
#: A bone's rest head or tail may lie this far (mm) from its joint before the armature no longer
#: matches the rig (Blender keeps bone rest positions in float32).
REST_TOLERANCE = 1e-3


def bone_layout(joints):
    """One dict per joint, in the joints' order (parents first): name (the bone's, the joint's
    own), joint, head, tail (float64 mm), parent (bone name or None), connect (bool) and build
    (True: every joint has a bone of its own here)."""
    by_name = {j["name"]: j for j in joints}
    out = []
    for j in joints:
        w = np.asarray(j["world"], dtype=float)
        parent = j["parent"]
        if parent is None:
            length = max(float(j.get("radius_mm", 1.0)), 1.0)
            out.append({"name": j["name"], "joint": j["name"], "head": w, "tail": w + np.array([0.0, 0.0, length]),
                        "parent": None, "connect": False, "build": True})
        else:
            p = by_name[parent]
            out.append({"name": j["name"], "joint": j["name"], "head": np.asarray(p["world"], dtype=float), "tail": w,
                        "parent": parent, "connect": p["parent"] is not None, "build": True})
    return out


#: Rigify's rig types (and parameters) on a template rig's bones, after Rigify's human and wolf
#: metarigs; .R sides as .L. Each needs the chain after it (bone names) to be there.
RIGIFY_TYPES = {
    "humanoid": {
        "spine": ("spines.basic_spine", {}, ["spine.001", "spine.002"]),
        "spine.004": ("spines.super_head", {}, []),
        "clavicle_root.L": ("basic.super_copy", {}, []),
        "shoulder.L": ("basic.super_copy", {"super_copy_widget_type": "shoulder"}, []),
        "upper_arm.L": ("limbs.arm", {}, ["forearm.L", "hand.L"]),
        "pelvis.L": ("basic.super_copy", {"make_control": False}, []),
        "thigh.L": ("limbs.leg", {}, ["shin.L", "foot.L", "toe.L"]),
    },
    "quadruped": {
        "spine.004": ("spines.basic_spine", {}, ["spine.005", "spine.008"]),
        "tail": ("spines.basic_tail", {}, ["tail.001"]),
        "spine.009": ("spines.super_head", {}, []),
        "shoulder.L": ("basic.super_copy", {}, []),
        "front_thigh.L": ("limbs.front_paw", {}, ["front_shin.L", "front_foot.L", "front_toe.L"]),
        "pelvis.L": ("basic.super_copy", {"make_control": False}, []),
        "thigh.L": ("limbs.rear_paw", {}, ["shin.L", "foot.L", "toe.L"]),
    },
}

#: The bones that bend like an arm (the elbow forward): their roll puts Rigify's bend axis (the
#: bone's x) across the arm and the character's front.
ARM_BONES = ("upper_arm.", "forearm.", "hand.")


def _unit(v, fallback):
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else np.asarray(fallback, dtype=float)


def body_frame(joints, kind):
    """(up, front, left) unit vectors of a template rig, from its joints: up against the legs,
    front where the feet point (a humanoid) or towards the head (a quadruped), left = up x front
    (the character's own left, as the library's fit defines it)."""
    at = {j["name"]: np.asarray(j["world"], dtype=float) for j in joints}
    legs = [("hip", "ankle")] + ([("shoulder", "wrist")] if kind == "quadruped" else [])
    down = sum(at[b + s] - at[a + s] for a, b in legs for s in (".L", ".R") if a + s in at and b + s in at)
    up = _unit(-np.asarray(down, dtype=float), (0, 0, 1))
    if kind == "humanoid":
        f = sum(at["toe" + s] - at["ankle" + s] for s in (".L", ".R") if "toe" + s in at and "ankle" + s in at)
    else:
        f = at["head"] - at["pelvis"]
    f = np.asarray(f, dtype=float)
    front = _unit(f - f.dot(up) * up, (0, -1, 0))
    left = _unit(np.cross(up, front), (1, 0, 0))
    return up, front, left


def rigify_layout(joints, bone_names, kind):
    """The layout of a template rig as a Rigify metarig (see the module's notes). Entries as
    bone_layout's, plus rigify_type, rigify_parameters and z_axis (the bone's roll: its z axis
    points along it)."""
    by = {j["name"]: j for j in joints}
    bone_of = dict(zip((j["name"] for j in joints), bone_names))
    up, front, left = body_frame(joints, kind)
    root = joints[0]["name"]
    trunk = bone_of["spine"]
    present = set(bone_names)
    types = {}
    for name, (rtype, params, chain) in RIGIFY_TYPES[kind].items():
        for side in ((".L", ".R") if name.endswith(".L") else ("",)):
            n = name[:-2] + side if side else name
            need = [c[:-2] + side if side and c.endswith(".L") else c for c in chain]
            if n in present and all(c in present for c in need):
                types[n] = (rtype, params)
    out = []
    for j in joints:
        name, parent = j["name"], j["parent"]
        w = np.asarray(j["world"], dtype=float)
        if parent is None:
            out.append({"name": trunk, "joint": name, "build": False})
            continue
        bone = bone_of[name]
        head = np.asarray(by[parent]["world"], dtype=float)
        y = _unit(w - head, up)
        x = np.cross(y, front) if kind == "humanoid" and bone.startswith(ARM_BONES) else left
        x = x - x.dot(y) * y
        if np.linalg.norm(x) < 1e-6:
            x = up - up.dot(y) * y
        x = _unit(x, (1, 0, 0))
        parent_bone = None if bone == trunk else trunk if parent == root else bone_of[parent]
        rtype, params = types.get(bone, (None, {}))
        out.append({"name": bone, "joint": name, "head": head, "tail": w, "parent": parent_bone,
                    "connect": parent_bone is not None and parent != root and rtype is None, "build": True,
                    "z_axis": np.cross(x, y), "rigify_type": rtype, "rigify_parameters": params})
    if kind == "humanoid":
        # Rigify's leg rig rolls the foot about a heel bone: across the heel, under the ankle.
        for s, out_dir in ((".L", left), (".R", -left)):
            foot = bone_of.get("toe" + s)
            if foot is None or "ankle" + s not in by or types.get(bone_of.get("knee" + s)) is None:
                continue
            r = max(float(by["ankle" + s].get("radius_mm", 1.0)), 1.0)
            c = np.asarray(by["ankle" + s]["world"], dtype=float) - up * r
            out.append({"name": "heel.02" + s, "joint": None, "head": c - 0.6 * r * out_dir, "tail": c + 0.6 * r * out_dir,
                        "parent": foot, "connect": False, "build": True, "z_axis": up,
                        "rigify_type": None, "rigify_parameters": {}})
    return out


def nearest_rotation(m):
    """The orthonormal matrix nearest the 3x3 `m` (polar decomposition by SVD)."""
    u, _, vt = np.linalg.svd(np.asarray(m, dtype=float)[:3, :3])
    r = u @ vt
    if np.linalg.det(r) < 0:  # a mirror is not a rotation: flip the weakest axis
        u[:, -1] = -u[:, -1]
        r = u @ vt
    return r


def quaternion(r):
    """[w, x, y, z] of the rotation matrix r (w >= 0)."""
    t = np.trace(r)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def _angle(q):
    return 2 * math.atan2(float(np.linalg.norm(q[1:])), float(abs(q[0])))


def _clean(q):
    # Twelve decimals: far below any voxel's worth, and files that do not change from float noise.
    return [round(float(x), 12) + 0.0 for x in q]


def pose_from_deformations(joints, deformations):
    """The voxrig pose dict for the bones' armature-space deformations.

    `deformations` maps each joint name to its bone's 4x4 D (any array-like). Returns
    {"format": "voxrig-pose", "rotations": [...], "root_translation": [...]} with one rotation
    per turned bone: {"joint": parent, "child": name, "quaternion": [w, x, y, z]}, and
    {"joint": root, "quaternion": ...} for a turned root."""
    D = {name: np.asarray(m, dtype=float).reshape(4, 4) for name, m in deformations.items()}
    rotations = []
    root_t = np.zeros(3)
    for index, j in enumerate(joints):
        name, parent = j["name"], j["parent"]
        if parent is None:
            r = nearest_rotation(D[name])
            q = quaternion(r)
            if _angle(q) >= ANGLE_EPS:
                rotations.append({"joint": name, "quaternion": _clean(q)})
            if index == 0:  # voxrig moves the first root only (the others turn in place)
                p = np.asarray(j["world"], dtype=float)
                root_t = D[name][:3, :3] @ p + D[name][:3, 3] - p
        else:
            rel = np.linalg.inv(D[parent]) @ D[name]
            q = quaternion(nearest_rotation(rel))
            if _angle(q) >= ANGLE_EPS:
                rotations.append({"joint": parent, "child": name, "quaternion": _clean(q)})
    pose = {"format": "voxrig-pose", "rotations": rotations}
    if float(np.linalg.norm(root_t)) >= MOVE_EPS:
        pose["root_translation"] = [round(float(x), 9) + 0.0 for x in root_t]
    return pose


def rest_mismatch(layout, heads, tails):
    """The first bone whose rest head or tail (dicts name -> xyz, mm) is not where the rig puts
    it, as (name, distance mm), or None."""
    for b in layout:
        if not b.get("build", True):
            continue
        d = max(float(np.linalg.norm(np.asarray(heads[b["name"]]) - b["head"])),
                float(np.linalg.norm(np.asarray(tails[b["name"]]) - b["tail"])))
        if d > REST_TOLERANCE * max(1.0, float(np.abs(b["head"]).max()) / 100):
            return b["name"], d
    return None
