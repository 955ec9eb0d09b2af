"""The add-on's work: import a scan as an armature and a volume, regrow the volume from the
armature's pose, write poses and bakes. Operators and the panel (ui.py) call these.

State. An imported armature object carries its settings in ``obj.voxrig`` (the scan's path and
reader flags, the rig file, the Volume object, the counts), so a saved .blend file reopens with
everything needed. What is expensive to rebuild (the rest tree, the rest grey volume) is cached
in memory per armature and rebuilt from the rig file and the scan when missing.

Files. Each armature has a working folder (``<blend file's folder>/voxrig_<name>/`` once the
.blend file is saved, else a temporary folder): ``rig.json`` (the rig, a voxrig tree file) and
``live_NNNNNN.vdb``, the regrown volume. Each regrowth writes a new file name (Blender reloads a
volume when its path changes) and deletes the previous one.
"""

import json
import os
import shutil
import tempfile
import time

import bpy
import numpy as np

from . import posing
from . import shading


class VoxrigError(Exception):
    """A problem with the user's input, reported in one line in Blender's info area."""


_voxrig = None


def _preference_dir():
    addon = bpy.context.preferences.addons.get(__package__)
    return bpy.path.abspath(addon.preferences.module_dir) if addon and addon.preferences.module_dir else ""


def _recorded_dir():
    """The folder `voxrig blender-addon` recorded in the zip (module_dir.py), if any."""
    try:
        from . import module_dir
    except ImportError:
        return ""
    return module_dir.MODULE_DIR or ""


def voxrig():
    """The voxrig Python module: from the add-on's preference, the folder the zip recorded, or
    Python's own path, in that order."""
    global _voxrig
    if _voxrig is not None:
        return _voxrig
    import importlib
    import sys
    tried = []
    for d in (_preference_dir(), _recorded_dir()):
        if d:
            tried.append(d)
            if os.path.isfile(os.path.join(d, "voxrig", "__init__.py")) and d not in sys.path:
                sys.path.insert(0, d)
    try:
        _voxrig = importlib.import_module("voxrig")
    except ImportError as e:
        where_ = ", ".join(tried) if tried else "Python's path"
        raise VoxrigError(f"the voxrig Python module is not found (looked in {where_}: {e}); set its folder "
                          f"in the add-on's preferences (build/python of a voxrig build, or install it with cmake --install)")
    return _voxrig


# ---- per-armature cache ------------------------------------------------------------------------

class _State:
    def __init__(self):
        self.tree = None       # the rest tree (a rig)
        self.joints = None     # tree.joints()
        self.layout = None     # posing.bone_layout(joints)
        self.rest = None       # the rest grey volume or label map, for grey and label inputs
        self.rest_obj = None   # the rest regrowth the values are sampled within (once per rig)
        self.labels = None     # the label values, sorted (label maps)
        self.shown = None      # the last regrowth (mask, values), for redrawing label colours
        self.preview_sig = None  # the pose last regrown as a preview
        self.signature = None  # the pose last regrown
        self.last_change = 0.0
        self.last_regrow = 0.0
        self.timings = {}


_STATES = {}


def is_voxrig_armature(obj):
    return obj is not None and obj.type == "ARMATURE" and bool(obj.voxrig.rig_file)


def state(obj):
    """The cache of an imported armature, loaded from its rig file (and scan) when missing."""
    s = _STATES.get(obj.voxrig.uid)
    if s is not None and s.tree is not None:
        return s
    vr = voxrig()
    st = obj.voxrig
    if bpy.data.filepath:
        # A saved file keeps its rig beside it (on_save copies it there after the save, so the
        # file itself may still name Blender's session folder).
        kept = _kept_dir(obj)
        if os.path.isfile(os.path.join(kept, "rig.json")) and os.path.abspath(st.workdir) != os.path.abspath(kept):
            st.rig_file, st.workdir = os.path.join(kept, "rig.json"), kept
    if not os.path.isfile(st.rig_file):
        raise VoxrigError(f"'{obj.name}': its rig file '{st.rig_file}' is missing (import the scan again)")
    s = _State()
    s.tree = vr.read_tree(st.rig_file)
    s.joints = s.tree.joints()
    s.layout = layout_of(s.tree, s.joints)
    if st.grey or st.labels:
        s.rest = read_source(st.source, st.series)
    if st.labels:
        s.labels = np.array([int(item.value) for item in st.label_list], dtype=np.int64)
    _STATES[st.uid] = s
    return s


def layout_of(tree, joints):
    """The armature's bones: a Rigify metarig for a template rig, else one bone per joint."""
    kind = tree.template
    return (posing.rigify_layout(joints, tree.bone_names(), kind) if kind in posing.RIGIFY_TYPES
            else posing.bone_layout(joints))


