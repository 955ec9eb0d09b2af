"""Properties, operators and the sidebar panel of the voxrig add-on.

Operators (the contract scripts rely on):
  bpy.ops.voxrig.import_volume(filepath=IN, threshold=, label=, series=, thinness=, metric=,
                               rig=True, bones=48, significance=1.0,
                               template='AUTO'|'HUMANOID'|'QUADRUPED'|'NONE', labels=False)
  bpy.ops.voxrig.regrow(preview=False)    regrow the active imported armature's volume now (the
                                          metarig or the control rig Rigify generated from it);
                                          preview=True: at every 2nd (or 4th) voxel, as live
                                          posing does during a drag
  bpy.ops.voxrig.add_cut_plane()          a plane through the scan's centre, normal +x: the
                                          volume on its +z side (the normal's) is not drawn
  bpy.ops.voxrig.remove_cut()             the scan drawn whole again (the plane deleted)
  bpy.ops.voxrig.load_animation(filepath=CLIP.bvh|CLIP.glb, map=MAP.json)
                                          key the armature with a clip, retargeted by joint names
  bpy.ops.voxrig.export_pose(filepath=POSE.json)
  bpy.ops.voxrig.bake(directory=DIR)      the scene's frame range as DIR/frame_NNNN.vdb
Each works on the active object when it is an imported armature (or the Volume object of one),
else on the only imported armature of the scene. Errors go to Blender's info area in one line;
nothing is half-written.
"""

import json
import textwrap

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import live
from . import shading


class VoxrigPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    module_dir: StringProperty(
        name="voxrig module folder", subtype="DIR_PATH",
        description="The folder holding the voxrig Python package (build/python of a voxrig build). "
                    "Empty: the folder recorded by 'voxrig blender-addon', then Python's own path")

    def draw(self, context):
        self.layout.prop(self, "module_dir")


def _material(settings):
    """The material of the armature these settings are of (property updates get the settings)."""
    return live.material_of(settings.id_data)


def _preset_changed(self, context):
    try:
        pct = {float(k): v for k, v in json.loads(self.percentiles or "{}").items()}
    except ValueError:
        pct = {}
    lo, hi = shading.preset_window(self.tf_preset, pct)
    shading.set_ramp(_material(self), shading.PRESETS[self.tf_preset][2])
    self.tf_low, self.tf_high = lo, hi  # their update sets the window


def _window_changed(self, context):
    shading.set_window(_material(self), self.tf_low, self.tf_high)


def _density_changed(self, context):
    shading.set_density(_material(self), self.density)


def _label_changed(self, context):
    owner = self.id_data
    if isinstance(owner, bpy.types.Object) and live.is_voxrig_armature(owner):
        try:
            live.redraw_labels(owner)
        except live.VoxrigError as e:
            owner.voxrig.error = str(e)


class VoxrigLabel(bpy.types.PropertyGroup):
    """One label of an imported label map (name: its name in the map's table, or "label N")."""
    value: StringProperty(description="the label's value in the map")
    color: FloatVectorProperty(name="Colour", subtype="COLOR", size=3, min=0.0, max=1.0, update=_label_changed)
    show: BoolProperty(name="Show", default=True, update=_label_changed)


