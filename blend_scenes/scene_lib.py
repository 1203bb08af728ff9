"""Builders of the demo and test scenes, run inside ``blender -b --factory-startup``.

Each ``make_*.py`` script calls one builder and saves the .blend given after
``--``. Geometry is made with bmesh (no operator context needed). Per-object
STBVH settings are set only when the add-on's properties are registered
(the scripts register the add-on from ../addon first).
"""

import math
import os
import sys

import bpy
import bmesh
from mathutils import Matrix, Vector

HERE = os.path.dirname(os.path.abspath(__file__))
ADDON_DIR = os.path.join(os.path.dirname(HERE), "addon")


def register_addon():
    """Register the add-on from the repository (idempotent)."""
    if ADDON_DIR not in sys.path:
        sys.path.insert(0, ADDON_DIR)
    import stbvh_render
    if not hasattr(bpy.types.Scene, "stbvh"):
        stbvh_render.register()
    return stbvh_render


def parse_args(defaults):
    """Arguments after ``--``: the output path, then --key value pairs (ints/floats/str)."""
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    opts = dict(defaults)
    out = None
    i = 0
    while i < len(argv):
        a = argv[i]
        if a.startswith("--"):
            key = a[2:].replace("-", "_")
            val = argv[i + 1]
            cur = opts.get(key)
            opts[key] = type(cur)(val) if cur is not None and not isinstance(cur, bool) else val
            i += 2
        else:
            out = a
            i += 1
    if out is None:
        raise SystemExit("usage: blender -b --factory-startup --python SCRIPT -- out.blend [--key value ...]")
    return out, opts


def empty_scene(name="Scene"):
    """Remove everything from the factory scene."""
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.materials, bpy.data.cameras, bpy.data.lights,
                 bpy.data.actions):
        for block in list(coll):
            coll.remove(block)
    scene = bpy.context.scene
    scene.name = name
    return scene


def material(name, color, emission=None, strength=1.0):
    """A Principled BSDF material with a base colour (and optional emission)."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.8
    for key in ("Specular", "Specular IOR Level"):  # 3.x / 4.x: a plain diffuse look
        if key in bsdf.inputs:
            bsdf.inputs[key].default_value = 0.0
    if emission is not None:
        key = "Emission Color" if "Emission Color" in bsdf.inputs else "Emission"
        bsdf.inputs[key].default_value = (*emission, 1.0)
        bsdf.inputs["Emission Strength"].default_value = strength
    mat.diffuse_color = (*color, 1.0)
    return mat


def diffuse_material(name, color):
    """A Diffuse BSDF material (exact agreement tests with Cycles)."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (*color, 1.0)
    nt.links.new(d.outputs["BSDF"], out.inputs["Surface"])
    mat.diffuse_color = (*color, 1.0)
    return mat


def mesh_object(name, bm, materials=(), parent=None, collection=None):
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    for m in materials:
        me.materials.append(m)
    ob = bpy.data.objects.new(name, me)
    (collection or bpy.context.scene.collection).objects.link(ob)
    if parent is not None:
        ob.parent = parent
    return ob


def bm_box(size=(1, 1, 1), center=(0, 0, 0), mat_index=0, bm=None):
    bm = bm or bmesh.new()
    geom = bmesh.ops.create_cube(bm, size=1.0)
    verts = [g for g in geom["verts"]]
    bmesh.ops.transform(bm, verts=verts, matrix=Matrix.Translation(center) @
                        Matrix.Diagonal((*size, 1.0)))
    for f in {f for v in verts for f in v.link_faces}:
        f.material_index = mat_index
    return bm


def bm_cylinder(radius=1.0, depth=1.0, segments=24, matrix=None, mat_index=0, bm=None):
    bm = bm or bmesh.new()
    geom = bmesh.ops.create_cone(bm, cap_ends=True, cap_tris=False, segments=segments,
                                 radius1=radius, radius2=radius, depth=depth)
    verts = geom["verts"]
    if matrix is not None:
        bmesh.ops.transform(bm, verts=verts, matrix=matrix)
    for f in {f for v in verts for f in v.link_faces}:
        f.material_index = mat_index
    return bm


def bm_sphere(radius=1.0, center=(0, 0, 0), mat_index=0, bm=None, subdiv=2):
    bm = bm or bmesh.new()
    geom = bmesh.ops.create_icosphere(bm, subdivisions=subdiv, radius=radius)
    verts = geom["verts"]
    bmesh.ops.translate(bm, verts=verts, vec=Vector(center))
    for f in {f for v in verts for f in v.link_faces}:
        f.material_index = mat_index
    return bm


