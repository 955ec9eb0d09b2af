# The pictures of docs/blender.md, rendered by Blender (Cycles, CPU) through the voxrig add-on:
#   build/voxrig blender-addon -o /tmp/voxrig_blender.zip
#   build/voxrig generate insect -o /tmp/insect.nrrd
#   HOME=$(mktemp -d) blender -b --factory-startup --python scripts/blender_renders.py -- \
#       /tmp/voxrig_blender.zip /tmp/insect.nrrd docs/images [CT.nrrd|-] [FIGURE.nrrd]
# Renders the insect at rest and posed by its armature (the rig's bones drawn as thin sticks, as
# Cycles does not draw armatures), and, given a CT as NRRD, the skull regrown from it at 226 HU
# through the CT bone transfer function, whole and cut by the add-on's cut plane;
# given the figure (voxrig generate figure), its humanoid template as a Rigify metarig, Rigify's
# generated control rig posed by its FK controls, and the volume following its deform bones.
import math
import os
import sys

import bpy
from mathutils import Quaternion, Vector

argv = sys.argv[sys.argv.index("--") + 1:]
zip_path, insect, outdir = argv[:3]
ct = argv[3] if len(argv) > 3 and argv[3] != "-" else None
figure = argv[4] if len(argv) > 4 else None

bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_enable(module="voxrig_blender")
import voxrig_blender.live as live  # noqa: E402


def setup_render(scene, w, h, samples):
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = w, h
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    world = bpy.data.worlds.new("w")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.9, 0.92, 0.95, 1)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.6
    scene.world = world


def camera(scene, target, direction, distance, lens=50):
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    scene.collection.objects.link(cam)
    cam.location = target + direction.normalized() * distance
    cam.rotation_euler = (target - cam.location).to_track_quat("-Z", "Y").to_euler()
    cam.data.lens = lens
    cam.data.clip_end = 100 * distance
    scene.camera = cam
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (math.radians(35), math.radians(15), math.radians(40))
    scene.collection.objects.link(sun)
    return cam


def sticks(scene, arm, only=None):
    """Thin emissive cylinders along the posed bones (what the viewport shows as the armature);
    `only`: a name prefix the bones drawn have (a generated rig's DEF- bones)."""
    mat = bpy.data.materials.new("bone")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.remove(nodes["Principled BSDF"])
    em = nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (1.0, 0.45, 0.05, 1)
    em.inputs["Strength"].default_value = 3.0
    mat.node_tree.links.new(em.outputs[0], nodes["Material Output"].inputs["Surface"])
    made = []
    for pb in arm.pose.bones:
        if (pb.parent is None and only is None) or (only is not None and not pb.name.startswith(only)):
            continue
        h, t = arm.matrix_world @ pb.head, arm.matrix_world @ pb.tail
        bpy.ops.mesh.primitive_cylinder_add(radius=0.9, depth=(t - h).length, location=(h + t) / 2, vertices=12)
        c = bpy.context.active_object
        c.rotation_mode = "QUATERNION"
        c.rotation_quaternion = Vector((0, 0, 1)).rotation_difference(t - h)
        c.data.materials.append(mat)
        made.append(c)
        bpy.ops.mesh.primitive_uv_sphere_add(radius=1.8, location=t, segments=12, ring_count=8)
        bpy.context.active_object.data.materials.append(mat)
        made.append(bpy.context.active_object)
    return made


