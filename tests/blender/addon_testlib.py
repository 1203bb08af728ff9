"""Helpers of the add-on tests (run inside blender -b): register the add-on, build tiny scenes."""

import math
import os
import sys

import bpy
import pytest

#: True inside PyPI's bpy module (the official Blender as a Python module): it has no executable to start
#: and no window, so the tests that launch `blender` or open a window run in Debian's Blender only.
BPY_MODULE = not bpy.app.binary_path
#: Marks a test that starts a Blender executable or needs a window.
needs_executable = pytest.mark.skipif(
    BPY_MODULE, reason="the bpy module has no Blender executable or window; runs in Debian's Blender 3.4")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ADDON_DIR = os.path.join(ROOT, "addon")
BLEND_SCENES = os.path.join(ROOT, "blend_scenes")
for _p in (ADDON_DIR, BLEND_SCENES):
    if _p not in sys.path:
        sys.path.insert(0, _p)


def ensure_addon():
    import stbvh_render
    if not hasattr(bpy.types.Scene, "stbvh"):
        stbvh_render.register()
    return stbvh_render


def fresh_scene(res=(32, 24)):
    """An empty scene with a camera, the STBVH engine and tiny resolution."""
    ensure_addon()
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    scene.render.engine = "STBVH"
    scene.stbvh.use_denoising = False  # tests measure the renderer; the denoise tests switch it on
    scene.stbvh.samples, scene.stbvh.max_bounces = 16, 4  # the defaults before issue 20: the tests' figures
    scene.stbvh.use_adaptive_sampling = False  # fixed sample counts, as cycles_recipe (the adaptive tests switch it on)
    scene.render.resolution_x, scene.render.resolution_y = res
    scene.render.resolution_percentage = 100
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = 0.5
    set_position(scene, "CENTER")
    scene.frame_start, scene.frame_end = 1, 100
    if hasattr(scene, "cycles"):  # the recipe's clamps off (cycles_recipe): STBVH reads them from scene.cycles too
        scene.cycles.sample_clamp_direct = scene.cycles.sample_clamp_indirect = 0.0
    return scene


def cycles_recipe(scene, samples, seed=0):
    """Switch to Cycles with the comparison recipe of ../shared/notes/cycles-conventions.md: CPU, the given
    samples and seed, no adaptive sampling, denoising or clamping, the Blackman-Harris filter of width 1.5
    (STBVH's), two fixed threads. Bounces, caustics and the output format stay the caller's."""
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device, c.samples, c.seed = "CPU", samples, seed
    c.use_adaptive_sampling = c.use_denoising = False
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.pixel_filter_type, c.filter_width = "BLACKMAN_HARRIS", 1.5
    scene.render.threads_mode, scene.render.threads = "FIXED", 2
    return c


def comparison_settings(scene):
    """What both engines render the Cycles comparisons with: the Blackman-Harris filter of width 1.5, no
    dither, the Standard view transform, Cycles' bounce limits (12 in all; diffuse 4, glossy 4, transmission
    12, transparent 8; STBVH reads them from ``scene.cycles``) and STBVH's Max Bounces 12. Returns
    ``scene.cycles``."""
    scene.render.filter_size = 1.5
    scene.render.dither_intensity = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    c = scene.cycles
    c.max_bounces, c.diffuse_bounces, c.glossy_bounces = 12, 4, 4
    c.transmission_bounces, c.transparent_max_bounces = 12, 8
    scene.stbvh.max_bounces = 12
    return c


def set_position(scene, position):
    if hasattr(scene.render, "motion_blur_position"):
        scene.render.motion_blur_position = position
    else:
        scene.cycles.motion_blur_position = position


def add_camera(scene, location=(0, -10, 0), look_at=(0, 0, 0), lens=35.0):
    from mathutils import Vector
    cam = bpy.data.cameras.new("Cam")
    cam.lens = lens
    ob = bpy.data.objects.new("Cam", cam)
    scene.collection.objects.link(ob)
    ob.location = location
    ob.rotation_euler = (Vector(look_at) - Vector(location)).to_track_quat("-Z", "Y").to_euler()
    scene.camera = ob
    return ob


def collection_instances(scene, source, collection, prefix, n):
    """Move ``source`` into a new collection named ``collection`` and add ``n`` empties instancing it,
    named prefix00, prefix01, ...; returns them (linked to the scene, at the origin)."""
    coll = bpy.data.collections.new(collection)
    scene.collection.objects.unlink(source)
    coll.objects.link(source)
    empties = []
    for i in range(n):
        e = bpy.data.objects.new("%s%02d" % (prefix, i), None)
        e.instance_type = "COLLECTION"
        e.instance_collection = coll
        scene.collection.objects.link(e)
        empties.append(e)
    return empties


def add_cube(scene, name="Cube", size=1.0, location=(0, 0, 0)):
    import bmesh
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=size)
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    ob = bpy.data.objects.new(name, me)
    scene.collection.objects.link(ob)
    ob.location = location
    return ob


def add_grid(scene, name="Grid", x=10, y=10, size=1.0):
    import bmesh
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=x, y_segments=y, size=size)
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    ob = bpy.data.objects.new(name, me)
    scene.collection.objects.link(ob)
    return ob


def key_linear(ob, path, keys, index=-1):
    """Keyframes (frame, value) with LINEAR interpolation and extrapolation."""
    import scene_lib
    scene_lib.linear_keys(ob, path, keys, index)


def fixed(ob, n):
    ob.stbvh.steps_mode = "FIXED"
    ob.stbvh.steps = n


def auto(ob, tol, dense=49):
    ob.stbvh.steps_mode = "AUTO"
    ob.stbvh.auto_tolerance = tol
    ob.stbvh.auto_max_steps = dense


def sample(scene, **kw):
    """Run the add-on's sampler outside render() (scene.frame_set re-evaluates)."""
    from stbvh_render import dump as addon_dump
    from stbvh_render.motion import sampler as motion_sampler
    from stbvh_render.motion import times as motion_times
    dg = bpy.context.evaluated_depsgraph_get()
    shutter = motion_times.shutter_from_scene(scene)
    res = motion_sampler.sample_scene(dg, addon_dump.scene_frame_setter(scene), shutter,
                                      camera_object=scene.camera, **kw)
    return res, {t.name: t for t in res.tracks}


def expected_frame(f, tau, shutter, position):
    """The conventions note: frame = f + delta + (2 tau - 1) shutter / 2."""
    delta = {"START": shutter / 2, "END": -shutter / 2}.get(position, 0.0)
    return f + delta + (2 * tau - 1) * shutter / 2


def rotz(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def hair_object(scene, count=10):
    """Particle hair converted to a Curves object (the 3.3+ hair type)."""
    import bmesh
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=1, y_segments=1, size=1.0)
    me = bpy.data.meshes.new("Scalp")
    bm.to_mesh(me)
    bm.free()
    scalp = bpy.data.objects.new("Scalp", me)
    scene.collection.objects.link(scalp)
    scalp.modifiers.new("hair", "PARTICLE_SYSTEM")
    ps = scalp.particle_systems[0].settings
    ps.type, ps.count, ps.hair_length, ps.hair_step = "HAIR", count, 0.5, 4
    bpy.context.view_layer.objects.active = scalp
    scalp.select_set(True)
    assert bpy.ops.curves.convert_from_particle_system() == {"FINISHED"}
    hair = [o for o in bpy.data.objects if o.type == "CURVES"][0]
    bpy.data.objects.remove(scalp, do_unlink=True)
    return hair