class VoxrigObjectSettings(bpy.types.PropertyGroup):
    """What an imported armature remembers (saved in the .blend file)."""
    uid: StringProperty()
    source: StringProperty(name="Scan", subtype="FILE_PATH")
    series: StringProperty()
    grey: BoolProperty(description="the scan's grey values are regrown into a 'grey' grid")
    labels: BoolProperty(description="a label map: each voxel's label is regrown into a 'label' grid")
    rig_file: StringProperty(subtype="FILE_PATH")
    workdir: StringProperty(subtype="DIR_PATH")
    metric: StringProperty()
    thinness: FloatProperty()
    volume: PointerProperty(type=bpy.types.Object)
    live: BoolProperty(name="Live regrowth", default=True,
                       description="Regrow the volume whenever the armature's pose changes")
    live_preview: BoolProperty(name="Preview while dragging", default=True,
                               description="While a bone is dragged, regrow at a coarser level when a full "
                                           "regrowth is slow; full resolution once the bone is let go")
    preview_level: EnumProperty(name="Preview", default="AUTO",
                                items=[("AUTO", "Auto", "every 2nd voxel, or every 4th where that takes over 90 ms"),
                                       ("2", "1/2", "every 2nd voxel (1/8 of the work)"),
                                       ("4", "1/4", "every 4th voxel (1/64 of the work)")])
    preview2_ms: FloatProperty(description="the last preview at every 2nd voxel took this long")
    counter: IntProperty()
    joints: IntProperty()
    object_voxels: IntProperty()
    rebuilt_voxels: IntProperty()
    last_ms: FloatProperty()
    preview_ms: FloatProperty()
    shown_level: IntProperty(default=1)
    import_ms: FloatProperty()
    error: StringProperty()
    baking: BoolProperty()
    bake_progress: FloatProperty(name="Bake", subtype="PERCENTAGE", min=0, max=100)
    # how the scan looks (grey scans: a transfer function; label maps: a colour each)
    percentiles: StringProperty()
    tf_preset: EnumProperty(name="Preset", items=shading.PRESET_ITEMS, update=_preset_changed,
                            description="A transfer function: a window over the grey values and a colour ramp")
    tf_low: FloatProperty(name="Low", update=_window_changed, description="The window's low end (the ramp's left)")
    tf_high: FloatProperty(name="High", default=1.0, update=_window_changed,
                           description="The window's high end (the ramp's right)")
    density: FloatProperty(name="Density", default=1.0, min=0.0, soft_max=10.0, update=_density_changed,
                           description="How opaque the volume is, per mm")
    label_list: CollectionProperty(type=VoxrigLabel)
    label_index: IntProperty()
    label_table: StringProperty(subtype="FILE_PATH", description="the colour table read beside the label map")
    cut_plane: PointerProperty(type=bpy.types.Object, description="the plane the volume is cut by")
    cut_note: StringProperty(description="what became of the last cut (a deleted plane)")


class VoxrigSceneSettings(bpy.types.PropertyGroup):
    """The panel's import settings and bake folder."""
    use_threshold: BoolProperty(name="Threshold", description="A grey scan: the object is the voxels above this value")
    threshold: FloatProperty(name="Threshold", default=0.0)
    use_label: BoolProperty(name="Label", description="A label map: the object is the voxels of this label")
    label: IntProperty(name="Label", default=1)
    series: StringProperty(name="Series", description="DICOM folders: the SeriesInstanceUID (or its start)")
    use_thinness: BoolProperty(name="Thinness", description="Set the thinness parameter (else voxrig's default)")
    thinness: FloatProperty(name="Thinness", default=2.0, min=0.0,
                            description="The thinness parameter TP (the metric's unit)")
    labels: BoolProperty(name="Labels", description="A label map: every non-zero label is kept, with a colour each")
    metric: EnumProperty(name="Metric", items=[("chamfer", "Chamfer", "<3,4,5> chamfer distances"),
                                               ("euclidean", "Euclidean", "exact Euclidean distances, mm")])
    rig: BoolProperty(name="Rig", default=True, description="A rig of a few named joints (else every joint of the skeleton tree)")
    bones: IntProperty(name="Bones", default=48, min=1, description="At most this many bones in the rig")
    significance: FloatProperty(name="Significance", default=1.0, min=0.0,
                                description="Branches reaching less than this many radii beyond their base are pruned")
    bake_dir: StringProperty(name="Bake folder", subtype="DIR_PATH", default="//voxrig_bake/")


def target_armature(context):
    """The imported armature the operators act on."""
    obj = context.active_object
    if live.is_voxrig_armature(obj):
        return obj
    owner = live.owner_of(obj)  # Rigify's generated control rig of an imported metarig
    if owner is not None:
        return owner
    if obj is not None and obj.type == "VOLUME" and live.is_voxrig_armature(obj.parent):
        return obj.parent
    found = [o for o in context.scene.objects if live.is_voxrig_armature(o)]
    if len(found) == 1:
        return found[0]
    if not found:
        raise live.VoxrigError("no voxrig armature in the scene: import a scan first (voxrig panel, Import)")
    raise live.VoxrigError("several voxrig armatures: select the one to use")


