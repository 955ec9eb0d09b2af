"""Blender bones <-> voxrig joints, with NumPy only (no bpy), so it is testable outside Blender.

Layout. Every joint of the rig but the root is the tail of one bone whose head is its parent
joint, and the bone has the joint's name (as ``voxrig joints`` names them). A bone whose parent
joint is not a root is *connected* to its parent bone (its head is the parent's tail). A root
joint gets a bone of its own, from the joint one ball radius up (+z); the bones leaving the root
hang from it, unconnected. Positions are world mm (voxrig's LPS frame), one Blender unit per mm.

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
    """One dict per joint, in the joints' order (parents first): name, head, tail (float64 mm),
    parent (bone name or None) and connect (bool)."""
    by_name = {j["name"]: j for j in joints}
    out = []
    for j in joints:
        w = np.asarray(j["world"], dtype=float)
        parent = j["parent"]
        if parent is None:
            length = max(float(j.get("radius_mm", 1.0)), 1.0)
            out.append({"name": j["name"], "head": w, "tail": w + np.array([0.0, 0.0, length]),
                        "parent": None, "connect": False})
        else:
            p = by_name[parent]
            out.append({"name": j["name"], "head": np.asarray(p["world"], dtype=float), "tail": w,
                        "parent": parent, "connect": p["parent"] is not None})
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
        d = max(float(np.linalg.norm(np.asarray(heads[b["name"]]) - b["head"])),
                float(np.linalg.norm(np.asarray(tails[b["name"]]) - b["tail"])))
        if d > REST_TOLERANCE * max(1.0, float(np.abs(b["head"]).max()) / 100):
            return b["name"], d
    return None
