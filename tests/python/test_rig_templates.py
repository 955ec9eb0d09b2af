"""The Python module's template rigs and retargeting: the same library calls as voxrig rig
--template and voxrig animate --anim clip.bvh."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import voxrig

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "rig"))
import characters  # noqa: E402

CLI = os.environ.get("VOXRIG_CLI", "voxrig")


@pytest.fixture(scope="module")
def human(tmp_path_factory):
    d = tmp_path_factory.mktemp("human")
    model, truth = characters.build("human", pose="A", voxel=10.0)
    (d / "model.json").write_text(json.dumps(model))
    subprocess.run([CLI, "model", str(d / "model.json"), "-o", str(d / "human.nrrd"), "-q"], check=True)
    subprocess.run([CLI, "generate", "walk", "-o", str(d / "walk.bvh"), "-q"], check=True)
    return d, voxrig.read(d / "human.nrrd"), truth


def test_rig_with_the_humanoid_template_names_its_joints(human):
    _, vol, truth = human
    rig = voxrig.rig(vol, template="humanoid")
    names = {j["name"] for j in rig.joints()}
    assert set(truth["joints"]) <= names
    auto = voxrig.rig(vol)
    assert {j["name"] for j in auto.joints()} == names
    assert "knee.L" not in {j["name"] for j in voxrig.rig(vol, template="none").joints()}


def test_detail_hands_names_the_fingers_as_the_cli_does(tmp_path):
    model, truth = characters.build("human", pose="T", voxel=3.5)
    (tmp_path / "model.json").write_text(json.dumps(model))
    subprocess.run([CLI, "model", str(tmp_path / "model.json"), "-o", str(tmp_path / "h.nrrd"), "-q"], check=True)
    vol = voxrig.read(tmp_path / "h.nrrd")
    rig = voxrig.rig(vol, detail="hands")
    names = {j["name"] for j in rig.joints()}
    assert set(truth["fingers"]) <= names
    assert not any(n.startswith("thumb") for n in (j["name"] for j in voxrig.rig(vol).joints()))
    subprocess.run([CLI, "rig", str(tmp_path / "h.nrrd"), "--detail", "hands", "-o", str(tmp_path / "r.json"), "-q"], check=True)
    cli = {j["name"]: j["world"] for j in json.loads(subprocess.run(
        [CLI, "joints", str(tmp_path / "r.json"), "--json"], capture_output=True, text=True, check=True).stdout)["joints"]}
    ours = {j["name"]: j["world"] for j in rig.joints()}
    assert all(np.allclose(ours[n], cli[n]) for n in truth["fingers"])
    with pytest.raises(voxrig.InvalidArgument, match="detail"):
        voxrig.rig(vol, detail="toes")


def test_a_template_that_cannot_fit_raises(human):
    ball = np.zeros((40, 40, 40), np.uint8)
    ball[8:32, 8:32, 8:32] = 1
    with pytest.raises(voxrig.InvalidData, match="humanoid"):
        voxrig.rig(ball, template="humanoid")
    with pytest.raises(voxrig.InvalidArgument):
        voxrig.rig(ball, template="biped")


def test_a_clip_read_once_retargets_by_name(human):
    d, vol, _ = human
    clip = voxrig.read_clip(d / "walk.bvh")
    assert clip.frames == 48 and "mixamorig:Hips" in clip.names
    rig = voxrig.rig(vol, template="humanoid")
    c = rig.retarget(clip)
    assert c.map == "mixamo" and c.frames == 48
    assert sorted(c.skipped) == ["mixamorig:LeftHandIndex1", "mixamorig:RightHandIndex1"]
    assert c.mapped["mixamorig:LeftForeArm"] == "elbow.L"
    posed = c.tree(6)
    assert len(posed.nodes) == len(rig.nodes)
    only_hips = rig.retarget(clip, map={"mixamorig:Hips": "pelvis"})
    assert only_hips.map == "--map" and len(only_hips.skipped) == 23
    with pytest.raises(voxrig.InvalidData, match="thigh_left"):
        rig.retarget(clip, map={"mixamorig:LeftUpLeg": "thigh_left"})


def test_bone_names_follow_rigify_and_mixamo(human):
    _, vol, _ = human
    rig = voxrig.rig(vol, template="humanoid")
    joints = [j["name"] for j in rig.joints()]
    rigify = dict(zip(joints, rig.bone_names()))
    assert rigify["pelvis"] == "root" and rigify["wrist.L"] == "forearm.L" and rigify["hand.L.tip"] == "hand.L"
    assert rigify["ankle.R"] == "shin.R" and rigify["head.tip"] == "spine.006"
    mixamo = dict(zip(joints, rig.bone_names("mixamo")))
    assert mixamo["pelvis"] == "mixamorig:Hips" and mixamo["wrist.L"] == "mixamorig:LeftForeArm"
    assert mixamo["hand.R.tip"] == "mixamorig:RightHand"
    plain = voxrig.rig(vol, template="none")
    assert plain.bone_names() == [j["name"] for j in plain.joints()]
    with pytest.raises(voxrig.InvalidArgument):
        plain.bone_names("mixamo")
    with pytest.raises(voxrig.InvalidArgument):
        rig.bone_names("maya")


def test_a_loaded_clips_bone_matrices_pose_the_tree(human):
    d, vol, _ = human
    rig = voxrig.rig(vol, template="humanoid", blend=False)  # rigid: every node rides its own bone
    clip = rig.load_clip(d / "walk.bvh")
    assert clip.joint_names == [j["name"] for j in rig.joints()]
    f = clip.frames // 3
    M = clip.bone_matrices(f)
    assert M.shape == (len(clip.joint_names), 4, 4)
    posed = clip.tree(f).nodes["world"]
    rest = {j["name"]: j for j in rig.joints()}
    for i, name in enumerate(clip.joint_names):
        node = rest[name]["node"]
        want = M[i, :3, :3] @ np.asarray(rest[name]["world"]) + M[i, :3, 3]
        assert np.abs(posed[node] - want).max() < 1e-6, name
    with pytest.raises(voxrig.InvalidArgument):
        clip.bone_matrices(clip.frames)


def test_rigify_layout_poses_round_trip(human):
    """The Blender add-on's metarig layout (posing.py): bones composed as Blender composes them,
    read back, pose every joint where its bone puts it, root included (the trunk bone carries it)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        "voxrig_blender_posing", pathlib.Path(__file__).resolve().parent.parent.parent / "python" / "voxrig_blender" / "posing.py")
    posing = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(posing)
    _, vol, _ = human
    rig = voxrig.rig(vol, template="humanoid", blend=False)
    joints = rig.joints()
    assert rig.template == "humanoid" and voxrig.rig(vol, template="none").template == "none"
    layout = posing.rigify_layout(joints, rig.bone_names(), "humanoid")
    built = [b for b in layout if b["build"]]
    names = [b["name"] for b in built]
    assert len(set(names)) == len(names) and "root" not in names and {"heel.02.L", "heel.02.R"} <= set(names)
    by = {b["name"]: b for b in built}
    for b in built:  # a connected bone starts where its parent ends; typed bones start chains
        if b["connect"]:
            assert np.allclose(b["head"], by[b["parent"]]["tail"])
        if b["rigify_type"]:
            assert not b["connect"]
        y = (b["tail"] - b["head"]) / np.linalg.norm(b["tail"] - b["head"])
        assert abs(float(np.dot(b["z_axis"], y))) < 1e-9  # a roll, across the bone
    up, front, left = posing.body_frame(joints, "humanoid")
    at = {j["name"]: np.asarray(j["world"]) for j in joints}
    assert np.dot(at["head"] - at["pelvis"], up) > 0 and np.dot(at["wrist.L"] - at["wrist.R"], left) > 0
    # Rigify bends the arm about the bone's x axis: the elbow turns the forearm to the front.
    fa = by["forearm.L"]
    x = np.cross((fa["tail"] - fa["head"]) / np.linalg.norm(fa["tail"] - fa["head"]), fa["z_axis"])
    assert np.dot(np.cross(x, fa["tail"] - fa["head"]), front) > 0
    rng = np.random.default_rng(3)
    D = {}
    order, done = [], set()  # parents first
    while len(order) < len(built):
        ready = [b for b in built if b["name"] not in done and (b["parent"] is None or b["parent"] in done)]
        order += ready
        done |= {b["name"] for b in ready}
    for b in order:  # Blender: a bone's deformation is its parent's times its own turn about its head
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        ang = np.radians(rng.uniform(-50, 50))
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        r = np.eye(3) + np.sin(ang) * k + (1 - np.cos(ang)) * k @ k
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = r, b["head"] - r @ b["head"]
        if b["parent"] is None:
            m[:3, 3] += [3.0, -2.0, 5.0]
        D[b["name"]] = (D[b["parent"]] @ m) if b["parent"] else m
    deform = {b["joint"]: D[b["name"]] for b in layout if b["joint"] is not None}
    posed = rig.pose(posing.pose_from_deformations(joints, deform)).nodes["world"]
    for b in built:
        if b["joint"] is None:
            continue
        j = next(j for j in joints if j["name"] == b["joint"])
        want = D[b["name"]][:3, :3] @ b["tail"] + D[b["name"]][:3, 3]
        assert np.abs(posed[j["node"]] - want).max() < 1e-6, b["name"]


def test_a_quadrupeds_bones_are_named_after_the_wolf_not_the_human(tmp_path):
    # Both templates have knees, elbows and a head.tip; the quadruped's bones once got the human's
    # segment names (its front shin "forearm.L").
    model, _ = characters.build("wolf", voxel=10.0)
    (tmp_path / "wolf.json").write_text(json.dumps(model))
    subprocess.run([CLI, "model", str(tmp_path / "wolf.json"), "-o", str(tmp_path / "wolf.nrrd"), "-q"], check=True)
    rig = voxrig.rig(voxrig.read(tmp_path / "wolf.nrrd"), template="quadruped")
    names = dict(zip((j["name"] for j in rig.joints()), rig.bone_names()))
    assert rig.template == "quadruped"
    assert names["elbow.L"] == "front_thigh.L" and names["wrist.R"] == "front_shin.R"
    assert names["front_toe.L.tip"] == "front_toe.L" and names["knee.L"] == "thigh.L" and names["head.tip"] == "spine.011"
    assert "forearm.L" not in names.values() and "upper_arm.L" not in names.values()
    with pytest.raises(voxrig.InvalidArgument):
        rig.bone_names("mixamo")