def _fail(op, e):
    op.report({"ERROR"}, f"voxrig: {e}")
    return {"CANCELLED"}


def _on_armature(op, context, act, done=None):
    """What every operator on an imported armature does: act(arm) on the armature they act on,
    then done(arm, result) reported as one INFO line (if given); a VoxrigError is one ERROR line
    and nothing else happens."""
    try:
        arm = target_armature(context)
        result = act(arm)
    except live.VoxrigError as e:
        return _fail(op, e)
    if done is not None:
        op.report({"INFO"}, "voxrig: " + done(arm, result))
    return {"FINISHED"}


class VOXRIG_OT_import_volume(bpy.types.Operator, ImportHelper):
    """Read a scan, rig it, and create its Armature and its regrown Volume"""
    bl_idname = "voxrig.import_volume"
    bl_label = "Import scan (voxrig)"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.nrrd;*.nhdr;*.nii;*.nii.gz;*.mha;*.mhd;*.vdb;*.tif;*.tiff;*.dcm;*.raw",
                                options={"HIDDEN"})
    threshold: FloatProperty(name="Threshold", description="A grey scan: the object is the voxels above this value")
    use_threshold: BoolProperty(name="Use threshold")
    label: IntProperty(name="Label", default=1, description="A label map: the object is the voxels of this label")
    use_label: BoolProperty(name="Use label")
    series: StringProperty(name="Series")
    thinness: FloatProperty(name="Thinness", default=0.0, min=0.0, description="0: voxrig's default")
    metric: EnumProperty(name="Metric", items=[("chamfer", "Chamfer", ""), ("euclidean", "Euclidean", "")])
    rig: BoolProperty(name="Rig", default=True)
    bones: IntProperty(name="Bones", default=48, min=1)
    significance: FloatProperty(name="Significance", default=1.0, min=0.0)
    labels: BoolProperty(name="Labels", description="A label map: carry every label (a 'label' grid, a colour each)")
    template: EnumProperty(name="Template", default="AUTO",
                           items=[("AUTO", "Auto", "a humanoid or a quadruped where one fits, else the geometric rig"),
                                  ("HUMANOID", "Humanoid", "pelvis, spine, arms and legs, named as animators name them"),
                                  ("QUADRUPED", "Quadruped", "four legs, a head and a tail"),
                                  ("NONE", "None", "the geometric rig: joints at forks, ends and bends")])

    def invoke(self, context, event):
        s = context.scene.voxrig
        for k in ("use_threshold", "threshold", "use_label", "label", "series", "metric", "rig", "bones",
                  "significance", "labels"):
            setattr(self, k, getattr(s, k))
        self.thinness = s.thinness if s.use_thinness else 0.0
        return ImportHelper.invoke(self, context, event)

    def execute(self, context):
        p = self.properties
        threshold = self.threshold if (self.use_threshold or p.is_property_set("threshold")) else None
        label = self.label if (self.use_label or p.is_property_set("label")) else None
        try:
            arm = live.import_volume(context, self.filepath, threshold=threshold, label=label, series=self.series,
                                     thinness=self.thinness if self.thinness > 0 else None, metric=self.metric,
                                     use_rig=self.rig, bones=self.bones, significance=self.significance,
                                     template=self.template.lower(), labels=self.labels)
        except live.VoxrigError as e:
            return _fail(self, e)
        st = arm.voxrig
        self.report({"INFO"}, f"voxrig: {st.joints} joints, {st.object_voxels:,} voxels regrown as "
                              f"{st.rebuilt_voxels:,} in {st.import_ms:.0f} ms")
        return {"FINISHED"}


