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