def bm_grid(x=20, y=20, size=2.0):
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=x, y_segments=y, size=size)
    return bm


def action_fcurves(id_data):
    """The F-curves animating a datablock: ``action.fcurves`` up to 4.x; 5.0's layered actions keep them in
    the channel bag of the datablock's action slot."""
    anim = id_data.animation_data
    if hasattr(anim.action, "fcurves"):
        return anim.action.fcurves
    from bpy_extras import anim_utils
    return anim_utils.action_get_channelbag_for_slot(anim.action, anim.action_slot).fcurves


def all_fcurves(action):
    """Every F-curve of an action: ``action.fcurves`` up to 4.x; in 5.0's layered actions, those of every
    channel bag of every strip."""
    if hasattr(action, "fcurves"):
        return list(action.fcurves)
    return [fc for layer in action.layers for strip in layer.strips for bag in strip.channelbags
            for fc in bag.fcurves]


def linear_keys(ob, path, frames_values, index=-1):
    """Keyframes with LINEAR interpolation (and linear extrapolation)."""
    for frame, value in frames_values:
        setattr(ob, path, value) if index < 0 else getattr(ob, path).__setitem__(index, value)
        ob.keyframe_insert(path, index=index, frame=frame)
    for fc in action_fcurves(ob):
        if fc.data_path == path:
            fc.extrapolation = "LINEAR"
            for k in fc.keyframe_points:
                k.interpolation = "LINEAR"


def set_steps(ob, mode, steps=3, tolerance=0.01, dense=49, deform=True):
    s = ob.stbvh
    s.steps_mode = mode
    s.steps = steps
    s.auto_tolerance = tolerance
    s.auto_max_steps = dense
    s.use_deform_blur = deform


def camera(location, look_at, lens=35.0, name="Camera"):
    cam = bpy.data.cameras.new(name)
    cam.lens = lens
    ob = bpy.data.objects.new(name, cam)
    bpy.context.scene.collection.objects.link(ob)
    ob.location = location
    direction = Vector(look_at) - Vector(location)
    ob.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    bpy.context.scene.camera = ob
    return ob


def light(kind, location, energy, rotation=(0, 0, 0), name=None, size=1.0, color=(1, 1, 1)):
    la = bpy.data.lights.new(name or kind.title(), kind)
    la.energy = energy
    la.color = color
    if kind == "AREA":
        la.size = size
    elif kind in ("POINT", "SPOT"):
        la.shadow_soft_size = size
    ob = bpy.data.objects.new(name or kind.title(), la)
    bpy.context.scene.collection.objects.link(ob)
    ob.location = location
    ob.rotation_euler = rotation
    return ob


def world(color, strength=1.0):
    w = bpy.context.scene.world or bpy.data.worlds.new("World")
    bpy.context.scene.world = w
    w.use_nodes = True
    bg = w.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (*color, 1.0)
    bg.inputs["Strength"].default_value = strength
    w.color = color
    return w


def render_settings(scene, res=(320, 180), samples=16, shutter=0.5, position="CENTER",
                    frames=(1, 48), frame=1):
    r = scene.render
    r.engine = "STBVH"
    scene.stbvh.use_denoising = False  # the demo and the bench report measure the renderer's own noise
    r.resolution_x, r.resolution_y = res
    r.resolution_percentage = 100
    r.use_motion_blur = True
    r.motion_blur_shutter = shutter
    if hasattr(r, "motion_blur_position"):
        r.motion_blur_position = position
    elif hasattr(scene, "cycles"):
        scene.cycles.motion_blur_position = position
    scene.frame_start, scene.frame_end = frames
    scene.frame_set(frame)
    scene.stbvh.samples = samples
    scene.stbvh.max_bounces = 2
    scene.view_settings.view_transform = "Standard"
    r.dither_intensity = 0.0


# ---------------------------------------------------------------------------
# Scenes
# ---------------------------------------------------------------------------

def static_set(size=14.0):
    """Ground, rails, a back wall and some pillars: static objects (1 step each)."""
    grey = material("SetGrey", (0.45, 0.45, 0.42))
    rail = material("Rail", (0.25, 0.22, 0.2))
    wall = material("Wall", (0.6, 0.35, 0.25))
    ground = mesh_object("Ground", bm_box((size * 2, size, 0.2), (0, 0, -0.1)), [grey])
    rails = bm_box((size * 2, 0.08, 0.08), (0, -0.45, 0.04))
    bm_box((size * 2, 0.08, 0.08), (0, 0.45, 0.04), bm=rails)
    mesh_object("Rails", rails, [rail])
    bm = bm_box((size * 2, 0.3, 4.0), (0, 4.0, 2.0))
    for i in range(-3, 4):
        bm_box((0.5, 0.5, 3.0), (i * 3.0, 2.5, 1.5), bm=bm)
    mesh_object("BackWall", bm, [wall])
    return ground