class VOXRIG_OT_regrow(bpy.types.Operator):
    """Regrow the volume from the armature's pose now"""
    bl_idname = "voxrig.regrow"
    bl_label = "Regrow"
    bl_options = {"REGISTER"}
    preview: BoolProperty(name="Preview", description="At every 2nd (or 4th) voxel, as during a drag")

    def execute(self, context):
        def done(arm, _):
            st = arm.voxrig
            ms = st.preview_ms if self.preview else st.last_ms
            return f"regrown in {ms:.0f} ms" + (f" (1/{st.shown_level} preview)" if self.preview else "")
        return _on_armature(self, context, lambda arm: live.regrow(arm, context.evaluated_depsgraph_get(), force=True,
                                                                     preview=self.preview), done)


class VOXRIG_OT_add_cut_plane(bpy.types.Operator):
    """Cut the scan with a plane through its centre, normal along +x (the scan's left): the half
    on the normal's side is not drawn. Move, turn or animate the plane to slice through"""
    bl_idname = "voxrig.add_cut_plane"
    bl_label = "Add cut plane"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        return _on_armature(self, context, lambda arm: live.add_cut_plane(context, arm),
                            lambda arm, plane: f"'{plane.name}' cuts '{arm.voxrig.volume.name}'")


class VOXRIG_OT_remove_cut(bpy.types.Operator):
    """Draw the scan whole again: delete its cut plane"""
    bl_idname = "voxrig.remove_cut"
    bl_label = "Remove cut"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        return _on_armature(self, context, live.remove_cut)


class VOXRIG_OT_load_animation(bpy.types.Operator, ImportHelper):
    """Key the armature with a clip: a BVH or glb written for this rig, or any BVH (Mixamo, CMU,
    Rigify names) retargeted onto a template rig by its joint names"""
    bl_idname = "voxrig.load_animation"
    bl_label = "Load animation (voxrig)"
    bl_options = {"REGISTER", "UNDO"}
    filter_glob: StringProperty(default="*.bvh;*.glb;*.gltf", options={"HIDDEN"})
    map: StringProperty(name="Joint map", subtype="FILE_PATH",
                        description="A JSON {clip joint: rig joint}; empty: the built-in Mixamo, CMU and Rigify maps")

    def execute(self, context):
        def done(arm, result):
            frames, info = result
            return f"{frames} frames keyed" + (f", {len(info['skipped'])} clip joints skipped" if info else "")
        return _on_armature(self, context, lambda arm: live.load_animation(context, arm, self.filepath, self.map), done)


class VOXRIG_OT_export_pose(bpy.types.Operator, ExportHelper):
    """Write the armature's pose as a voxrig pose file (voxrig pose RIG.json --pose FILE)"""
    bl_idname = "voxrig.export_pose"
    bl_label = "Export pose (voxrig)"
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    def execute(self, context):
        def write(arm):
            try:
                return live.write_pose(arm, self.filepath)
            except OSError as e:
                raise live.VoxrigError(f"cannot write '{self.filepath}': {e.strerror or e}") from None
        return _on_armature(self, context, write,
                            lambda arm, pose: f"{len(pose['rotations'])} rotations -> {self.filepath}")


