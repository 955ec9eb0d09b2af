#!/usr/bin/env python3
"""Template rigs on characters fleshed out from Rigify's metarigs (characters.py): the right
template, the major joints near the metarig's, the names; shapes that fit no template keep the
geometric rig with a reason, and a template forced on them fails in one line.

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
        if "error" in r:
            check(tag + " rigs", False, r["error"])
            continue
        check(tag + ": auto picks " + templ, r["template"] == templ, str(r["template"]) + " " + str(r["note"]))
        check(tag + f": at least {within} major joints within 5 %", r["within5"] >= within, json.dumps(r["errors"]))
        check(tag + f": mean error at most {mean} %", r["mean"] is not None and r["mean"] <= mean, str(r["mean"]))
        if templ == "humanoid":
            missing = [n for n in HUMANOID if r["errors"].get(n) is None]
            check(tag + ": every humanoid joint is named", not missing, str(missing))
    # The left side is the character's own left: .L joints of the A-pose human lie at +x
    # (Blender's frame: the metarig faces -y).
    rig = work / "human_A.rig.json"
    js = json.loads(subprocess.run([voxrig, "joints", str(rig), "--json"], capture_output=True, text=True,
                                   check=True).stdout)["joints"]
    at = {j["name"]: j["world"] for j in js}
    check(".L is the character's left", at["wrist.L"][0] > at["wrist.R"][0] and at["knee.L"][0] > at["knee.R"][0])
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
    print(f"rig_templates: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