def wheel_mesh(radius=0.4, width=0.12, mats=(0, 1)):
    """A wheel about the local Y axis: tyre, hub and four spokes in a contrasting colour."""
    rot = Matrix.Rotation(math.pi / 2, 4, "X")
    bm = bm_cylinder(radius, width, 24, rot, mat_index=mats[0])
    for k in range(2):
        a = k * math.pi / 2
        m = Matrix.Rotation(a, 4, "Y")
        geom = bmesh.ops.create_cube(bm, size=1.0)
        verts = geom["verts"]
        bmesh.ops.transform(bm, verts=verts, matrix=Matrix.Translation((0, -width * 0.6, 0)) @ m @
                            Matrix.Diagonal((radius * 1.9, 0.06, 0.06, 1.0)))
        for f in {f for v in verts for f in v.link_faces}:
            f.material_index = mats[1]
    return bm


def build_demo(res=(320, 180), samples=16, frame=12):
    """A cart whose wheels spin fast (Auto: many steps) while the body translates (2 steps)."""
    scene = empty_scene("Demo")
    static_set()
    body_mat = material("TrainRed", (0.7, 0.08, 0.05))
    tyre = material("Tyre", (0.05, 0.05, 0.05))
    spoke = material("Spoke", (0.9, 0.75, 0.1))
    lamp = material("Lamp", (1, 1, 0.8), emission=(1.0, 0.9, 0.6), strength=8.0)
    bm = bm_box((2.6, 0.9, 0.8), (0, 0, 0.9))
    bm_box((0.8, 0.9, 0.6), (-0.9, 0, 1.6), bm=bm)   # cabin
    bm_box((0.15, 0.3, 0.2), (1.35, 0, 1.0), mat_index=1, bm=bm)  # head lamp
    body = mesh_object("Body", bm, [body_mat, lamp])
    speed = 0.25  # units per frame
    linear_keys(body, "location", [(0, (-3.0, 0, 0)), (48, (-3.0 + 48 * speed, 0, 0))])
    set_steps(body, "AUTO", tolerance=0.002, dense=49)
    radius = 0.4
    # rolling wheels turn speed / radius rad per frame; the demo spins them 4x faster
    # (a wheel slipping on the rail) so that one shutter sweeps a large arc
    spin = 4.0 * speed / radius
    wheels = []
    for i, (x, y) in enumerate([(-0.85, -0.52), (0.85, -0.52), (-0.85, 0.52), (0.85, 0.52)]):
        w = mesh_object("Wheel.%d" % i, wheel_mesh(radius, mats=(0, 1)), [tyre, spoke], parent=body)
        w.location = (x, y, radius)
        if y > 0:
            w.scale = (1, -1, 1)  # spokes outside on both sides
        linear_keys(w, "rotation_euler", [(0, 0.0), (48, 48 * spin)], index=1)
        set_steps(w, "AUTO", tolerance=0.001, dense=49)
        wheels.append(w)
    camera((-0.6, -5.2, 1.5), (0.2, 0, 0.75), lens=40)
    light("SUN", (0, 0, 10), 3.0, rotation=(math.radians(40), 0, math.radians(30)), name="Sun")
    light("AREA", (0, -3, 5), 300.0, rotation=(math.radians(30), 0, 0), name="Area", size=3.0)
    world((0.35, 0.45, 0.6), 0.6)
    render_settings(scene, res=res, samples=samples, shutter=0.5, frame=frame)
    return scene


