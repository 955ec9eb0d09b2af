"""Properties, operators and the sidebar panel of the voxrig add-on.

Operators (the contract scripts rely on):
  bpy.ops.voxrig.import_volume(filepath=IN, threshold=, label=, series=, thinness=, metric=,
                               rig=True, bones=48, significance=1.0,
                               template='AUTO'|'HUMANOID'|'QUADRUPED'|'NONE')
  bpy.ops.voxrig.regrow()                 regrow the active imported armature's volume now (the
                                          metarig or the control rig Rigify generated from it)
  bpy.ops.voxrig.load_animation(filepath=CLIP.bvh|CLIP.glb, map=MAP.json)
                                          key the armature with a clip, retargeted by joint names
  bpy.ops.voxrig.export_pose(filepath=POSE.json)
  bpy.ops.voxrig.bake(directory=DIR)      the scene's frame range as DIR/frame_NNNN.vdb
Each works on the active object when it is an imported armature (or the Volume object of one),
else on the only imported armature of the scene. Errors go to Blender's info area in one line;
nothing is half-written.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import live


class VoxrigPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    module_dir: StringProperty(
        name="voxrig module folder", subtype="DIR_PATH",
        description="The folder holding the voxrig Python package (build/python of a voxrig build). "
                    "Empty: the folder recorded by 'voxrig blender-addon', then Python's own path")

    def draw(self, context):
        self.layout.prop(self, "module_dir")


class VoxrigObjectSettings(bpy.types.PropertyGroup):
    """What an imported armature remembers (saved in the .blend file)."""
    uid: StringProperty()
    source: StringProperty(name="Scan", subtype="FILE_PATH")
    series: StringProperty()
    grey: BoolProperty(description="the scan's grey values are regrown into a 'grey' grid")
    rig_file: StringProperty(subtype="FILE_PATH")
    workdir: StringProperty(subtype="DIR_PATH")
    metric: StringProperty()
    volume: PointerProperty(type=bpy.types.Object)
    live: BoolProperty(name="Live regrowth", default=True,
                       description="Regrow the volume whenever the armature's pose changes")
    counter: IntProperty()
    joints: IntProperty()
    object_voxels: IntProperty()
    rebuilt_voxels: IntProperty()
    last_ms: FloatProperty()
    import_ms: FloatProperty()
    error: StringProperty()
    baking: BoolProperty()
    bake_progress: FloatProperty(name="Bake", subtype="PERCENTAGE", min=0, max=100)


class VoxrigSceneSettings(bpy.types.PropertyGroup):
    """The panel's import settings and bake folder."""
    use_threshold: BoolProperty(name="Threshold", description="A grey scan: the object is the voxels above this value")
    threshold: FloatProperty(name="Threshold", default=0.0)
    use_label: BoolProperty(name="Label", description="A label map: the object is the voxels of this label")
    label: IntProperty(name="Label", default=1)
    series: StringProperty(name="Series", description="DICOM folders: the SeriesInstanceUID (or its start)")
    thinness: FloatProperty(name="Thinness", default=0.0, min=0.0,
                            description="The thinness parameter TP (the metric's unit); 0: voxrig's default")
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
    template: EnumProperty(name="Template", default="AUTO",
                           items=[("AUTO", "Auto", "a humanoid or a quadruped where one fits, else the geometric rig"),
                                  ("HUMANOID", "Humanoid", "pelvis, spine, arms and legs, named as animators name them"),
                                  ("QUADRUPED", "Quadruped", "four legs, a head and a tail"),
                                  ("NONE", "None", "the geometric rig: joints at forks, ends and bends")])

    def invoke(self, context, event):
        s = context.scene.voxrig
        for k in ("use_threshold", "threshold", "use_label", "label", "series", "thinness", "metric", "rig", "bones",
                  "significance"):
            setattr(self, k, getattr(s, k))
        return ImportHelper.invoke(self, context, event)

    def execute(self, context):
        p = self.properties
        threshold = self.threshold if (self.use_threshold or p.is_property_set("threshold")) else None
        label = self.label if (self.use_label or p.is_property_set("label")) else None
        try:
            arm = live.import_volume(context, self.filepath, threshold=threshold, label=label, series=self.series,
                                     thinness=self.thinness if self.thinness > 0 else None, metric=self.metric,
                                     use_rig=self.rig, bones=self.bones, significance=self.significance,
                                     template=self.template.lower())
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

    def execute(self, context):
        try:
            arm = target_armature(context)
            live.regrow(arm, context.evaluated_depsgraph_get(), force=True)
        except live.VoxrigError as e:
            return _fail(self, e)
        self.report({"INFO"}, f"voxrig: {arm.voxrig.rebuilt_voxels:,} voxels in {arm.voxrig.last_ms:.0f} ms")
        return {"FINISHED"}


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
        try:
            arm = target_armature(context)
            frames, info = live.load_animation(context, arm, self.filepath, self.map)
        except live.VoxrigError as e:
            return _fail(self, e)
        self.report({"INFO"}, f"voxrig: {frames} frames keyed" +
                    (f", {len(info['skipped'])} clip joints skipped" if info else ""))
        return {"FINISHED"}


