"""Checks the add-on zip's blender_manifest.toml against Blender's extension manifest schema
1.0.0 (the fields and rules Blender 4.2+ validates on install), and that it agrees with bl_info.
Usage: check_manifest.py ADDON.zip   (Debian's Blender is 3.4, which ignores the manifest)."""
import ast
import re
import sys
import tomllib
import zipfile

ADDON_TAGS = {"3D View", "Add Curve", "Add Mesh", "Animation", "Bake", "Camera", "Compositing", "Development",
              "Game Engine", "Geometry Nodes", "Grease Pencil", "Import-Export", "Lighting", "Material", "Modeling",
              "Mesh", "Node", "Object", "Paint", "Pipeline", "Physics", "Render", "Rigging", "Scene", "Sculpt",
              "Sequencer", "System", "Text Editor", "Tracking", "User Interface", "UV"}
PERMISSIONS = {"files", "network", "clipboard", "camera", "microphone"}
SEMVER = re.compile(r"^\d+\.\d+\.\d+$")


def short_text(v, limit=64):
    return isinstance(v, str) and 0 < len(v) <= limit and v == v.strip() and v[-1] not in ".!?,;:"


def problems(m, bl_version):
    out = []
    need = {"schema_version": str, "id": str, "version": str, "name": str, "tagline": str, "maintainer": str,
            "type": str, "blender_version_min": str, "license": list}
    for k, t in need.items():
        if not isinstance(m.get(k), t):
            out.append(f"{k}: missing or not a {t.__name__}")
    if out:
        return out
    if m["schema_version"] != "1.0.0":
        out.append("schema_version is not 1.0.0")
    if not (m["id"].isidentifier() and not m["id"].startswith("_") and not m["id"].endswith("_")):
        out.append(f"id {m['id']!r} is not an identifier")
    if not SEMVER.match(m["version"]):
        out.append(f"version {m['version']!r} is not X.Y.Z")
    elif tuple(int(x) for x in m["version"].split(".")) != tuple(bl_version):
        out.append(f"version {m['version']} differs from bl_info's {bl_version}")
    if not short_text(m["tagline"]):
        out.append(f"tagline {m['tagline']!r}: 1-64 characters, no closing punctuation")
    if m["type"] != "add-on":
        out.append(f"type {m['type']!r} is not add-on")
    if not SEMVER.match(m["blender_version_min"]) or tuple(int(x) for x in m["blender_version_min"].split(".")) < (4, 2, 0):
        out.append(f"blender_version_min {m['blender_version_min']!r}: X.Y.Z, 4.2.0 or later")
    if not m["license"] or not all(isinstance(x, str) and x.startswith("SPDX:") and len(x) > 5 for x in m["license"]):
        out.append(f"license {m['license']!r}: a list of SPDX:... identifiers")
    for k, v in m.get("permissions", {}).items():
        if k not in PERMISSIONS or not short_text(v):
            out.append(f"permissions.{k}: a known permission with a reason of 1-64 characters, no closing punctuation")
    for t in m.get("tags", []):
        if t not in ADDON_TAGS:
            out.append(f"tag {t!r} is not one of Blender's add-on tags")
    known = set(need) | {"permissions", "tags", "website", "copyright", "blender_version_max", "platforms", "wheels",
                         "build"}
    out += [f"unknown field {k!r}" for k in m if k not in known]
    return out


def main(path):
    z = zipfile.ZipFile(path)
    names = z.namelist()
    found = [n for n in names if n.endswith("blender_manifest.toml")]
    if len(found) != 1:
        return [f"{len(found)} manifests in the zip"]
    folder = found[0].rsplit("/", 1)[0] + "/" if "/" in found[0] else ""
    if folder + "__init__.py" not in names or len({n.split("/")[0] for n in names}) != 1:
        return ["the manifest must lie beside __init__.py, in the zip's one folder (or at its root)"]
    manifest = tomllib.loads(z.read(found[0]).decode("utf-8"))
    tree = ast.parse(z.read(folder + "__init__.py").decode("utf-8"))
    bl = next(ast.literal_eval(n.value) for n in tree.body
              if isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "bl_info" for t in n.targets))
    return problems(manifest, bl["version"])


if __name__ == "__main__":
    p = main(sys.argv[1])
    for line in p:
        print("manifest:", line)
    sys.exit(1 if p else 0)