def rigify_available():
    """Whether Rigify is registered (enabling it, with Blender's own add-on switch, if it is not)."""
    if hasattr(bpy.types.PoseBone, "rigify_type"):
        return True
    try:
        import addon_utils
        addon_utils.enable("rigify", default_set=True)
    except Exception as e:  # an add-on's register() may raise anything
        print(f"voxrig: Rigify could not be enabled ({e}); the metarig gets Rigify's names but no rig types")
    return hasattr(bpy.types.PoseBone, "rigify_type")


def pose_source(obj):
    """The armature whose pose the volume follows: the control rig Rigify generated from this
    metarig (Generate Rig) when there is one, else the imported armature itself."""
    rig = getattr(obj.data, "rigify_target_rig", None)
    if rig is not None and rig.type == "ARMATURE" and rig.pose is not None and rig.name in bpy.data.objects:
        return rig
    return obj


def source_bone(src, obj, name):
    """The bone of `src` that carries the imported bone `name`: itself, or in a generated rig its
    deform bone (DEF-, the first segment of a limb's) or else its original (ORG-)."""
    if src is obj:
        return name
    for prefix in ("DEF-", "ORG-"):
        if prefix + name in src.pose.bones:
            return prefix + name
    raise VoxrigError(f"'{src.name}' has no deform bone for '{name}' (DEF-{name} or ORG-{name}): "
                      f"generate the rig again from '{obj.name}'")


def owner_of(obj):
    """The imported armature `obj` is the generated control rig of, or None."""
    if obj is None or obj.type != "ARMATURE":
        return None
    for o in bpy.data.objects:
        if is_voxrig_armature(o) and o is not obj and pose_source(o) is obj:
            return o
    return None


def forget(obj):
    _STATES.pop(obj.voxrig.uid, None)


def read_source(path, series=""):
    vr = voxrig()
    if not path:
        raise VoxrigError("no file given")
    path = bpy.path.abspath(path)
    if not os.path.exists(path):
        raise VoxrigError(f"'{path}' does not exist")
    try:
        return vr.read(path, series=series)
    except vr.Error as e:
        raise VoxrigError(str(e)) from None


def _workdir(name):
    if bpy.data.filepath:
        d = os.path.join(os.path.dirname(bpy.data.filepath), "voxrig_" + bpy.path.clean_name(name))
        os.makedirs(d, exist_ok=True)
        return d
    # Blender's own session folder, removed when Blender quits; saving the .blend file moves the
    # folder beside it (on_save).
    return tempfile.mkdtemp(prefix="voxrig-", dir=bpy.app.tempdir or None)


# ---- import ------------------------------------------------------------------------------------

def import_volume(context, path, *, threshold=None, label=None, series="", thinness=None, metric="chamfer",
                  use_rig=True, bones=48, significance=1.0, template="auto", labels=False):
    """Reads `path`, rigs it and creates the Armature and the Volume objects. Returns the
    armature object. `labels`: a label map whose every label is carried (a 'label' grid and a
    colour each); the object is every non-zero voxel."""
    vr = voxrig()
    t0 = time.perf_counter()
    vol = read_source(path, series)
    values = check_labels(vol, path, threshold, label) if labels else None
    kw = {"thinness": thinness, "metric": metric, "threshold": threshold, "label": label}
    # A DICOM or NIfTI scan's world is the patient's LPS frame: a template's .L is at +x there.
    p, full = path.lower(), bpy.path.abspath(path)
    dicom_dir = os.path.isdir(full) and not any(n.lower().endswith((".tif", ".tiff")) for n in os.listdir(full))
    frame = "lps" if dicom_dir or p.endswith((".nii", ".nii.gz", ".dcm", ".dicom")) else "fit"
    try:
        tree = (vr.rig(vol, bones=bones, significance=significance, template=template, frame=frame, **kw) if use_rig
                else vr.skeleton(vol, **kw))
    except vr.Error as e:
        raise VoxrigError(str(e)) from None
    joints = tree.joints()
    name = bpy.path.display_name_from_filepath(path) or "scan"
    workdir = _workdir(name)
    rig_file = os.path.join(workdir, "rig.json")
    tree.to_json(rig_file)

    arm_data = bpy.data.armatures.new(name + "_rig")
    arm = bpy.data.objects.new(name + "_rig", arm_data)
    context.scene.collection.objects.link(arm)
    arm_data.display_type = "STICK"
    arm.show_in_front = True
    layout = layout_of(tree, joints)
    _build_bones(context, arm, layout)

    grey = threshold is not None and label is None and not labels
    kind = "labels" if labels else "grey" if grey else "mask"
    vol_data = bpy.data.volumes.new(name)
    vol_obj = bpy.data.objects.new(name, vol_data)
    context.scene.collection.objects.link(vol_obj)
    vol_obj.parent = arm  # the armature's object transform carries the volume along
    vol_data.materials.append(shading.build_material(bpy, name, kind))

    st = arm.voxrig
    st.uid = f"{id(arm):x}-{time.time_ns():x}"
    st.source = path
    st.series = series
    st.grey = grey
    st.labels = bool(labels)
    st.rig_file = rig_file
    st.workdir = workdir
    st.volume = vol_obj
    st.object_voxels = int(tree.object_voxels)
    st.joints = len(joints)
    st.metric = tree.metric
    st.thinness = float(tree.thinness)
    s = _State()
    s.tree, s.joints, s.layout = tree, joints, layout
    s.rest = vol if (grey or labels) else None
    _STATES[st.uid] = s
    if labels:
        s.labels = values
        names, colours, table = shading.label_colours(values, bpy.path.abspath(path))
        st.label_table = table
        st.label_list.clear()
        for v, n, c in zip(values, names, colours):
            item = st.label_list.add()
            item.value, item.name, item.color, item.show = str(int(v)), n, c, True
    regrow(arm, force=True)
    if grey:
        mask = s.shown[0].array
        rest_mask = s.rest_obj.array if s.rest_obj is not None else mask
        pct = shading.percentiles(vol.array, rest_mask)
        st.percentiles = json.dumps(pct)
        preset = shading.default_preset(vol.array, threshold)
        st.tf_preset = preset
        # (set here too: an enum's update need not run when the value does not change)
        lo, hi = shading.preset_window(preset, pct)
        shading.set_ramp(material_of(arm), shading.PRESETS[preset][2])
        st.tf_low, st.tf_high = lo, hi
        shading.set_window(material_of(arm), lo, hi)
    _fit_scene(context, tree)
    st.import_ms = (time.perf_counter() - t0) * 1e3
    for o in context.view_layer.objects:
        o.select_set(False)
    arm.select_set(True)
    context.view_layer.objects.active = arm
    return arm