class VOXRIG_OT_bake(bpy.types.Operator):
    """Write the scene's frame range as a VDB sequence (all frames or none); Esc cancels"""
    bl_idname = "voxrig.bake"
    bl_label = "Bake VDB sequence"
    directory: StringProperty(name="Folder", subtype="DIR_PATH")

    _timer = None
    _steps = None
    _arm = None

    def _start(self, context):
        self._arm = target_armature(context)
        d = self.directory or context.scene.voxrig.bake_dir
        self._steps = live.bake_steps(context, self._arm, d)
        self._dir = bpy.path.abspath(d)
        self._arm.voxrig.baking = True
        self._arm.voxrig.bake_progress = 0

    def _finish(self, context, ok):
        st = self._arm.voxrig
        st.baking = False
        context.window_manager.progress_end()
        return {"FINISHED"} if ok else {"CANCELLED"}

    def execute(self, context):
        try:
            self._start(context)
            n = 0
            for n, total in self._steps:
                self._arm.voxrig.bake_progress = 100.0 * n / total
        except live.VoxrigError as e:
            if self._arm is not None:
                self._arm.voxrig.baking = False
            return _fail(self, e)
        self._arm.voxrig.baking = False
        self.report({"INFO"}, f"voxrig: {n} frames -> {self._dir}")
        return {"FINISHED"}

    def invoke(self, context, event):
        try:
            self._start(context)
        except live.VoxrigError as e:
            return _fail(self, e)
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        wm = context.window_manager
        if event.type == "ESC":
            self._steps.close()  # removes the staged frames
            wm.event_timer_remove(self._timer)
            self.report({"WARNING"}, "voxrig: bake cancelled, nothing written")
            return self._finish(context, False)
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            n, total = next(self._steps)
            self._arm.voxrig.bake_progress = 100.0 * n / total
            wm.progress_update(self._arm.voxrig.bake_progress)
            for area in context.screen.areas if context.screen else ():
                area.tag_redraw()
            return {"RUNNING_MODAL"}
        except StopIteration:
            wm.event_timer_remove(self._timer)
            self.report({"INFO"}, f"voxrig: baked into {self._dir}")
            return self._finish(context, True)
        except live.VoxrigError as e:
            wm.event_timer_remove(self._timer)
            _fail(self, e)
            return self._finish(context, False)


#: The longest line the panel draws (characters): every label fits the default sidebar width.
LINE = 30


def wrapped(layout, text, icon="NONE"):
    """A message as short lines (the first with the icon)."""
    col = layout.column(align=True)
    for i, line in enumerate(textwrap.wrap(text, LINE) or [""]):
        col.label(text=line, icon=icon if i == 0 else "BLANK1")


def counts(st):
    """The panel's two count lines: the scan's voxels, and what the last regrowth drew."""
    lines = [f"Scan: {st.object_voxels:,} voxels"]
    if st.shown_level > 1:
        lines.append(f"Preview 1/{st.shown_level}: {st.preview_ms:.0f} ms")
    else:
        lines.append(f"Posed: {st.rebuilt_voxels:,}, {st.last_ms:.0f} ms")
    return lines


def rig_line(st):
    return f"{st.joints} joints, TP {st.thinness:.3g}, {st.metric}"