def build_rotor(res=(160, 120), samples=8, frame=5):
    """A three-blade propeller spinning 1/3 turn per frame on a static hub and mast."""
    scene = empty_scene("Rotor")
    blade_mat = material("Blade", (0.85, 0.85, 0.9))
    hub_mat = material("Hub", (0.2, 0.2, 0.25))
    bm = bmesh.new()
    for k in range(3):
        geom = bmesh.ops.create_cube(bm, size=1.0)
        bmesh.ops.transform(bm, verts=geom["verts"], matrix=Matrix.Rotation(k * 2 * math.pi / 3, 4, "Z") @
                            Matrix.Translation((0.9, 0, 0)) @ Matrix.Diagonal((1.6, 0.18, 0.03, 1)))
    rotor = mesh_object("Rotor", bm, [blade_mat])
    rotor.location = (0, 0, 2.0)
    linear_keys(rotor, "rotation_euler", [(0, 0.0), (48, 48 * 2 * math.pi / 3)], index=2)
    set_steps(rotor, "AUTO", tolerance=0.01, dense=49)
    mast = bm_cylinder(0.1, 2.0, 12, Matrix.Translation((0, 0, 1.0)))
    bm_cylinder(0.15, 0.15, 16, Matrix.Translation((0, 0, 2.0)), bm=mast)
    mesh_object("Mast", mast, [hub_mat])
    mesh_object("Ground", bm_box((10, 10, 0.2), (0, 0, -0.1)), [material("Ground", (0.12, 0.2, 0.1))])
    camera((0, -3.0, 4.0), (0, 0, 1.9), lens=35)
    light("SUN", (0, 0, 10), 3.0, rotation=(math.radians(20), 0, 0), name="Sun")
    world((0.4, 0.5, 0.7), 0.5)
    render_settings(scene, res=res, samples=samples, frame=frame)
    return scene


def build_spinner(res=(160, 120), samples=8, frame=5, turns=3.0):
    """The rotor's three blades skinned to one armature bone that turns `turns` times per frame: a rigid
    motion delivered as deformation (both engines bake it per step; Cycles interpolates the vertices linearly
    between its motion steps, so it needs many of them), on a static mast."""
    scene = empty_scene("Spinner")
    bm = bmesh.new()
    for k in range(3):
        geom = bmesh.ops.create_cube(bm, size=1.0)
        bmesh.ops.transform(bm, verts=geom["verts"], matrix=Matrix.Rotation(k * 2 * math.pi / 3, 4, "Z") @
                            Matrix.Translation((0.9, 0, 0)) @ Matrix.Diagonal((1.6, 0.18, 0.03, 1)))
    rotor = mesh_object("Rotor", bm, [material("Blade", (0.85, 0.85, 0.9))])
    rotor.location = (0, 0, 2.0)
    arm = bpy.data.armatures.new("SpinRig")
    rig = bpy.data.objects.new("SpinRig", arm)
    scene.collection.objects.link(rig)
    rig.location = (0, 0, 2.0)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    bone = arm.edit_bones.new("Spin")
    bone.head, bone.tail = (0, 0, 0), (0, 0, 0.5)  # bone Y = world Z: turning about Y spins the blades
    bpy.ops.object.mode_set(mode="OBJECT")
    group = rotor.vertex_groups.new(name="Spin")
    group.add(list(range(len(rotor.data.vertices))), 1.0, "REPLACE")
    mod = rotor.modifiers.new("Rig", "ARMATURE")
    mod.object = rig
    pb = rig.pose.bones["Spin"]
    pb.rotation_mode = "XYZ"
    for f in (0, 48):
        pb.rotation_euler = (0, f * turns * 2 * math.pi, 0)
        pb.keyframe_insert("rotation_euler", index=1, frame=f)
    for fc in action_fcurves(rig):
        fc.extrapolation = "LINEAR"
        for k in fc.keyframe_points:
            k.interpolation = "LINEAR"
    set_steps(rotor, "AUTO", tolerance=0.01, dense=129)
    mast = bm_cylinder(0.1, 2.0, 12, Matrix.Translation((0, 0, 1.0)))
    bm_cylinder(0.15, 0.15, 16, Matrix.Translation((0, 0, 2.0)), bm=mast)
    mesh_object("Mast", mast, [material("Hub", (0.2, 0.2, 0.25))])
    mesh_object("Ground", bm_box((10, 10, 0.2), (0, 0, -0.1)), [material("Ground", (0.12, 0.2, 0.1))])
    camera((0, -3.0, 4.0), (0, 0, 1.9), lens=35)
    light("SUN", (0, 0, 10), 3.0, rotation=(math.radians(20), 0, 0), name="Sun")
    world((0.4, 0.5, 0.7), 0.5)
    render_settings(scene, res=res, samples=samples, frame=frame)
    return scene


