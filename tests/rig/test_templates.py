#!/usr/bin/env python3
"""Template rigs on characters fleshed out from Rigify's metarigs (characters.py): the right
template, the major joints near the metarig's, the names; shapes that fit no template keep the
geometric rig with a reason, a template forced on them fails in one line, and noisy scans of the
bodies (voxel speckle, thresholded grey noise) still fit theirs.

usage: test_templates.py VOXRIG WORKDIR
"""
import json
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import characters  # noqa: E402
import eval_template  # noqa: E402
import poses  # noqa: E402

HUMANOID = ["pelvis", "spine", "spine.1", "chest", "neck", "head", "head.tip"] + [
    j + s for s in (".L", ".R") for j in ("clavicle", "shoulder", "elbow", "wrist", "hip", "knee", "ankle", "toe")
] + ["toe.L.tip", "toe.R.tip"]

passed = failed = 0


def check(what, ok, detail=""):
    global passed, failed
    if ok:
        passed += 1
    else:
        failed += 1
        print("FAIL:", what, detail)
    return ok


def check_fit(tag, r, templ, within, mean):
    """The checks of one template fit (eval_template.evaluate's result); False when it did not rig."""
    if "error" in r:
        check(tag + " rigs", False, r["error"])
        return False
    check(tag + ": auto picks " + templ, r["template"] == templ, str(r["template"]) + " " + str(r["note"]))
    check(tag + f": at least {within} major joints within 5 %", r["within5"] >= within, json.dumps(r["errors"]))
    check(tag + f": mean error at most {mean} %", r["mean"] is not None and r["mean"] <= mean, str(r["mean"]))
    return True


def joints_of(voxrig, rig, key="world"):
    """`voxrig joints RIG --json`: each joint's name -> its `key` (world mm, or node)."""
    out = subprocess.run([voxrig, "joints", str(rig), "--json"], capture_output=True, text=True, check=True).stdout
    return {j["name"]: j[key] for j in json.loads(out)["joints"]}


