"""How an imported scan looks: its material (transfer functions over the grey values, a colour
per label), the cut plane, and the label colours a map brings with it.

The Volume's material is one node tree, the same for Cycles and EEVEE, with nodes named
``voxrig_*`` so the panel can find them again:

  density grid (Principled Volume's density attribute) x Density, where
  Density = density scale x cut x transfer function's alpha
  grey:   Attribute "grey" -> Map Range (window low..high, clamped) -> Color Ramp -> Color, Alpha
  labels: Attributes "label_r", "label_g", "label_b" -> Combine RGB -> Color (the colours are
          written per voxel with the grids: an interpolating renderer blends two neighbours'
          colours at a border, never a third label's)
  cut:    Texture Coordinate (object = the cut plane) -> Z < 0: the half on the plane's normal
          side (its local +z) is not drawn.

No bpy at import time beyond what materials need; NumPy only for the percentiles and palettes.
"""

import colorsys
import math
import os
import shlex

import numpy as np

#: Transfer-function presets: (label, window or None for percentiles (lo, hi), ramp stops
#: [(position, (r, g, b, alpha))]). CT windows are Hounsfield units; MRI and the percentile
#: window come from the scan's own values inside the object.
PRESETS = {
    "CT_BONE": ("CT bone", (200.0, 1600.0), [
        (0.0, (0.78, 0.52, 0.38, 0.0)), (0.12, (0.90, 0.76, 0.62, 0.3)), (0.5, (0.96, 0.92, 0.84, 0.8)),
        (1.0, (1.0, 1.0, 0.97, 1.0))]),
    "CT_SOFT": ("CT soft tissue", (-160.0, 240.0), [
        (0.0, (0.35, 0.08, 0.06, 0.0)), (0.45, (0.80, 0.38, 0.30, 0.35)), (0.75, (0.95, 0.70, 0.58, 0.7)),
        (1.0, (1.0, 0.93, 0.86, 1.0))]),
    "MRI_BRAIN": ("MRI brain", None, [
        (0.0, (0.05, 0.05, 0.07, 0.0)), (0.35, (0.45, 0.42, 0.44, 0.45)), (0.7, (0.80, 0.78, 0.76, 0.8)),
        (1.0, (0.98, 0.96, 0.92, 1.0))]),
    "PERCENTILE": ("1st-99th percentile", None, [(0.0, (0.0, 0.0, 0.0, 0.05)), (1.0, (1.0, 1.0, 1.0, 1.0))]),
}
#: The percentiles (of the grey values inside the object) that window each data-driven preset.
PERCENTILE_WINDOWS = {"MRI_BRAIN": (5.0, 99.5), "PERCENTILE": (1.0, 99.0)}
PRESET_ITEMS = [(k, v[0], f"window {v[1][0]:g} to {v[1][1]:g}" if v[1] else
                 "window from the scan's {:g}th to {:g}th percentile".format(*PERCENTILE_WINDOWS[k]))
                for k, v in PRESETS.items()]


def percentiles(values, mask):
    """{p: value} of the grey values inside `mask` (NumPy arrays) for every percentile a preset uses."""
    inside = np.asarray(values)[np.asarray(mask) != 0]
    ps = sorted({p for w in PERCENTILE_WINDOWS.values() for p in w})
    if inside.size == 0:
        return {p: 0.0 for p in ps}
    return dict(zip(ps, (float(v) for v in np.percentile(inside, ps))))


def default_preset(values, threshold):
    """CT bone for a CT (air below -500 HU) thresholded for bone, CT soft tissue below that,
    the percentile window otherwise."""
    lo = float(np.min(values)) if np.size(values) else 0.0
    if lo <= -500:
        return "CT_BONE" if threshold is not None and threshold >= 150 else "CT_SOFT"
    return "PERCENTILE"


def preset_window(preset, pct):
    """The (low, high) window of a preset, from its HU window or the scan's percentiles."""
    label, window, _ = PRESETS[preset]
    if window is not None:
        return window
    a, b = PERCENTILE_WINDOWS[preset]
    lo, hi = pct.get(a, 0.0), pct.get(b, 1.0)
    return (lo, hi if hi > lo else lo + 1.0)


