#!/usr/bin/env python3
"""Template rigs on characters fleshed out from Rigify's metarigs (tests/rig/characters.py):
per-joint error against the metarig, the seconds `voxrig rig` takes, and the Dice of a strong
pose retargeted from a BVH onto the scan against the same body posed by rigid bone skinning,
the same per frame of a wolf's run, and the fingers of --detail hands against the metarig's.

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

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "rig"))
import characters  # noqa: E402
import eval_template  # noqa: E402
import poses  # noqa: E402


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
    case = poses.strong_pose_case(V, work, a.voxel)
    info = json.loads(run([V, "pose", str(case["rig"]), "--anim", str(case["clip"]), "--frame", "0", "--blend",
                           "-o", str(work / "posed.json"), "--volume", str(work / "posed.nrrd"), "--json", "-q"]))
    dice = json.loads(run([V, "compare", str(case["truth"]), str(work / "posed.nrrd"), "--json"]))["dice"]
    run([V, "reconstruct", str(case["rig"]), "-o", str(work / "rest_rebuilt.nrrd"), "-q"])
    rest = json.loads(run([V, "compare", str(case["truth"]), str(work / "rest_rebuilt.nrrd"), "--json"]))["dice"]
    at_rest = json.loads(run([V, "compare", str(case["rest"]), str(work / "rest_rebuilt.nrrd"), "--json"]))["dice"]
    print()
    print(f"strong pose (arms raised and bent, left knee up), map {info['retarget']['map']}, "
          f"{len(info['retarget']['mapped'])} joints mapped, {len(info['retarget']['skipped'])} skipped")
    print(f"| Dice against the posed body | retargeted regrowth {dice:.3f} | the rest regrowth {rest:.3f} | "
          f"the rig's regrowth at rest against the rest body {at_rest:.3f} |")
    # The wolf's run: a trot on the spot, retargeted frame by frame.
    rw = work / "run"
    rw.mkdir(exist_ok=True)
    case = poses.run_case(V, rw, a.voxel)
    info = json.loads(run([V, "animate", str(case["rig"]), "--anim", str(case["clip"]), "-o", str(rw / "frames"), "--format",
                           "nrrd", "--json", "-q"]))
    frames = sorted((rw / "frames").glob("frame_*.nrrd"))
    dice = [json.loads(run([V, "compare", str(t), str(f), "--json"]))["dice"] for t, f in zip(case["truths"], frames)]
    unposed = [json.loads(run([V, "compare", str(t), str(case["rest"]), "--json"]))["dice"] for t in case["truths"]]
    print()
    print(f"the wolf's run ({len(frames)} frames, a trot on the spot), map {info['retarget']['map']}, "
          f"{len(info['retarget']['mapped'])} joints mapped, {len(info['retarget']['skipped'])} skipped")
    print("| frame | " + " | ".join(str(k) for k in range(len(dice))) + " |")
    print("|---|" + "---|" * len(dice))
    print("| retargeted regrowth | " + " | ".join(f"{d:.3f}" for d in dice) + " |")
    print("| the rest body, unposed | " + " | ".join(f"{d:.3f}" for d in unposed) + " |")
    # Fingers (--detail hands), against the metarig's finger bones, at voxels fine enough to
    # show them and at the bench's own size.
    print()
    print("| human, --detail hands | finger joints found | within 2 % | mean % | rig s |")
    print("|---|---|---|---|---|")
    for pose, vox in (("T", 4.0), ("A", 4.0), ("T", 3.0), ("A", 3.0), ("A", a.voxel)):
        model, truth = characters.build("human", pose=pose, voxel=vox)
        stem = f"hands_{pose}_{vox:g}"
        (work / f"{stem}.json").write_text(json.dumps(model))
        run([V, "model", str(work / f"{stem}.json"), "-o", str(work / f"{stem}.nrrd"), "-q"])
        info = json.loads(run([V, "rig", str(work / f"{stem}.nrrd"), "--detail", "hands", "-o", str(work / f"{stem}.rig.json"),
                               "--json", "-q"]))
        at = {j["name"]: j["world"] for j in json.loads(run([V, "joints", str(work / f"{stem}.rig.json"), "--json"]))["joints"]}
        errs = [100 * math.dist(p, at[n]) / truth["extent_mm"] for n, p in truth["fingers"].items() if n in at]
        mean = f"{sum(errs) / len(errs):.2f}" if errs else "-"
        print(f"| {pose}-pose, {vox:g} mm | {len(errs)} / {len(truth['fingers'])} | {sum(e <= 2 for e in errs)} | {mean} | "
              f"{info['timings']['total']:.3f} |")


if __name__ == "__main__":
    main()