def run_json(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    return (json.loads(r.stdout) if r.returncode == 0 else None), r


def noisy_volume(voxrig, src, out, kind, work, seed=1):
    """`src` with a noisy surface, through raw files (the ASan build has no Python module):
    'flip' flips each voxel of the one-voxel surface band with probability 0.3, 'grey' thresholds
    the mask blurred by a voxel plus Gaussian noise of sigma 0.3 at one half."""
    import numpy as np
    from scipy import ndimage
    info = json.loads(subprocess.run([voxrig, "info", str(src), "--json"], capture_output=True, text=True, check=True).stdout)
    dims, spacing, origin = info["grid"]["dims"], info["grid"]["spacing"], info["grid"]["origin"]
    raw = work / "noisy_in.raw"
    subprocess.run([voxrig, "convert", str(src), "-o", str(raw), "-q"], check=True)
    m = np.fromfile(raw, np.uint8).reshape(dims[2], dims[1], dims[0]) > 0
    rng = np.random.default_rng(seed)
    if kind == "flip":
        band = ndimage.binary_dilation(m) & ~ndimage.binary_erosion(m)
        f = band & (rng.random(m.shape) < 0.3)
        m = m.copy()
        m[f] = ~m[f]
    else:
        m = ndimage.gaussian_filter(m.astype(np.float32), 1.0) + rng.normal(0, 0.3, m.shape) > 0.5
    lab, n = ndimage.label(m, structure=np.ones((3, 3, 3)))
    m = lab == 1 + int(np.argmax(ndimage.sum(m, lab, range(1, n + 1))))
    d = info["grid"]["direction"]
    axes = " ".join("(" + ",".join(repr(d[3 * r + a] * spacing[a]) for r in range(3)) + ")" for a in range(3))
    header = (f"NRRD0004\ntype: unsigned char\ndimension: 3\nspace: left-posterior-superior\n"
              f"sizes: {dims[0]} {dims[1]} {dims[2]}\nspace directions: {axes}\nkinds: domain domain domain\n"
              f"encoding: raw\nspace origin: ({','.join(map(repr, origin))})\n\n")
    out.write_bytes(header.encode() + m.astype(np.uint8).tobytes())


def retargeting(voxrig, work, rig):
    """Clips by name onto the A-pose human's template rig."""
    # Export with Rigify's names, read back through them: the same frames, voxel for voxel.
    anim = work / "anim.json"
    anim.write_text(json.dumps({"format": "voxrig-animation", "fps": 4, "keyframes": [
        {"time": 0, "pose": {"rotations": []}},
        {"time": 0.5, "pose": {"rotations": [{"joint": "elbow.L", "axis": [0, 1, 0], "angle": 60},
                                             {"joint": "knee.R", "axis": [1, 0, 0], "angle": -40},
                                             {"joint": "spine", "axis": [0, 0, 1], "angle": 15}]}}]}))
    clip = work / "clip.bvh"
    subprocess.run([voxrig, "export", str(rig), "--anim", str(anim), "-o", str(clip)], check=True)
    text = clip.read_text()
    check("BVH bones follow Rigify: ROOT root, forearm.L, thigh.R, spine.006",
          "ROOT root" in text and "JOINT forearm.L" in text and "JOINT thigh.R" in text and "JOINT spine.006" in text)
    subprocess.run([voxrig, "animate", str(rig), "--anim", str(anim), "-o", str(work / "fa"), "--format", "nrrd", "-q"],
                   check=True)
    out, r = run_json([voxrig, "animate", str(rig), "--anim", str(clip), "-o", str(work / "fb"), "--format", "nrrd", "--json", "-q"])
    check("the Rigify-named clip is retargeted through the Rigify map",
          out is not None and out["retarget"] and out["retarget"]["map"] == "rigify" and not out["retarget"]["skipped"],
          r.stdout[-400:] + r.stderr)
    cmp, r = run_json([voxrig, "compare", str(work / "fa" / "frame_0003.nrrd"), str(work / "fb" / "frame_0003.nrrd"), "--json"])
    check("the round trip through BVH regrows the same frame", cmp is not None and cmp["dice"] == 1.0, r.stdout[-300:])
    # glb: the same Rigify names on its joint nodes, read back exactly (no retargeting).
    glb = work / "clip.glb"
    subprocess.run([voxrig, "export", str(rig), "--anim", str(anim), "-o", str(glb)], check=True)
    raw = glb.read_bytes()
    nodes = [n.get("name") for n in json.loads(raw[20:20 + int.from_bytes(raw[12:16], "little")])["nodes"]]
    check("glb joint nodes follow Rigify: root, forearm.L, thigh.R, hand.L",
          {"root", "forearm.L", "thigh.R", "hand.L"} <= set(nodes), str(nodes[:12]))
    out, r = run_json([voxrig, "animate", str(rig), "--anim", str(glb), "-o", str(work / "fg"), "--format", "nrrd", "--json", "-q"])
    check("the Rigify-named glb reads back exactly", out is not None and out.get("retarget") is None, r.stdout[-300:] + r.stderr)
    cmp, r = run_json([voxrig, "compare", str(work / "fa" / "frame_0003.nrrd"), str(work / "fg" / "frame_0003.nrrd"), "--json"])
    check("the round trip through glb regrows the same frame", cmp is not None and cmp["dice"] == 1.0, r.stdout[-300:])
    # --names mixamo: the bones under Mixamo's joint names, read back through the Mixamo map.
    mclip = work / "clip_mixamo.bvh"
    subprocess.run([voxrig, "export", str(rig), "--anim", str(anim), "--names", "mixamo", "-o", str(mclip)], check=True)
    text = mclip.read_text()
    check("--names mixamo: ROOT mixamorig:Hips, mixamorig:LeftForeArm, mixamorig:RightUpLeg",
          "ROOT mixamorig:Hips" in text and "JOINT mixamorig:LeftForeArm" in text and "JOINT mixamorig:RightUpLeg" in text)
    out, r = run_json([voxrig, "animate", str(rig), "--anim", str(mclip), "-o", str(work / "fm"), "--format", "nrrd", "--json", "-q"])
    check("the Mixamo-named export is retargeted through the Mixamo map",
          out is not None and out["retarget"] and out["retarget"]["map"] == "mixamo", r.stdout[-300:] + r.stderr)
    cmp, r = run_json([voxrig, "compare", str(work / "fa" / "frame_0003.nrrd"), str(work / "fm" / "frame_0003.nrrd"), "--json"])
    check("the round trip through Mixamo's names regrows the same frame", cmp is not None and cmp["dice"] == 1.0, r.stdout[-300:])
    r = subprocess.run([voxrig, "export", str(work / "insect.rig.json"), "--names", "mixamo", "-o", str(work / "x.bvh")],
                       capture_output=True, text=True)
    check("--names mixamo on a rig without the humanoid template fails in one line", r.returncode != 0 and
          len(r.stderr.strip().splitlines()) == 1 and not (work / "x.bvh").exists(), r.stderr)
    # A Mixamo-named walk: mapped by name, the fingers skipped, the legs swinging in turn.
    walk = work / "walk.bvh"
    subprocess.run([voxrig, "generate", "walk", "-o", str(walk), "-q"], check=True)
    out, r = run_json([voxrig, "pose", str(rig), "--anim", str(walk), "--frame", "6", "-o", str(work / "w6.json"), "--json", "-q"])
    ok = out is not None and out["retarget"] is not None
    check("the walk is retargeted through the Mixamo map", ok and out["retarget"]["map"] == "mixamo" and
          len(out["retarget"]["mapped"]) == 22, r.stdout[-400:] + r.stderr)
    check("the walk's fingers are skipped", ok and sorted(out["retarget"]["skipped"]) ==
          ["mixamorig:LeftHandIndex1", "mixamorig:RightHandIndex1"], str(out and out["retarget"]))
    node = joints_of(voxrig, rig, "node")
    summary = json.loads(subprocess.run([voxrig, "rig", str(work / "human_A.nrrd"), "-o", str(work / "again.json"), "--json", "-q"],
                                        capture_output=True, text=True, check=True).stdout)
    front = summary["frame"]["front"]
    for frame, sign in (("6", 1), ("18", -1)):
        subprocess.run([voxrig, "pose", str(rig), "--anim", str(walk), "--frame", frame, "-o", str(work / "w.json"), "-q"], check=True)
        posed = json.loads((work / "w.json").read_text())
        pos = {n: posed["nodes"][node[n]]["position"] for n in ("ankle.L", "ankle.R")}
        ahead = sum((pos["ankle.L"][i] - pos["ankle.R"][i]) * front[i] for i in range(3)) * 8  # voxels -> mm
        check(f"walk frame {frame}: the {'left' if sign > 0 else 'right'} foot is ahead", sign * ahead > 150, str(ahead))
    # --map: a joint the rig lacks is named; a clip nothing matches names its joints and the maps.
    bad_map = work / "bad_map.json"
    bad_map.write_text(json.dumps({"mixamorig:LeftUpLeg": "thigh_left"}))
    r = subprocess.run([voxrig, "animate", str(rig), "--anim", str(walk), "--map", str(bad_map), "-o", str(work / "fc")],
                       capture_output=True, text=True)
    check("--map naming a joint the rig lacks fails in one line naming it", r.returncode != 0 and
          len(r.stderr.strip().splitlines()) == 1 and "thigh_left" in r.stderr, r.stderr)
    check("nothing written on a bad map", not (work / "fc").exists())
    good_map = work / "map.json"
    good_map.write_text(json.dumps({"mixamorig:LeftUpLeg": "hip.L", "mixamorig:RightUpLeg": "hip.R", "mixamorig:Hips": "pelvis"}))
    out, r = run_json([voxrig, "pose", str(rig), "--anim", str(walk), "--map", str(good_map), "--frame", "6", "-o",
                       str(work / "wm.json"), "--json", "-q"])
    check("--map maps only what it lists", out is not None and out["retarget"]["map"] == "--map" and
          len(out["retarget"]["mapped"]) == 3 and len(out["retarget"]["skipped"]) == 21, r.stdout[-300:] + r.stderr)
    alien = work / "alien.bvh"
    alien.write_text("HIERARCHY\nROOT Base\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                     "  JOINT Tentacle\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
                     "    End Site\n    {\n      OFFSET 0 5 0\n    }\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 0.04\n0 0 0 0 0 0 0 0 0\n")
    r = subprocess.run([voxrig, "animate", str(rig), "--anim", str(alien), "-o", str(work / "fd")], capture_output=True, text=True)
    check("a clip no map matches fails in one line naming its joints and the maps tried", r.returncode != 0 and
          len(r.stderr.strip().splitlines()) == 1 and "Tentacle" in r.stderr and "Mixamo" in r.stderr, r.stderr)
    check("nothing written for an unmatched clip", not (work / "fd").exists())


def strong_pose(voxrig, work):
    """The strong pose (arms raised and bent, the left knee up), a Rigify-named BVH of the
    metarig's own skeleton, retargeted onto the A-pose human's template rig and regrown, against
    the body posed by rigid skinning of its round cones."""
    import math
    sp = work / "strong"
    sp.mkdir(exist_ok=True)
    case = poses.strong_pose_case(voxrig, sp, 8.0)
    out, r = run_json([voxrig, "pose", str(case["rig"]), "--anim", str(case["clip"]), "--frame", "0", "--blend", "-o",
                       str(sp / "posed.json"), "--volume", str(sp / "posed.nrrd"), "--json", "-q"])
    if not check("the strong pose retargets through the Rigify map", out is not None and out["retarget"]["map"] == "rigify",
                 r.stdout[-300:] + r.stderr):
        return
    rest, posed = joints_of(voxrig, case["rig"]), joints_of(voxrig, sp / "posed.json")
    # The clip leaves its shoulder bones (Rigify's clavicle) at rest, so the rig's shoulders
    # stay: the rig's clavicle-to-shoulder bone was turned to the artist's rest direction, which
    # runs from the sternum in front of the chest, and carried each shoulder 60 mm back.
    moved = max(math.dist(rest[n], posed[n]) for n in ("shoulder.L", "shoulder.R"))
    check("the strong pose leaves the shoulders where the clip leaves them (within a voxel)", moved <= 8.0, f"{moved:.1f} mm")
    truth_wrist = [1000 * x for x in case["posed_bones"]["forearm.L"]["tail"]]
    off = math.dist(posed["wrist.L"], truth_wrist)
    check("the strong pose's raised left wrist within 60 mm of the truth's", off <= 60.0, f"{off:.0f} mm")
    cmp, r = run_json([voxrig, "compare", str(case["truth"]), str(sp / "posed.nrrd"), "--json"])
    check("the strong pose regrows with Dice at least 0.82 against the posed body", cmp is not None and cmp["dice"] >= 0.82,
          r.stdout[-300:])


def quadruped_run(voxrig, work):
    """A trot on the spot, a Rigify-named BVH of the wolf metarig's own skeleton, retargeted onto
    the wolf's template rig and regrown frame by frame, against the body posed by rigid skinning.
    The clip's names are the wolf metarig's, whose spine.003 is a tail bone and spine.008 the
    chest's: read through the humanoid's Rigify names, its tail drove the neck and its thighs the
    knees, and every moving frame scored 0.53-0.61, below the unposed body."""
    rc = work / "run"
    rc.mkdir(exist_ok=True)
    case = poses.run_case(voxrig, rc, 10.0)
    out, r = run_json([voxrig, "animate", str(case["rig"]), "--anim", str(case["clip"]), "-o", str(rc / "frames"), "--format",
                       "nrrd", "--json", "-q"])
    if not check("the wolf's run retargets through the wolf metarig's names",
                 out is not None and out["retarget"]["map"] == "rigify_quadruped", r.stdout[-300:] + r.stderr):
        return
    frames = sorted((rc / "frames").glob("frame_*.nrrd"))
    dice = []
    for truth, frame in zip(case["truths"], frames):
        cmp, r = run_json([voxrig, "compare", str(truth), str(frame), "--json"])
        dice.append(cmp["dice"] if cmp else 0.0)
    check("the wolf's run: a regrown volume per frame", len(frames) == len(case["truths"]), str(len(frames)))
    check("the wolf's run regrows every frame with Dice at least 0.78 against the posed body (10 mm)",
          dice and min(dice) >= 0.78, str([round(d, 3) for d in dice]))


def hands(voxrig, work):
    """Fine voxels show the fingers. The A-pose human at 3 mm: its body still fits the humanoid
    (the thumb, reaching 142 mm beyond the hand, had counted as a sixth limb, over half the
    head's 281 mm, and no template fitted), and --detail hands names its fingers within 2 % of
    the metarig's, whose clips of finger bones then read back voxel for voxel."""
    import math
    hd = work / "hands"
    hd.mkdir(exist_ok=True)
    model, truth = characters.build("human", pose="A", voxel=3.0)
    (hd / "model.json").write_text(json.dumps(model))
    (hd / "truth.json").write_text(json.dumps(truth))
    subprocess.run([voxrig, "model", str(hd / "model.json"), "-o", str(hd / "human.nrrd"), "-q"], check=True)
    r = eval_template.evaluate(voxrig, hd / "human.nrrd", hd / "truth.json", hd)
    check_fit("human_A at 3 mm (fingers showing)", r, "humanoid", 23, 3.0)
    out, r = run_json([voxrig, "rig", str(hd / "human.nrrd"), "--detail", "hands", "-o", str(hd / "rig.json"), "--json", "-q"])
    if not check("--detail hands rigs the 3 mm human", out is not None and out["template"] == "humanoid", r.stderr):
        return
    at = joints_of(voxrig, hd / "rig.json")
    err = {n: (100 * math.dist(p, at[n]) / truth["extent_mm"] if n in at else None) for n, p in truth["fingers"].items()}
    missing = [n for n, e in err.items() if e is None]
    check("--detail hands: all 40 finger joints, named as the metarig's fingers", not missing, str(missing))
    near = sum(1 for e in err.values() if e is not None and e <= 2)
    check("--detail hands: at least 36 of 40 finger joints within 2 % of the extent", near >= 36,
          json.dumps({n: e and round(e, 1) for n, e in err.items()}))
    check("--detail hands: the body's bone budget is the body's", out["joints"] > 49, str(out["joints"]))
    # A clip of the fingers, written with Rigify's and with Mixamo's names, reads back exactly.
    anim = hd / "anim.json"
    anim.write_text(json.dumps({"format": "voxrig-animation", "fps": 4, "keyframes": [
        {"time": 0, "pose": {"rotations": []}},
        {"time": 0.5, "pose": {"rotations": [{"joint": "index.L.1", "axis": [0, 1, 0], "angle": 50},
                                             {"joint": "thumb.R.2", "axis": [1, 0, 0], "angle": 40}]}}]}))
    subprocess.run([voxrig, "animate", str(hd / "rig.json"), "--anim", str(anim), "-o", str(hd / "fa"), "--format", "nrrd",
                    "-q"], check=True)
    for names in ("rigify", "mixamo"):
        clip = hd / f"{names}.bvh"
        subprocess.run([voxrig, "export", str(hd / "rig.json"), "--anim", str(anim), "--names", names, "-o", str(clip), "-q"],
                       check=True)
        out, r = run_json([voxrig, "animate", str(hd / "rig.json"), "--anim", str(clip), "-o", str(hd / f"f_{names}"),
                           "--format", "nrrd", "--json", "-q"])
        cmp, _ = run_json([voxrig, "compare", str(hd / "fa" / "frame_0003.nrrd"), str(hd / f"f_{names}" / "frame_0003.nrrd"),
                           "--json"])
        check(f"a finger clip exported with {names}'s names regrows the same frame", cmp is not None and cmp["dice"] == 1.0,
              str(cmp and cmp["dice"]) + r.stderr[-200:])
    # Hands whose fingers touch (at 8 mm) show none: the hand keeps its tip, and the rig is made.
    out, r = run_json([voxrig, "rig", str(work / "human_A.nrrd"), "--detail", "hands", "-o", str(hd / "coarse.json"), "--json",
                       "-q"])
    js = set() if out is None else set(joints_of(voxrig, hd / "coarse.json"))
    check("--detail hands at 8 mm: a humanoid with its hand tips", out is not None and out["template"] == "humanoid" and
          {"hand.L.tip", "hand.R.tip"} <= js, r.stderr)


def main():
    voxrig, work = sys.argv[1], pathlib.Path(sys.argv[2])
    work.mkdir(parents=True, exist_ok=True)
    # (name, build arguments, template, joints within 5 % at least, mean % at most). Measured
    # at 8 mm voxels; the goals are the same at every size.
    cases = [
        ("human_T", dict(name="human", pose="T"), "humanoid", 19, 3.0),
        ("human_A", dict(name="human", pose="A"), "humanoid", 19, 3.0),
        ("human_A_noisy", dict(name="human", pose="A", noise=400, seed=3), "humanoid", 19, 3.0),
        ("human_T_stocky", dict(name="human", pose="T", stocky=1.25), "humanoid", 19, 3.0),
        ("wolf", dict(name="wolf"), "quadruped", 15, 4.0),
    ]
    for tag, kw, templ, within, mean in cases:
        model, truth = characters.build(voxel=8.0, **kw)
        (work / (tag + ".model.json")).write_text(json.dumps(model))
        (work / (tag + ".truth.json")).write_text(json.dumps(truth))
        subprocess.run([voxrig, "model", str(work / (tag + ".model.json")), "-o", str(work / (tag + ".nrrd")), "-q"],
                       check=True)
        r = eval_template.evaluate(voxrig, work / (tag + ".nrrd"), work / (tag + ".truth.json"), work)
        if not check_fit(tag, r, templ, within, mean):
            continue
        if templ == "humanoid":
            missing = [n for n in HUMANOID if r["errors"].get(n) is None]
            check(tag + ": every humanoid joint is named", not missing, str(missing))
            # At 8 mm the T-pose's left elbow was taken where the path turns into the fingers
            # (12.7 %), and a shoulder sat at the trunk's edge, 6.6-7.4 % in from the metarig's.
            arm = {n: r["errors"].get(n) for n in ("shoulder.L", "shoulder.R", "elbow.L", "elbow.R")}
            check(tag + ": the shoulders and elbows within 5 %", all(e is not None and e <= 5 for e in arm.values()),
                  json.dumps(arm))
    # Noisy scans of the same bodies: voxel speckle (the surface band flipped at 0.3) and a
    # thresholded noisy grey (the mask blurred by a voxel, plus noise of sigma 0.3). Before the
    # rig voted the speckle away, no template fitted either: the skeleton's crust of one-voxel
    # balls grew limb-like ends all over the body.
    for tag, base, model_noise, templ, within, mean in (("human_T_speckled", "human_T", "flip", "humanoid", 19, 3.0),
                                                      ("wolf_grey", "wolf", "grey", "quadruped", 15, 4.0)):
        noisy = work / (tag + ".nrrd")
        noisy_volume(voxrig, work / (base + ".nrrd"), noisy, model_noise, work)
        r = eval_template.evaluate(voxrig, noisy, work / (base + ".truth.json"), work)
        if not check_fit(tag, r, templ, within, mean):
            continue
        summary = r["summary"]
        check(tag + ": the rig says it voted", summary["denoised"] and summary["denoise_votes"] >= 1,
              str(summary["surface_noise"]))
    # The left side is the character's own left: .L joints of the A-pose human lie at +x
    # (Blender's frame: the metarig faces -y).
    rig = work / "human_A.rig.json"
    at = joints_of(voxrig, rig)
    check(".L is the character's left", at["wrist.L"][0] > at["wrist.R"][0] and at["knee.L"][0] > at["knee.R"][0])
    # A patient's frame: in a NIfTI file the world is LPS, so .L is at +x whatever way the body
    # faces; the fit's own frame (--frame fit) puts .L on the character's own left. The A-pose
    # human turned to face +y: its own left is at -x.
    model = json.loads((work / "human_A.model.json").read_text())
    g = model["grid"]
    for n in model["nodes"]:
        n["position"][0], n["position"][1] = -n["position"][0], -n["position"][1]
    g["origin"] = [-(g["origin"][0] + (g["dims"][0] - 1) * g["spacing"][0]),
                   -(g["origin"][1] + (g["dims"][1] - 1) * g["spacing"][1]), g["origin"][2]]
    (work / "turned.model.json").write_text(json.dumps(model))
    subprocess.run([voxrig, "model", str(work / "turned.model.json"), "-o", str(work / "turned.nii.gz"), "-q"], check=True)
    for frame, source, sign in (("auto", "lps", 1), ("fit", "fit", -1)):
        out, r = run_json([voxrig, "rig", str(work / "turned.nii.gz"), "-o", str(work / f"turned_{frame}.json"), "--frame",
                           frame, "--json", "-q"])
        ok = out is not None and out["template"] == "humanoid" and out["frame"]["source"] == source
        if ok:
            tj = joints_of(voxrig, work / f"turned_{frame}.json")
            ok = sign * (tj["wrist.L"][0] - tj["wrist.R"][0]) > 0 and sign * (tj["knee.L"][0] - tj["knee.R"][0]) > 0
            ok = ok and sign * out["frame"]["left"][0] > 0.9
        check(f"--frame {frame} on a NIfTI body facing +y: .L at {'+' if sign > 0 else '-'}x, frame source {source}", ok,
              r.stdout[-400:] + r.stderr)
    r = subprocess.run([voxrig, "rig", str(work / "turned.nii.gz"), "-o", str(work / "tf.json"), "--frame", "up"],
                       capture_output=True, text=True)
    check("--frame up fails in one line", r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1 and "--frame" in r.stderr,
          r.stderr)
    # The limbs end in tips past their last joint: the hand and the paw bones (Rigify's arm and
    # paw rigs need them), each at least a few voxels long and farther out than the joint before.
    def dist(a, b):
        return sum((x - y) ** 2 for x, y in zip(at[a], at[b])) ** 0.5
    check("hand tips past the wrists", all(f"hand{s}.tip" in at and dist(f"hand{s}.tip", f"wrist{s}") > 2 * 8.0 and
                                           dist(f"hand{s}.tip", f"shoulder{s}") > dist(f"wrist{s}", f"shoulder{s}")
                                           for s in (".L", ".R")), json.dumps(at))
    wolf = joints_of(voxrig, work / "wolf.rig.json")
    check("paw tips past the toes", all(n in wolf for n in ("front_toe.L.tip", "front_toe.R.tip", "toe.L.tip", "toe.R.tip")),
          str(sorted(wolf)))
    # Shapes no template fits keep the geometric rig, and say why.
    for gen in ("ellipsoid", "insect"):
        vol = work / (gen + ".nrrd")
        subprocess.run([voxrig, "generate", gen, "-o", str(vol), "-q"], check=True)
        run = subprocess.run([voxrig, "rig", str(vol), "-o", str(work / (gen + ".rig.json")), "--json", "-q"],
                             capture_output=True, text=True)
        out = json.loads(run.stdout) if run.returncode == 0 else {}
        check(gen + ": no template, with a reason", out.get("template") == "none" and bool(out.get("template_note")),
              run.stdout[-300:] + run.stderr)
        forced = subprocess.run([voxrig, "rig", str(vol), "-o", str(work / (gen + ".forced.json")), "--template",
                                 "humanoid"], capture_output=True, text=True)
        lines = forced.stderr.strip().splitlines()
        check(gen + ": --template humanoid fails in one line naming the template", forced.returncode != 0 and
              len(lines) == 1 and "humanoid" in lines[0], forced.stderr)
        check(gen + ": nothing written on failure", not (work / (gen + ".forced.json")).exists())
    # A budget below the template's bones keeps the geometric rig (auto) or fails (forced).
    vol = work / "human_A.nrrd"
    run = subprocess.run([voxrig, "rig", str(vol), "-o", str(work / "b4.json"), "--bones", "4", "--json", "-q"],
                         capture_output=True, text=True)
    out = json.loads(run.stdout) if run.returncode == 0 else {}
    check("--bones 4: the geometric rig", out.get("template") == "none" and out.get("bones", 99) <= 4, run.stdout[-300:])
    bad = subprocess.run([voxrig, "rig", str(vol), "-o", str(work / "x.json"), "--template", "biped"],
                         capture_output=True, text=True)
    check("--template biped is refused in one line", bad.returncode != 0 and len(bad.stderr.strip().splitlines()) == 1,
          bad.stderr)
    retargeting(voxrig, work, rig)
    strong_pose(voxrig, work)
    quadruped_run(voxrig, work)
    hands(voxrig, work)
    print(f"rig_templates: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