def build_wave(res=(160, 120), samples=8, frame=10):
    """A flag (subdivided grid) deformed by a Wave modifier: deformation blur, 9 fixed steps."""
    scene = empty_scene("Wave")
    flag = mesh_object("Flag", bm_grid(24, 16, 1.0), [material("Flag", (0.1, 0.3, 0.8))])
    flag.rotation_euler = (math.pi / 2, 0, 0)
    flag.location = (0, 0, 1.5)
    mod = flag.modifiers.new("Wave", "WAVE")
    mod.use_normal = False
    mod.use_x, mod.use_y = True, False   # a linear wave running along the flag
    mod.height = 0.2
    mod.width = 0.5
    mod.speed = 0.12
    mod.narrowness = 1.0
    mod.time_offset = -40.0              # the wave covers the flag from the first frame
    set_steps(flag, "FIXED", steps=9)
    mesh_object("Ground", bm_box((10, 10, 0.2), (0, 0, -0.1)), [material("Ground", (0.5, 0.5, 0.5))])
    camera((3.0, -3.2, 2.4), (0, 0, 1.4), lens=40)
    light("SUN", (0, 0, 10), 3.0, rotation=(math.radians(30), 0, math.radians(20)), name="Sun")
    world((0.4, 0.5, 0.7), 0.5)
    render_settings(scene, res=res, samples=samples, frame=frame)
    return scene


def build_crowd(res=(160, 120), samples=8, frame=6, count=12):
    """Linked copies of one figure walking in circles with fixed 1..9 steps, and a spinning hero (33)."""
    scene = empty_scene("Crowd")
    colors = [(0.8, 0.3, 0.2), (0.2, 0.7, 0.3), (0.2, 0.4, 0.8), (0.8, 0.7, 0.2)]
    mats = [material("Crowd%d" % i, c) for i, c in enumerate(colors)]
    bm = bm_box((0.3, 0.2, 0.7), (0, 0, 0.35))
    bm_sphere(0.15, (0, 0, 0.85), bm=bm)
    proto = bpy.data.meshes.new("Figure")
    bm.to_mesh(proto)
    bm.free()
    proto.materials.append(mats[0])
    step_choices = [1, 2, 3, 5, 9]
    for i in range(count):
        ob = bpy.data.objects.new("Walker.%02d" % i, proto)
        scene.collection.objects.link(ob)
        ob.material_slots[0].link = "OBJECT"
        ob.material_slots[0].material = mats[i % len(mats)]
        ang0 = 2 * math.pi * i / count
        r = 2.0 + 0.4 * (i % 3)
        # walk a circle: location keyed at 13 angles (Bezier between keys = curved path)
        for k in range(13):
            f = k * 4
            a = ang0 + 0.12 * f
            ob.location = (r * math.cos(a), r * math.sin(a), 0)
            ob.rotation_euler = (0, 0, a + math.pi / 2)
            ob.keyframe_insert("location", frame=f)
            ob.keyframe_insert("rotation_euler", frame=f)
        set_steps(ob, "FIXED", steps=step_choices[i % len(step_choices)])
    hero = mesh_object("Hero", bm_box((0.2, 1.6, 0.2), (0, 0, 0)), [material("Hero", (0.95, 0.95, 0.95))])
    bm2 = bm_box((1.6, 0.2, 0.2), (0, 0, 0))
    hero.location = (0, 0, 1.0)
    del bm2
    linear_keys(hero, "rotation_euler", [(0, 0.0), (48, 48 * math.pi * 0.5)], index=2)
    set_steps(hero, "FIXED", steps=33)
    mesh_object("Ground", bm_box((12, 12, 0.2), (0, 0, -0.1)), [material("Ground", (0.5, 0.5, 0.5))])
    camera((0, -7.0, 5.0), (0, 0, 0.5), lens=30)
    light("SUN", (0, 0, 10), 3.0, rotation=(math.radians(30), 0, math.radians(20)), name="Sun")
    world((0.4, 0.5, 0.7), 0.5)
    render_settings(scene, res=res, samples=samples, frame=frame)
    return scene


def save(path):
    path = os.path.abspath(path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    bpy.context.preferences.filepaths.save_version = 0  # no .blend1 backups
    bpy.ops.wm.save_as_mainfile(filepath=path, check_existing=False, compress=True)
    print("wrote", path)


#: Default arguments of the make_*.py scripts.
DEFAULTS = {
    "demo": {"res_x": 320, "res_y": 180, "samples": 64, "frame": 12},
    "rotor": {"res_x": 160, "res_y": 120, "samples": 8, "frame": 5},
    "spinner": {"res_x": 160, "res_y": 120, "samples": 8, "frame": 5},
    "wave": {"res_x": 160, "res_y": 120, "samples": 8, "frame": 10},
    "crowd": {"res_x": 160, "res_y": 120, "samples": 8, "frame": 6},
}