def render(scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    print("wrote", path)


# The insect, at rest and posed.
scene = bpy.context.scene
setup_render(scene, 560, 400, 48)
assert bpy.ops.voxrig.import_volume(filepath=insect) == {"FINISHED"}
arm = bpy.context.view_layer.objects.active
st = live.state(arm)
arm.voxrig.density = 1.5  # half translucent: the bones show through
centre = Vector((64.0, 64.0, 60.0))
camera(scene, centre, Vector((0.9, -1.3, 0.55)), 260)
made = sticks(scene, arm)
render(scene, os.path.join(outdir, "blender_insect_rest.png"))
for o in made:
    bpy.data.objects.remove(o)
# Three legs and an antenna turned, as an animator would turn them in the viewport.
names = set(j["name"] for j in st.joints)
turns = {"front_down_2.1": ((1, 0, 0), 45), "back_down.1": ((1, 0, 0), -40), "front_down_4.1": ((0, 1, 0), -35),
         "left_up.1": ((0, 1, 0), 30)}
for n, (axis, deg) in turns.items():
    if n in names:
        arm.pose.bones[n].rotation_quaternion = Quaternion(axis, math.radians(deg))
bpy.context.view_layer.update()  # live regrowth
made = sticks(scene, arm)
render(scene, os.path.join(outdir, "blender_insect_posed.png"))

# The skull CT: the object at 226 HU regrown from its rig, with the grey grid beside density.
if ct:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.preferences.addon_enable(module="voxrig_blender")
    scene = bpy.context.scene
    setup_render(scene, 480, 400, 32)
    assert bpy.ops.voxrig.import_volume(filepath=ct, threshold=226.0) == {"FINISHED"}
    arm = bpy.context.view_layer.objects.active
    st = live.state(arm)
    arm.voxrig.density = 2.0  # the CT bone preset colours it (import's default for a CT at 226 HU)
    w = st.tree.nodes["world"]
    centre = Vector(((w[:, 0].min() + w[:, 0].max()) / 2, (w[:, 1].min() + w[:, 1].max()) / 2,
                     (w[:, 2].min() + w[:, 2].max()) / 2))
    camera(scene, centre, Vector((0.8, -1.0, 0.35)), 620)
    render(scene, os.path.join(outdir, "blender_skull.png"))
    assert bpy.ops.voxrig.add_cut_plane() == {"FINISHED"}  # through the centre, normal +x: the left half goes
    render(scene, os.path.join(outdir, "blender_skull_cut.png"))

# The figure as a Rigify metarig; Rigify's generated rig turned by its FK controls.
if figure:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.preferences.addon_enable(module="voxrig_blender")
    scene = bpy.context.scene
    setup_render(scene, 560, 440, 48)
    assert bpy.ops.voxrig.import_volume(filepath=figure, template="HUMANOID", thinness=2.0) == {"FINISHED"}
    meta = bpy.context.view_layer.objects.active
    meta.voxrig.density = 0.5  # the deform bones show through
    assert bpy.ops.pose.rigify_generate() == {"FINISHED"}
    rig = meta.data.rigify_target_rig
    pbs = rig.pose.bones
    for side in ("L", "R"):
        pbs["upper_arm_parent." + side]["IK_FK"] = 1.0
        pbs["thigh_parent." + side]["IK_FK"] = 1.0
    turns = {"forearm_fk.L": ((1, 0, 0), 70), "upper_arm_fk.R": ((1, 0, 0), -40), "thigh_fk.L": ((1, 0, 0), -50),
             "shin_fk.L": ((1, 0, 0), 60)}
    for n, (axis, deg) in turns.items():
        pbs[n].rotation_mode = "QUATERNION"
        pbs[n].rotation_quaternion = Quaternion(axis, math.radians(deg))
    bpy.context.view_layer.update()
    bpy.context.view_layer.objects.active = rig
    assert bpy.ops.voxrig.regrow() == {"FINISHED"}
    rig.hide_render = True
    w = live.state(meta).tree.nodes["world"]
    centre = Vector(((w[:, 0].min() + w[:, 0].max()) / 2, (w[:, 1].min() + w[:, 1].max()) / 2,
                     (w[:, 2].min() + w[:, 2].max()) / 2))
    camera(scene, centre, Vector((0.35, -1.0, 0.25)), 290)
    sticks(scene, rig, only="DEF-")
    render(scene, os.path.join(outdir, "blender_figure_rigify.png"))
