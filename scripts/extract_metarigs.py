#!/usr/bin/env python3
"""Reads the bone heads, tails and parents of Rigify's metarigs as Blender ships them
(rigify/metarigs/*.py, plain Python that builds the armature bone by bone) and writes them as
JSON, the truth of the rig tests' characters: tests/data/metarigs/<name>.json.

The metarig files are parsed as text (no Blender needed): each bone is an
`arm.edit_bones.new('NAME')` followed by `bone.head[:] = x, y, z`, `bone.tail[:] = ...` and
optionally `bone.parent = arm.edit_bones[bones['PARENT']]`. Blender's frame: +z up, the
character faces -y, its left is +x; metres.

usage: scripts/extract_metarigs.py [RIGIFY_DIR] [OUT_DIR]
"""
import json
import pathlib
import re
import sys

RIGS = {"human": "human.py", "wolf": "Animals/wolf.py", "cat": "Animals/cat.py", "horse": "Animals/horse.py"}


def parse(text):
    bones, cur = [], None
    vec = r"\s*=\s*(-?[\d.]+),\s*(-?[\d.]+),\s*(-?[\d.]+)"
    for line in text.splitlines():
        m = re.match(r"\s*bone = arm\.edit_bones\.new\('([^']+)'\)", line)
        if m:
            cur = {"name": m.group(1), "parent": None}
            bones.append(cur)
            continue
        if cur is None:
            continue
        for key in ("head", "tail"):
            m = re.match(r"\s*bone\." + key + r"(?:\[:\])?" + vec, line)
            if m:
                cur[key] = [float(m.group(i)) for i in (1, 2, 3)]
        m = re.match(r"\s*bone\.parent = arm\.edit_bones\[bones\['([^']+)'\]\]", line)
        if m:
            cur["parent"] = m.group(1)
        if re.match(r"\s*bones\['[^']+'\] = bone\.name", line):
            cur = None
    return [b for b in bones if "head" in b and "tail" in b]


def main():
    src = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "/usr/share/blender/scripts/addons/rigify/metarigs")
    out = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else pathlib.Path(__file__).resolve().parent.parent / "tests/data/metarigs")
    out.mkdir(parents=True, exist_ok=True)
    for name, rel in RIGS.items():
        bones = parse((src / rel).read_text())
        doc = {"source": "Rigify metarig '" + name + "' (Blender " + "3.4, rigify/metarigs/" + rel + ")",
               "frame": "metres; +z up, the character faces -y, its left is +x", "bones": bones}
        (out / (name + ".json")).write_text(json.dumps(doc, indent=1) + "\n")
        print(name, len(bones), "bones")


if __name__ == "__main__":
    main()