#: Most distinct labels a label map may have here (the panel lists each).
MAX_LABELS = 65535
#: Labels must be exact in the float32 'label' grid.
MAX_LABEL_VALUE = 1 << 24


def check_labels(vol, path, threshold, label):
    """The sorted non-zero label values of a label map, or VoxrigError in one line."""
    if threshold is not None or label is not None:
        raise VoxrigError("labels=True carries every non-zero label: give no threshold or label with it")
    a = vol.array
    if a.dtype.kind == "f":
        if not np.all(np.isfinite(a)) or not np.array_equal(a, np.round(a)):
            raise VoxrigError(f"labels=True: '{os.path.basename(path)}' holds fractional values: it is a grey scan, "
                              f"not a label map (give a threshold instead)")
    values = np.unique(a)
    values = values[values != 0]
    if values.size > MAX_LABELS:
        raise VoxrigError(f"labels=True: '{os.path.basename(path)}' has {values.size:,} distinct values, over "
                          f"{MAX_LABELS:,}: it is a grey scan, not a label map (give a threshold instead)")
    if values.size == 0:
        raise VoxrigError(f"labels=True: '{os.path.basename(path)}' has no non-zero label")
    if values.min() < 0 or values.max() >= MAX_LABEL_VALUE:
        raise VoxrigError(f"labels=True: labels run from {int(values.min())} to {int(values.max())}; the label grid "
                          f"holds 0 to {MAX_LABEL_VALUE - 1:,} exactly")
    return values.astype(np.int64)


def _fit_scene(context, tree):
    """Scans are in mm, one Blender unit each, often hundreds of units across: show lengths in mm
    and reach far enough for them (EEVEE's volumes stop at volumetric_end, 100 units by default;
    the viewport clips at 1000)."""
    scene = context.scene
    extent = float(max(tree.shape) * max(tree.spacing))
    reach = 20.0 * extent
    us = scene.unit_settings
    if us.system == "METRIC" and us.scale_length == 1.0:
        us.scale_length = 0.001
        us.length_unit = "MILLIMETERS"
    scene.eevee.volumetric_end = max(scene.eevee.volumetric_end, reach)
    for area in (context.screen.areas if context.screen else ()):
        for space in area.spaces:
            if space.type == "VIEW_3D":
                space.clip_end = max(space.clip_end, reach)
                space.clip_start = max(space.clip_start, extent * 1e-4)


def _build_bones(context, arm, layout):
    built = [b for b in layout if b["build"]]
    view_layer = context.view_layer
    previous = view_layer.objects.active
    if context.object is not None and context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        eb = arm.data.edit_bones
        for b in built:
            e = eb.new(b["name"])
            e.head = b["head"].tolist()
            e.tail = b["tail"].tolist()
            if "z_axis" in b:
                e.align_roll(b["z_axis"].tolist())
        for b in built:
            if b["parent"] is not None:
                e = eb[b["name"]]
                e.parent = eb[b["parent"]]
                e.use_connect = b["connect"]
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
        view_layer.objects.active = previous if previous is not None else arm
    typed = [b for b in built if b.get("rigify_type")]
    rigify = bool(typed) and rigify_available()
    for b in built:
        pb = arm.pose.bones[b["name"]]
        pb.rotation_mode = "QUATERNION"
        # Bones turn about their joint (voxrig's pose); the root bone alone also moves the body.
        pb.lock_location = (b["parent"] is not None,) * 3
        pb.lock_scale = (True, True, True)
        if rigify and b.get("rigify_type"):
            pb.rigify_type = b["rigify_type"]
            for k, v in b["rigify_parameters"].items():
                if hasattr(pb.rigify_parameters, k):
                    setattr(pb.rigify_parameters, k, v)
    if typed:
        arm.data.display_type = "OCTAHEDRAL"  # as Rigify's own metarigs