# ---- labels ---------------------------------------------------------------------------------

def palette(n):
    """n distinct colours (golden-angle hues), RGB in 0..1."""
    out = []
    for i in range(n):
        h = (i * 0.381966) % 1.0
        s = 0.55 + 0.3 * ((i // 7) % 2)
        v = 0.95 - 0.2 * ((i // 3) % 2)
        out.append(colorsys.hsv_to_rgb(h, s, v))
    return out


def label_table_paths(scan_path):
    """Where a label map's own colour table may lie: beside it, with its stem and .lut or .txt."""
    base = scan_path
    for ext in (".nii.gz", ".nii", ".nrrd", ".nhdr", ".mha", ".mhd", ".vdb", ".tif", ".tiff", ".raw"):
        if base.lower().endswith(ext):
            base = base[: -len(ext)]
            break
    return [base + ".lut", base + ".txt", base + "_labels.txt"]


def read_label_table(path):
    """{label: (name, (r, g, b))} from an ITK-SNAP label description (`IDX R G B A VIS MSH
    "NAME"`), a FreeSurfer or 3D Slicer colour table (`IDX NAME R G B A`); colours 0..255.
    Lines that fit neither are skipped."""
    table = {}
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            try:
                tok = shlex.split(line)
            except ValueError:
                continue
            if len(tok) < 4 or not tok[0].lstrip("-").isdigit():
                continue

            def ints(ts):
                try:
                    return [int(float(t)) for t in ts]
                except ValueError:
                    return None
            rgb = ints(tok[1:4])
            if rgb is not None:  # ITK-SNAP: colour first, the name last
                name = tok[-1] if len(tok) >= 8 else f"label {tok[0]}"
            else:
                rgb = ints(tok[2:5]) if len(tok) >= 5 else None
                name = tok[1]
            if rgb is None or not all(0 <= c <= 255 for c in rgb):
                continue
            table[int(tok[0])] = (name, tuple(c / 255.0 for c in rgb))
    return table


def label_colours(values, scan_path):
    """(names, colours, table file or "") for the label values (sorted, 0 excluded): the map's
    own table where one lies beside it, a palette for the rest."""
    table, used = {}, ""
    for p in label_table_paths(scan_path):
        if os.path.isfile(p):
            try:
                table = read_label_table(p)
            except OSError:
                table = {}
            if table:
                used = p
                break
    pal = palette(len(values))
    names, colours = [], []
    for i, v in enumerate(values):
        name, rgb = table.get(int(v), (f"label {int(v)}", pal[i]))
        names.append(name)
        colours.append(tuple(rgb))
    return names, colours, used


# ---- the material -------------------------------------------------------------------------

def _node(nodes, kind, name, location):
    n = nodes.new(kind)
    n.name = n.label = name
    n.location = location
    return n


def build_material(bpy, name, kind):
    """A new material for a scan of `kind` ("mask", "grey" or "labels")."""
    mat = bpy.data.materials.new(name + "_voxrig")
    mat.use_nodes = True
    nt = mat.node_tree
    nodes, links = nt.nodes, nt.links
    for n in list(nodes):
        if n.type != "OUTPUT_MATERIAL":
            nodes.remove(n)
    out = nodes.get("Material Output") or nodes.new("ShaderNodeOutputMaterial")
    out.location = (900, 0)
    vol = _node(nodes, "ShaderNodeVolumePrincipled", "voxrig_volume", (600, 0))
    links.new(vol.outputs["Volume"], out.inputs["Volume"])
    vol.inputs["Density Attribute"].default_value = "density"
    scale = _node(nodes, "ShaderNodeValue", "voxrig_scale", (0, -300))
    scale.outputs[0].default_value = 1.0
    # cut: keep = (plane-local z < 0); without a plane the factor is 1 (set_cut).
    coord = _node(nodes, "ShaderNodeTexCoord", "voxrig_cut_coord", (-400, -500))
    sep = _node(nodes, "ShaderNodeSeparateXYZ", "voxrig_cut_sep", (-200, -500))
    keep = _node(nodes, "ShaderNodeMath", "voxrig_cut_keep", (0, -500))
    keep.operation = "LESS_THAN"
    keep.inputs[1].default_value = 0.0
    links.new(coord.outputs["Object"], sep.inputs[0])
    links.new(sep.outputs["Z"], keep.inputs[0])
    cut = _node(nodes, "ShaderNodeMath", "voxrig_cut", (200, -350))
    cut.operation = "MULTIPLY"
    links.new(scale.outputs[0], cut.inputs[0])
    cut.inputs[1].default_value = 1.0
    density = cut.outputs[0]
    if kind == "grey":
        attr = _node(nodes, "ShaderNodeAttribute", "voxrig_grey", (-400, 100))
        attr.attribute_name = "grey"
        window = _node(nodes, "ShaderNodeMapRange", "voxrig_window", (-200, 100))
        window.clamp = True
        ramp = _node(nodes, "ShaderNodeValToRGB", "voxrig_ramp", (50, 100))
        links.new(attr.outputs["Fac"], window.inputs["Value"])
        links.new(window.outputs["Result"], ramp.inputs["Fac"])
        alpha = _node(nodes, "ShaderNodeMath", "voxrig_alpha", (400, -200))
        alpha.operation = "MULTIPLY"
        links.new(cut.outputs[0], alpha.inputs[0])
        links.new(ramp.outputs["Alpha"], alpha.inputs[1])
        links.new(ramp.outputs["Color"], vol.inputs["Color"])
        density = alpha.outputs[0]
    elif kind == "labels":
        comb = _node(nodes, "ShaderNodeCombineRGB", "voxrig_label_rgb", (300, 150))
        for i, c in enumerate("rgb"):
            a = _node(nodes, "ShaderNodeAttribute", f"voxrig_label_{c}", (0, 300 - 150 * i))
            a.attribute_name = f"label_{c}"
            links.new(a.outputs["Fac"], comb.inputs[i])
        links.new(comb.outputs[0], vol.inputs["Color"])
    else:
        vol.inputs["Color"].default_value = (0.85, 0.62, 0.42, 1.0)
    links.new(density, vol.inputs["Density"])
    return mat


def nodes_of(mat):
    return mat.node_tree.nodes if mat is not None and mat.node_tree is not None else {}


def set_window(mat, lo, hi):
    w = nodes_of(mat).get("voxrig_window")
    if w is not None:
        w.inputs["From Min"].default_value = float(lo)
        w.inputs["From Max"].default_value = float(hi) if hi > lo else float(lo) + 1e-6


def set_ramp(mat, stops):
    ramp = nodes_of(mat).get("voxrig_ramp")
    if ramp is None:
        return
    cr = ramp.color_ramp
    while len(cr.elements) > 1:
        cr.elements.remove(cr.elements[-1])
    cr.elements[0].position = stops[0][0]
    cr.elements[0].color = stops[0][1]
    for pos, rgba in stops[1:]:
        e = cr.elements.new(pos)
        e.color = rgba


def set_density(mat, scale):
    n = nodes_of(mat).get("voxrig_scale")
    if n is not None:
        n.outputs[0].default_value = float(scale)


def set_cut(mat, plane):
    """Cuts the volume by `plane` (an object; its local +z side is not drawn), or removes the cut
    (None)."""
    nodes = nodes_of(mat)
    coord, keep, cut = nodes.get("voxrig_cut_coord"), nodes.get("voxrig_cut_keep"), nodes.get("voxrig_cut")
    if coord is None or keep is None or cut is None:
        return
    links = mat.node_tree.links
    for link in list(cut.inputs[1].links):
        links.remove(link)
    coord.object = plane
    if plane is not None:
        links.new(keep.outputs[0], cut.inputs[1])
    else:
        cut.inputs[1].default_value = 1.0


def cut_plane_size(shape, spacing):
    """The side of a cut plane that covers a scan of `shape` (z, y, x) and `spacing` (x, y, z)."""
    return float(math.sqrt(sum((n * s) ** 2 for n, s in zip(shape[::-1], spacing))))