class VOXRIG_UL_labels(bpy.types.UIList):
    """A label map's labels: colour, name, shown."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        split = layout.split(factor=0.2, align=True)  # a small swatch, the name gets the room
        split.prop(item, "color", text="")
        row = split.row(align=True)
        row.label(text=item.name if len(item.name) <= 18 else item.name[:17] + "\u2026")
        row.prop(item, "show", text="", icon="HIDE_OFF" if item.show else "HIDE_ON", emboss=False)


class VOXRIG_PT_panel(bpy.types.Panel):
    bl_label = "voxrig"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "voxrig"

    def draw_import(self, layout, s):
        box = layout.box()
        box.label(text="Import", icon="IMPORT")
        col = box.column(align=True)
        for use, prop in (("use_threshold", "threshold"), ("use_label", "label"), ("use_thinness", "thinness")):
            row = col.row(align=True)
            row.prop(s, use, text="")
            sub = row.row(align=True)
            if prop == "thinness" and not s.use_thinness:
                sub.label(text="Thinness: auto")
                continue
            sub.active = getattr(s, use)
            sub.prop(s, prop)
        col.prop(s, "labels", text="Labels (a colour each)")
        col.prop(s, "series")
        col = box.column(align=True)
        col.prop(s, "metric", text="")
        col.prop(s, "rig")
        sub = col.column(align=True)
        sub.active = s.rig
        sub.prop(s, "bones")
        sub.prop(s, "significance")
        box.operator("voxrig.import_volume", text="Import scan...", icon="FILEBROWSER")

    def draw(self, context):
        layout = self.layout
        s = context.scene.voxrig
        self.draw_import(layout, s)
        try:
            arm = target_armature(context)
        except live.VoxrigError as e:
            wrapped(layout, str(e).split(":")[0], "INFO")
            return
        st = arm.voxrig
        box = layout.box()
        box.label(text=arm.name, icon="ARMATURE_DATA")
        col = box.column(align=True)
        for line in [rig_line(st)] + counts(st):
            col.label(text=line)
        if st.error:
            wrapped(box, st.error, "ERROR")
        if st.cut_note:
            wrapped(box, st.cut_note, "INFO")
        col = box.column(align=True)
        col.prop(st, "live")
        row = col.row(align=True)
        row.active = st.live
        row.prop(st, "live_preview", text="Preview")
        row.prop(st, "preview_level", text="")
        col = box.column(align=True)
        col.operator("voxrig.regrow", icon="FILE_REFRESH")
        col.operator("voxrig.export_pose", text="Export pose...", icon="EXPORT")
        col.operator("voxrig.load_animation", text="Load animation...", icon="ANIM")
        box = layout.box()
        box.prop(s, "bake_dir", text="")
        if st.baking:
            box.prop(st, "bake_progress", slider=True)
        else:
            op = box.operator("voxrig.bake", icon="RENDER_ANIMATION")
            op.directory = s.bake_dir


class _ArmaturePanel:
    """A sub-panel of the voxrig tab, shown when there is an armature to act on."""
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "voxrig"
    bl_parent_id = "VOXRIG_PT_panel"

    @classmethod
    def poll(cls, context):
        try:
            target_armature(context)
        except live.VoxrigError:
            return False
        return True


class VOXRIG_PT_look(_ArmaturePanel, bpy.types.Panel):
    """How the scan is drawn: the transfer function of a grey scan, the colours of a label map."""
    bl_label = "Look"

    def draw(self, context):
        layout = self.layout
        st = target_armature(context).voxrig
        col = layout.column(align=True)
        if st.grey:
            col.prop(st, "tf_preset", text="")
            col.prop(st, "tf_low")
            col.prop(st, "tf_high")
            ramp = shading.nodes_of(_material(st)).get("voxrig_ramp")
            if ramp is not None:
                layout.template_color_ramp(ramp, "color_ramp", expand=False)
        elif st.labels:
            layout.template_list("VOXRIG_UL_labels", "", st, "label_list", st, "label_index", rows=5)
            shown = sum(1 for i in st.label_list if i.show)
            layout.label(text=f"{shown} of {len(st.label_list)} labels shown")
            if st.label_table:
                wrapped(layout, "Colours: " + bpy.path.basename(st.label_table))
        layout.prop(st, "density")


class VOXRIG_PT_cut(_ArmaturePanel, bpy.types.Panel):
    """The cut plane."""
    bl_label = "Cut plane"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        st = target_armature(context).voxrig
        if st.cut_plane is not None:
            layout.label(text=st.cut_plane.name, icon="MESH_PLANE")
            wrapped(layout, "Move or turn the plane to slice; its +z side is hidden")
            layout.operator("voxrig.remove_cut", icon="X")
        else:
            if st.cut_note:
                wrapped(layout, st.cut_note, "INFO")
            layout.operator("voxrig.add_cut_plane", icon="MESH_PLANE")


CLASSES = (VoxrigPreferences, VoxrigLabel, VoxrigObjectSettings, VoxrigSceneSettings, VOXRIG_OT_import_volume,
           VOXRIG_OT_regrow, VOXRIG_OT_add_cut_plane, VOXRIG_OT_remove_cut, VOXRIG_OT_load_animation,
           VOXRIG_OT_export_pose, VOXRIG_OT_bake, VOXRIG_UL_labels, VOXRIG_PT_panel, VOXRIG_PT_look, VOXRIG_PT_cut)


def menu_import(self, context):
    self.layout.operator(VOXRIG_OT_import_volume.bl_idname, text="Scan, rigged (voxrig)")


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Object.voxrig = PointerProperty(type=VoxrigObjectSettings)
    bpy.types.Scene.voxrig = PointerProperty(type=VoxrigSceneSettings)
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    for handlers, fn in live.HANDLERS:
        if fn not in handlers:
            handlers.append(fn)


def unregister():
    for handlers, fn in live.HANDLERS:
        if fn in handlers:
            handlers.remove(fn)
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    del bpy.types.Scene.voxrig
    del bpy.types.Object.voxrig
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