# ---- pose --------------------------------------------------------------------------------------

def _pose_bones(obj, depsgraph=None):
    if depsgraph is not None:
        ev = obj.evaluated_get(depsgraph)
        if ev is not None and ev.pose is not None:
            return ev.pose.bones
    return obj.pose.bones


def check_armature(obj, s):
    """Raises VoxrigError when the armature lost a bone of the rig or a bone's rest was edited."""
    bones = obj.data.bones
    missing = [b["name"] for b in s.layout if b["build"] and b["name"] not in bones]
    if missing:
        shown = ", ".join(f"'{m}'" for m in missing[:4]) + (f" and {len(missing) - 4} more" if len(missing) > 4 else "")
        raise VoxrigError(f"'{obj.name}' has lost the rig's bone{'s' if len(missing) > 1 else ''} {shown} "
                          f"(renamed or deleted in Blender): rename them back, or import the scan again")
    heads = {b["name"]: bones[b["name"]].head_local for b in s.layout if b["build"]}
    tails = {b["name"]: bones[b["name"]].tail_local for b in s.layout if b["build"]}
    bad = posing.rest_mismatch(s.layout, heads, tails)
    if bad:
        raise VoxrigError(f"'{obj.name}': bone '{bad[0]}' was moved in edit mode ({bad[1]:.3g} mm off its joint): "
                          f"the rig's rest must stay where the scan's skeleton is (undo, or import again)")


def current_pose(obj, depsgraph=None):
    """The armature's pose as a voxrig pose dict: of the imported armature, or of the control rig
    Rigify generated from it (pose_source), its bones' motion taken into the imported
    armature's space."""
    s = state(obj)
    check_armature(obj, s)
    src = pose_source(obj)
    pbs = _pose_bones(src, depsgraph)
    to_obj = np.eye(4)
    if src is not obj:
        to_obj = np.linalg.inv(np.array(obj.matrix_world, dtype=float)) @ np.array(src.matrix_world, dtype=float)
    D = {}
    for b in s.layout:
        if b["joint"] is None:
            continue
        pb = pbs[source_bone(src, obj, b["name"])]
        d = np.array(pb.matrix, dtype=float) @ np.linalg.inv(np.array(pb.bone.matrix_local, dtype=float))
        D[b["joint"]] = to_obj @ d @ np.linalg.inv(to_obj)
    return posing.pose_from_deformations(s.joints, D)


def signature(obj, depsgraph=None):
    s = _STATES.get(obj.voxrig.uid)
    src = pose_source(obj)
    try:
        names = ([source_bone(src, obj, b["name"]) for b in s.layout if b["build"]] if s and s.layout
                 else [b.name for b in obj.data.bones])
        pbs = _pose_bones(src, depsgraph)
        mats = [pbs[n].matrix for n in names] + [src.matrix_world, obj.matrix_world]
        return np.array(mats, dtype=np.float32).tobytes()
    except (KeyError, VoxrigError):
        return b"renamed"


