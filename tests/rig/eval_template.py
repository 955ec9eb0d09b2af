#!/usr/bin/env python3
"""Rigs a test character with a template and reports each major joint's error against the truth,
in % of the body's largest extent.

usage: eval_template.py VOXRIG VOLUME TRUTH.json OUT_DIR [--template T] [--json]
"""
import json
import math
import pathlib
import subprocess
import sys


def evaluate(voxrig, volume, truth_path, out_dir, template="auto"):
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rig = out / (pathlib.Path(volume).stem + ".rig.json")
    run = subprocess.run([voxrig, "rig", str(volume), "-o", str(rig), "--template", template, "--json", "--quiet"],
                         capture_output=True, text=True)
    if run.returncode != 0:
        return {"error": run.stderr.strip()}
    summary = json.loads(run.stdout)
    joints = json.loads(subprocess.run([voxrig, "joints", str(rig), "--json"], capture_output=True, text=True,
                                       check=True).stdout)["joints"]
    truth = json.loads(pathlib.Path(truth_path).read_text())
    at = {j["name"]: j["world"] for j in joints}
    ext = truth["extent_mm"]
    errs = {}
    for name, p in truth["joints"].items():
        q = at.get(name)
        errs[name] = None if q is None else 100 * math.dist(p, q) / ext
    found = [e for e in errs.values() if e is not None]
    return {"template": summary.get("template"), "note": summary.get("template_note"), "joints": len(joints),
            "within5": sum(1 for e in found if e <= 5), "major": len(errs),
            "mean": sum(found) / len(found) if found else None, "errors": errs,
            "seconds": summary.get("timings", {}), "summary": summary}


if __name__ == "__main__":
    args = sys.argv[1:]
    tpl = "auto"
    if "--template" in args:
        i = args.index("--template")
        tpl = args[i + 1]
        del args[i:i + 2]
    as_json = "--json" in args
    args = [a for a in args if a != "--json"]
    r = evaluate(args[0], args[1], args[2], args[3], tpl)
    if as_json:
        print(json.dumps(r, indent=1))
    elif "error" in r:
        print("error:", r["error"])
    else:
        print(f"template {r['template']} ({r['note']}), {r['joints']} joints, {r['within5']}/{r['major']} within 5 %, "
              f"mean {r['mean']:.2f} %")
        for k, v in r["errors"].items():
            print(f"  {k:12s} {'missing' if v is None else f'{v:5.2f} %'}")