class VOXRIG_OT_export_pose(bpy.types.Operator, ExportHelper):
    """Write the armature's pose as a voxrig pose file (voxrig pose RIG.json --pose FILE)"""
    bl_idname = "voxrig.export_pose"
    bl_label = "Export pose (voxrig)"
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    def execute(self, context):
        try:
            arm = target_armature(context)
            pose = live.write_pose(arm, self.filepath)
        except live.VoxrigError as e:
            return _fail(self, e)
        except OSError as e:
            return _fail(self, f"cannot write '{self.filepath}': {e.strerror or e}")
        self.report({"INFO"}, f"voxrig: {len(pose['rotations'])} rotations -> {self.filepath}")
        return {"FINISHED"}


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


class VOXRIG_PT_panel(bpy.types.Panel):
    bl_label = "voxrig"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "voxrig"

    def draw(self, context):
        layout = self.layout
        s = context.scene.voxrig
        box = layout.box()
        box.label(text="Import", icon="IMPORT")
        col = box.column(align=True)
        row = col.row(align=True)
        row.prop(s, "use_threshold", text="")
        sub = row.row(align=True)
        sub.active = s.use_threshold
        sub.prop(s, "threshold")
        row = col.row(align=True)
        row.prop(s, "use_label", text="")
        sub = row.row(align=True)
        sub.active = s.use_label
        sub.prop(s, "label")
        col.prop(s, "series")
        col = box.column(align=True)
        col.prop(s, "metric")
        col.prop(s, "thinness")
        col.prop(s, "rig")
        sub = col.column(align=True)
        sub.active = s.rig
        sub.prop(s, "bones")
        sub.prop(s, "significance")
        box.operator("voxrig.import_volume", text="Import scan...", icon="FILEBROWSER")

        try:
            arm = target_armature(context)
        except live.VoxrigError as e:
            layout.label(text=str(e).split(":")[0], icon="INFO")
            return
        st = arm.voxrig
        box = layout.box()
        box.label(text=arm.name, icon="ARMATURE_DATA")
        col = box.column(align=True)
        col.label(text=f"{st.joints} joints, {st.metric} metric")
        col.label(text=f"scan: {st.object_voxels:,} voxels")
        col.label(text=f"regrown: {st.rebuilt_voxels:,} voxels ({st.last_ms:.0f} ms)")
        if st.error:
            col.label(text=st.error, icon="ERROR")
        box.prop(st, "live")
        row = box.row(align=True)
        row.operator("voxrig.regrow", icon="FILE_REFRESH")
        row.operator("voxrig.export_pose", text="Export pose", icon="EXPORT")
        box.operator("voxrig.load_animation", text="Load animation...", icon="ANIM")
        box = layout.box()
        box.prop(s, "bake_dir")
        if st.baking:
            box.prop(st, "bake_progress", slider=True)
        else:
            op = box.operator("voxrig.bake", icon="RENDER_ANIMATION")
            op.directory = s.bake_dir


CLASSES = (VoxrigPreferences, VoxrigObjectSettings, VoxrigSceneSettings, VOXRIG_OT_import_volume, VOXRIG_OT_regrow,
           VOXRIG_OT_load_animation, VOXRIG_OT_export_pose, VOXRIG_OT_bake, VOXRIG_PT_panel)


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