def write_pose(obj, path):
    pose = current_pose(obj)
    path = bpy.path.abspath(path)
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise VoxrigError(f"cannot write '{path}': its folder does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".voxrig-pose-", dir=d)
    except OSError as e:
        raise VoxrigError(f"cannot write '{path}': {e.strerror}") from None
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(pose, f, indent=1)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return pose


# ---- animation ----------------------------------------------------------------------------------

def load_animation(context, obj, path, map_path=""):
    """Keys the imported armature with a clip: a BVH or glb that voxrig wrote for this rig, or
    any BVH retargeted onto a template rig by its joint names (a Mixamo, CMU or Rigify clip, or
    `map_path`, a JSON {clip joint: rig joint}), as `voxrig animate --anim` reads it. One key per
    frame from the scene's start frame; the scene's fps and end frame follow the clip. Returns
    (frames, retarget info or None)."""
    vr = voxrig()
    s = state(obj)
    check_armature(obj, s)
    src = pose_source(obj)
    if src is not obj:
        raise VoxrigError(f"'{obj.name}' drives its volume through the generated rig '{src.name}': a clip keys the "
                          f"metarig, so load it before Generate Rig, or key '{src.name}' with Blender's own tools")
    path = bpy.path.abspath(path)
    if not os.path.isfile(path):
        raise VoxrigError(f"'{path}' does not exist")
    info = None
    try:
        if map_path:
            map_path = bpy.path.abspath(map_path)
            try:
                with open(map_path) as f:
                    jmap = json.load(f)
            except (OSError, ValueError) as e:
                raise VoxrigError(f"cannot read the joint map '{map_path}': {e}") from None
            if not isinstance(jmap, dict) or not all(isinstance(v, str) for v in jmap.values()):
                raise VoxrigError(f"'{map_path}': a joint map is a JSON object {{clip joint: rig joint}}")
            clip = s.tree.retarget(vr.read_clip(path), map=jmap)
            info = {"map": clip.map, "mapped": clip.mapped, "skipped": clip.skipped}
        else:
            clip = s.tree.load_clip(path)
    except vr.Error as e:
        raise VoxrigError(str(e)) from None
    index = {n: i for i, n in enumerate(clip.joint_names)}
    missing = [j["name"] for j in s.joints if j["name"] not in index]
    if missing:
        raise VoxrigError(f"'{path}': the clip's rig lacks the joint '{missing[0]}' of '{obj.name}'")
    built = [b for b in s.layout if b["build"]]
    joint_of = {b["name"]: b["joint"] for b in built}
    bones = obj.data.bones
    rest = {b["name"]: np.array(bones[b["name"]].matrix_local, dtype=float) for b in built}
    scene = context.scene
    start = scene.frame_start
    action = bpy.data.actions.new(bpy.path.display_name_from_filepath(path) or "clip")
    if obj.animation_data is None:
        obj.animation_data_create()
    obj.animation_data.action = action
    global _busy
    _busy = True  # keying is not posing: regrow once, at the end
    try:
        import mathutils
        for f in range(clip.frames):
            M = clip.bone_matrices(f)
            D = {n: M[i] for n, i in index.items()}
            for b in built:
                pb = obj.pose.bones[b["name"]]
                if b["joint"] is None:
                    basis = np.eye(4)
                else:
                    parent = b["parent"]
                    Dp = D[joint_of[parent]] if parent is not None and joint_of.get(parent) else np.eye(4)
                    ml = rest[b["name"]]
                    basis = np.linalg.inv(ml) @ np.linalg.inv(Dp) @ D[b["joint"]] @ ml
                m = mathutils.Matrix(basis.tolist())
                pb.rotation_quaternion = m.to_quaternion()
                pb.keyframe_insert("rotation_quaternion", frame=start + f, group=b["name"])
                if b["parent"] is None:
                    pb.location = m.to_translation()
                    pb.keyframe_insert("location", frame=start + f, group=b["name"])
        scene.frame_end = start + clip.frames - 1
        if clip.fps > 0:
            scene.render.fps, scene.render.fps_base = max(1, round(clip.fps)), 1.0
    finally:
        _busy = False
    scene.frame_set(start)
    regrow(obj, context.evaluated_depsgraph_get(), force=True)
    return clip.frames, info


# ---- regrowth ----------------------------------------------------------------------------------

def regrown(obj, pose, level=1):
    """(mask, values or None) of the armature's scan posed by `pose` (a voxrig pose dict): the
    values are the grey values or the labels; `level` > 1 is a preview on every level-th voxel."""
    vr = voxrig()
    s = state(obj)
    ball = "euclidean" if s.tree.metric == "euclidean" else "chamfer"
    try:
        posed = s.tree.pose(pose)
        if s.rest is not None:
            if s.rest_obj is None:
                s.rest_obj = s.tree.rest_object(ball=ball)
            values, mask = posed.regrow_values(s.rest, labels=obj.voxrig.labels, level=level, rest_object=s.rest_obj)
            return mask, values
        return posed.regrow(ball=ball, level=level), None
    except vr.Error as e:
        raise VoxrigError(str(e)) from None


def label_grids(obj, mask, values):
    """The grids of a label map's regrowth: density (the shown labels' voxels), label, and each
    voxel's label colour (label_r, label_g, label_b)."""
    vr = voxrig()
    s = state(obj)
    items = obj.voxrig.label_list
    lab = values.array
    inside = mask.array != 0
    idx = np.clip(np.searchsorted(s.labels, lab), 0, len(s.labels) - 1)
    known = inside & (s.labels[idx] == lab)
    show = np.array([bool(i.show) for i in items] or [True], dtype=bool)
    rgb = np.array([tuple(i.color) for i in items] or [(1.0, 1.0, 1.0)], dtype=np.float32)
    geo = {"spacing": mask.spacing, "origin": mask.origin, "direction": mask.direction}
    grids = {"density": vr.Volume((known & show[idx]).astype(np.uint8), **geo), "label": values}
    for c, name in enumerate(("label_r", "label_g", "label_b")):
        grids[name] = vr.Volume(np.where(known, rgb[idx, c], 0.0).astype(np.float32), **geo)
    return grids


def write_vdb(path, mask, values, obj=None):
    vr = voxrig()
    try:
        if values is None:
            vr.write_vdb(path, {"density": mask})
        elif obj is not None and obj.voxrig.labels:
            vr.write_vdb(path, label_grids(obj, mask, values), active=mask)
        else:
            vr.write_vdb(path, {"density": mask, "grey": values}, active=mask)
    except vr.Error as e:
        raise VoxrigError(str(e)) from None


def _show(obj, mask, values):
    """Writes a new live file of the regrowth and points the Volume at it (deleting the last)."""
    st = obj.voxrig
    vol = st.volume.data if st.volume is not None else None
    if vol is None:
        raise VoxrigError(f"'{obj.name}': its Volume object was deleted (import the scan again)")
    st.counter += 1
    path = os.path.join(st.workdir, f"live_{st.counter:06d}.vdb")
    write_vdb(path, mask, values, obj)
    old = bpy.path.abspath(vol.filepath) if vol.filepath else ""
    vol.filepath = path
    vol.grids.load()
    if old and old != path and os.path.basename(old).startswith("live_") and os.path.dirname(old) == st.workdir:
        try:
            os.unlink(old)
        except OSError:
            pass


def redraw_labels(obj):
    """Writes the last regrowth again with the label list's colours and visibility (no regrowth)."""
    s = _STATES.get(obj.voxrig.uid)
    if s is None or s.shown is None or not obj.voxrig.labels:
        return
    _show(obj, *s.shown)


#: Auto previews drop to every 4th voxel where every 2nd took longer than this (ms): a drag
#: should see at least 10 poses a second.
PREVIEW_BUDGET_MS = 90.0


def preview_level(st):
    """The level a preview regrows at: the panel's choice, or (Auto) 2, or 4 where 2 is slow."""
    if st.preview_level != "AUTO":
        return int(st.preview_level)
    return 4 if st.preview2_ms > PREVIEW_BUDGET_MS else 2


def regrow(obj, depsgraph=None, force=False, preview=False):
    """Regrows the armature's volume from its current pose (when it changed, or `force`), at full
    resolution, or as a preview at obj.voxrig.preview_level (every 2nd or 4th voxel: the grey
    values or labels are still sampled from the full-resolution scan). Returns True when it
    wrote a new volume."""
    st = obj.voxrig
    s = state(obj)
    sig = signature(obj, depsgraph)
    if not force and sig == (s.preview_sig if preview else s.signature):
        return False
    level = preview_level(st) if preview else 1
    t = {}
    t0 = time.perf_counter()
    pose = current_pose(obj, depsgraph)
    t1 = time.perf_counter()
    mask, values = regrown(obj, pose, level)
    t2 = time.perf_counter()
    _show(obj, mask, values)
    t3 = time.perf_counter()
    s.shown = (mask, values)
    if preview:
        s.preview_sig = sig
        s.signature = None  # a full regrowth is still due
        st.preview_ms = (t3 - t0) * 1e3
        if level == 2:
            st.preview2_ms = st.preview_ms
    else:
        s.signature, s.preview_sig = sig, None
        st.rebuilt_voxels = int(np.count_nonzero(mask.array))
        st.last_ms = (t3 - t0) * 1e3
    st.shown_level = level
    s.last_regrow = time.perf_counter()
    t.update(pose=(t1 - t0) * 1e3, regrow=(t2 - t1) * 1e3, write=(t3 - t2) * 1e3, level=level)
    t["total"] = (t3 - t0) * 1e3
    s.timings = t
    st.error = ""
    return True


# ---- the cut plane --------------------------------------------------------------------------

def material_of(obj):
    vol = obj.voxrig.volume
    return vol.data.materials[0] if vol is not None and vol.data.materials else None


def add_cut_plane(context, obj):
    """A plane object through the centre of the armature's scan with its normal (local +z) along
    the scan's +x (the patient's left in LPS): the material hides the volume on that side, in the
    viewport (Material Preview and Rendered shading) and in Cycles and EEVEE renders."""
    s = state(obj)
    st = obj.voxrig
    mat = material_of(obj)
    if mat is None or shading.nodes_of(mat).get("voxrig_cut_coord") is None:
        raise VoxrigError(f"'{obj.name}': its volume has no voxrig material to cut (import the scan again)")
    if st.cut_plane is not None and st.cut_plane.name in context.scene.objects:
        raise VoxrigError(f"'{obj.name}' is cut by '{st.cut_plane.name}' already: move it, or remove the cut first")
    import mathutils
    t = s.tree
    n = np.array(t.shape[::-1], dtype=float)  # x, y, z voxels
    d = np.asarray(s.shown[0].direction, dtype=float).reshape(3, 3) if s.shown else np.eye(3)
    centre = np.asarray(t.origin, dtype=float) + d @ (np.asarray(t.spacing, dtype=float) * (n - 1) / 2)
    half = 0.5 * shading.cut_plane_size(t.shape, t.spacing)
    mesh = bpy.data.meshes.new(st.volume.name + "_cut")
    mesh.from_pydata([(-half, -half, 0), (half, -half, 0), (half, half, 0), (-half, half, 0)], [], [(0, 1, 2, 3)])
    plane = bpy.data.objects.new(st.volume.name + "_cut", mesh)
    context.scene.collection.objects.link(plane)
    plane.matrix_world = obj.matrix_world @ mathutils.Matrix.Translation(centre.tolist()) @ \
        mathutils.Matrix.Rotation(np.pi / 2, 4, "Y")  # local +z -> +x
    plane.display_type = "WIRE"
    plane.hide_render = True
    plane.show_in_front = True
    shading.set_cut(mat, plane)
    st.cut_plane = plane
    st.cut_note = ""
    # Solid shading draws a volume's density grid without its material: show the cut.
    for area in (context.screen.areas if context.screen else ()):
        for space in area.spaces:
            if space.type == "VIEW_3D" and space.shading.type == "SOLID":
                space.shading.type = "MATERIAL"
    return plane


def remove_cut(obj):
    st = obj.voxrig
    plane = st.cut_plane
    shading.set_cut(material_of(obj), None)
    st.cut_plane = None
    if plane is not None and plane.name in bpy.data.objects and plane.type == "MESH":
        bpy.data.objects.remove(plane)


def check_cuts():
    """A cut whose plane was deleted (or unlinked from every scene) is removed, and the panel
    says so in one line: the volume is drawn whole again."""
    for obj in bpy.data.objects:
        if not is_voxrig_armature(obj):
            continue
        mat = material_of(obj)
        cut = shading.nodes_of(mat).get("voxrig_cut")
        if cut is None or not cut.inputs[1].links:
            continue
        plane = obj.voxrig.cut_plane
        if plane is None or not plane.users_scene:
            shading.set_cut(mat, None)
            obj.voxrig.cut_plane = None
            obj.voxrig.cut_note = "The cut plane was deleted: the scan is drawn whole"


# ---- live regrowth: handlers, debounced ----------------------------------------------------------

#: While a bone is dragged, regrow once the pose has rested this long (s) ...
QUIET = 0.08
#: ... or at least this often (s), so a long drag still shows the volume following ...
EVERY = 0.3
#: ... as a preview (regrow(preview=True)) when a full regrowth takes longer than this (ms);
#: once the pose has rested SETTLE s (the bone let go), at full resolution.
PREVIEW_ABOVE_MS = 60.0
SETTLE = 0.35

_pending = set()
_busy = False


def _live_armatures(scene):
    return [o for o in scene.objects if is_voxrig_armature(o) and o.voxrig.live]


def _regrow_reporting(obj, depsgraph=None, preview=False):
    global _busy
    if _busy:
        return
    _busy = True
    try:
        regrow(obj, depsgraph, preview=preview)
    except VoxrigError as e:
        obj.voxrig.error = str(e)
        print(f"voxrig: {e}")
    finally:
        _busy = False


def wants_preview(obj):
    """Whether live posing previews this armature during a drag: its full regrowth is slow."""
    st = obj.voxrig
    return st.live_preview and st.last_ms > PREVIEW_ABOVE_MS


def _tick():
    now = time.perf_counter()
    for name in list(_pending):
        obj = bpy.data.objects.get(name)
        if obj is None or not is_voxrig_armature(obj):
            _pending.discard(name)
            continue
        s = _STATES.get(obj.voxrig.uid)
        if s is None:
            _pending.discard(name)
            continue
        rested = now - s.last_change
        if rested >= SETTLE or not wants_preview(obj):
            if rested >= QUIET or now - s.last_regrow >= EVERY:  # (SETTLE > QUIET)
                _pending.discard(name)
                _regrow_reporting(obj)
        elif rested >= QUIET or now - s.last_regrow >= EVERY:
            _regrow_reporting(obj, preview=True)  # stays pending: full resolution once it settles
    return 0.05 if _pending else None


@bpy.app.handlers.persistent
def on_depsgraph_update(scene, depsgraph):
    if _busy:
        return
    check_cuts()
    touched = {u.id.original.name for u in depsgraph.updates
               if isinstance(u.id, bpy.types.Object) and u.id.type == "ARMATURE"}
    if not touched:
        return
    for obj in _live_armatures(scene):
        if obj.name not in touched and pose_source(obj).name not in touched:
            continue
        try:
            s = state(obj)
        except VoxrigError as e:
            obj.voxrig.error = str(e)
            continue
        if signature(obj, depsgraph) == s.signature:
            continue
        if bpy.app.background:  # no event loop, no dragging: regrow now
            _regrow_reporting(obj, depsgraph)
            continue
        s.last_change = time.perf_counter()
        if not _pending and not bpy.app.timers.is_registered(_tick):
            bpy.app.timers.register(_tick, first_interval=QUIET)
        _pending.add(obj.name)


@bpy.app.handlers.persistent
def on_frame_change(scene, depsgraph=None):
    if _busy:
        return
    for obj in _live_armatures(scene):
        _regrow_reporting(obj, depsgraph)


@bpy.app.handlers.persistent
def on_load(*_args):
    """A file was opened: forget the cache and regrow every imported armature's volume (its
    last live file may have gone with the session that wrote it)."""
    _STATES.clear()
    _pending.clear()
    for obj in bpy.data.objects:
        if is_voxrig_armature(obj):
            try:
                regrow(obj, force=True)
            except VoxrigError as e:
                obj.voxrig.error = str(e)
                print(f"voxrig: {e}")


def _kept_dir(obj):
    """Where an armature's files live once the .blend file is saved: beside it."""
    return os.path.join(os.path.dirname(bpy.data.filepath), "voxrig_" + bpy.path.clean_name(obj.name))


@bpy.app.handlers.persistent
def on_save(*_args):
    """After a save: working folders still in Blender's session folder (removed when Blender
    quits) are copied beside the .blend file, where a reopened file finds them (state())."""
    tmp = bpy.app.tempdir
    if not bpy.data.filepath or not tmp:
        return
    for obj in bpy.data.objects:
        st = obj.voxrig if obj.type == "ARMATURE" else None
        if st is None or not st.rig_file or not os.path.abspath(st.workdir).startswith(os.path.abspath(tmp)):
            continue
        dest = _kept_dir(obj)
        try:
            os.makedirs(dest, exist_ok=True)
            shutil.copy2(st.rig_file, os.path.join(dest, "rig.json"))
            vol = st.volume.data if st.volume is not None else None
            if vol is not None and vol.filepath and os.path.isfile(bpy.path.abspath(vol.filepath)):
                shutil.copy2(bpy.path.abspath(vol.filepath), os.path.join(dest, os.path.basename(vol.filepath)))
                vol.filepath = os.path.join(dest, os.path.basename(vol.filepath))
        except OSError as e:
            print(f"voxrig: cannot keep the rig of '{obj.name}' beside the .blend file ({e}); it stays in {st.workdir}")
            continue
        st.rig_file = os.path.join(dest, "rig.json")
        st.workdir = dest


HANDLERS = ((bpy.app.handlers.depsgraph_update_post, on_depsgraph_update),
            (bpy.app.handlers.frame_change_post, on_frame_change),
            (bpy.app.handlers.load_post, on_load),
            (bpy.app.handlers.save_post, on_save))


# ---- bake --------------------------------------------------------------------------------------

def _remove_stale_bakes(directory):
    """Staging folders of bakes whose Blender is no longer running (killed mid-bake)."""
    for name in os.listdir(directory):
        if not name.startswith(".voxrig-bake-"):
            continue
        pid = name[len(".voxrig-bake-"):].split("-", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(os.path.join(directory, name), ignore_errors=True)
        except OSError:
            pass  # alive, or not ours to judge


def bake_steps(context, obj, directory):
    """A generator that bakes the scene's frame range into `directory` as frame_NNNN.vdb, one
    frame per step (it yields (done, total)). Frames are staged in a hidden folder inside
    `directory` and moved in only when every frame is written: all frames or none."""
    global _busy
    scene = context.scene
    directory = bpy.path.abspath(directory)
    if not directory:
        raise VoxrigError("no folder given to bake into")
    try:
        os.makedirs(directory, exist_ok=True)
        _remove_stale_bakes(directory)
        staging = tempfile.mkdtemp(prefix=f".voxrig-bake-{os.getpid()}-", dir=directory)
    except OSError as e:
        raise VoxrigError(f"cannot bake into '{directory}': {e.strerror or e}") from None
    frames = list(range(scene.frame_start, scene.frame_end + 1, max(1, scene.frame_step)))
    current = scene.frame_current
    try:
        state(obj)
        for i, f in enumerate(frames):
            _busy = True
            try:
                scene.frame_set(f)
            finally:
                _busy = False
            pose = current_pose(obj, context.evaluated_depsgraph_get())
            mask, values = regrown(obj, pose)
            write_vdb(os.path.join(staging, f"frame_{f:04d}.vdb"), mask, values, obj)
            yield i + 1, len(frames)
        names = sorted(os.listdir(staging))
        for n in names:
            os.replace(os.path.join(staging, n), os.path.join(directory, n))
    except OSError as e:
        raise VoxrigError(f"cannot bake into '{directory}': {e.strerror or e}") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)  # after a failure: nothing of this bake is left
        _busy = True
        try:
            scene.frame_set(current)
        finally:
            _busy = False
