"""The Blender add-on's pose conversion (python/voxrig_blender/posing.py), outside Blender: bone
deformations built the way Blender composes posed bones give back, through voxrig's own forward
kinematics, joints exactly where the bones put them."""
import importlib.util
import math
import os

import numpy as np
import pytest

import voxrig

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location(
    "voxrig_blender_posing", os.path.join(HERE, "..", "..", "python", "voxrig_blender", "posing.py"))
posing = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(posing)


def _insect_rig():
    mask = np.zeros((48, 40, 64), dtype=bool)
    z, y, x = np.ogrid[:48, :40, :64]
    mask |= ((x - 20) ** 2 / 144 + (y - 20) ** 2 / 64 + (z - 24) ** 2 / 64) <= 1  # body
    for cx in (12, 20, 28):  # three legs down, two arms out
        mask |= ((x - cx) ** 2 + (y - 20) ** 2 <= 4) & (z >= 4) & (z <= 24)
    mask |= ((z - 24) ** 2 + (y - 20) ** 2 <= 4) & (x >= 20) & (x <= 60)
    # Rigid bones (blend=False): a blended rig bends nodes within a ball radius of a joint on
    # purpose, so only a rigid one puts every joint exactly at its bone's tail.
    return voxrig.rig(mask, bones=16, blend=False)


def _random_rotation(rng, max_deg):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    a = math.radians(rng.uniform(-max_deg, max_deg))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k


def _about(r, p):
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = p - r @ p
    return m


def _blender_deformations(joints, layout, rng, max_deg, move):
    """D per bone as Blender composes them: a child turns about its head in its parent's frame."""
    by = {b["name"]: b for b in layout}
    D = {}
    for j in joints:
        b = by[j["name"]]
        r = _random_rotation(rng, max_deg)
        local = _about(r, b["head"])
        if b["parent"] is None:
            local[:3, 3] += move if j is joints[0] else 0
            D[j["name"]] = local
        else:
            D[j["name"]] = D[b["parent"]] @ local
    return D


@pytest.mark.parametrize("seed", range(6))
def test_random_poses_put_the_joints_where_the_bones_are(seed):
    tree = _insect_rig()
    joints = tree.joints()
    layout = posing.bone_layout(joints)
    rng = np.random.default_rng(seed)
    move = rng.normal(size=3) * 5
    D = _blender_deformations(joints, layout, rng, 70, move)
    pose = posing.pose_from_deformations(joints, D)
    posed = tree.pose(pose)
    world = posed.nodes["world"]
    for j, b in zip(joints, layout):
        point = b["head"] if b["parent"] is None else b["tail"]
        want = D[j["name"]][:3, :3] @ point + D[j["name"]][:3, 3]
        assert np.abs(world[j["node"]] - want).max() < 1e-6, (j["name"], world[j["node"]], want)


def test_float32_matrices_still_place_the_joints():
    tree = _insect_rig()
    joints = tree.joints()
    layout = posing.bone_layout(joints)
    D = _blender_deformations(joints, layout, np.random.default_rng(7), 45, np.zeros(3))
    D32 = {k: v.astype(np.float32) for k, v in D.items()}
    posed = tree.pose(posing.pose_from_deformations(joints, D32)).nodes["world"]
    for j, b in zip(joints, layout):
        point = b["head"] if b["parent"] is None else b["tail"]
        want = D[j["name"]][:3, :3] @ point + D[j["name"]][:3, 3]
        assert np.abs(posed[j["node"]] - want).max() < 1e-3


def test_the_rest_pose_is_no_rotation_at_all():
    tree = _insect_rig()
    joints = tree.joints()
    noisy = {j["name"]: (np.eye(4) + np.float32(1e-7) * np.ones((4, 4))).astype(np.float32) for j in joints}
    pose = posing.pose_from_deformations(joints, noisy)
    assert pose["rotations"] == [] and "root_translation" not in pose
    assert np.array_equal(tree.pose(pose).regrow().array, tree.regrow().array)


def test_layout_bones_connect_below_the_root_and_have_length():
    joints = _insect_rig().joints()
    layout = posing.bone_layout(joints)
    by = {b["name"]: b for b in layout}
    assert layout[0]["parent"] is None and layout[0]["name"] == "root"
    for b in layout[1:]:
        assert np.linalg.norm(b["tail"] - b["head"]) > 0.5
        assert b["connect"] == (by[b["parent"]]["parent"] is not None)
        if b["connect"]:
            assert np.array_equal(b["head"], by[b["parent"]]["tail"])


def test_quaternion_of_a_half_turn_and_a_mirror():
    r = np.diag([1.0, -1.0, -1.0])  # 180 degrees about x: w = 0, the other branches of the formula
    q = posing.quaternion(r)
    assert np.allclose(np.abs(q), [0, 1, 0, 0])
    mirror = np.diag([1.0, 1.0, -1.0])
    assert np.linalg.det(posing.nearest_rotation(mirror)) > 0
