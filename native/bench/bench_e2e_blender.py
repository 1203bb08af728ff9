"""End-to-end frame time against Cycles through the add-on in Blender (printed, never asserted; issue 12).

    blender -b --factory-startup -noaudio --python native/bench/bench_e2e_blender.py -- [--spp N] [--reps N]
        [--res W H] [--bounces N] [--model NAME.glb --frame F]

The scene is blend_scenes/make_walker.py's skinned CesiumMan walking on a ground under a sun and a world,
motion blur over one frame. Each repetition renders it with Cycles (its defaults: 3 deformation samples)
and with STBVH twice: the walker at the scene default (3 fixed steps) and at Auto (tolerance 0.002, 49
dense samples, as make_walker.py sets it). Both engines render the same samples and bounces; wall time of
the whole `render.render` call (motion sampling, export, build and render for STBVH; sync, BVH and render
for Cycles), alternated in one run so machine load hits both alike. Printed: the medians, the spread, the
STBVH/Cycles time ratios, and STBVH's render-phase seconds (the rest is sampling, export and build).

With --model, the scene is instead a real animated glTF model of ../shared/scenes (e.g. the textured
CesiumMilkTruck.glb) at frame F, framed from the front-right above, on a ground under the same sun and world;
STBVH renders it at the scene default steps, with Texture Filtering on (the default) and off (point lookups,
as Cycles). One STBVH render before the repetitions makes the linear copies of the sRGB textures
(linear_texture_copy.h) and is timed apart; the repetitions find them, as every later frame of an animation.
"""

import os
import statistics
import sys
import time

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
for p in (os.path.join(ROOT, "blend_scenes"), os.path.join(ROOT, "addon"), os.path.join(ROOT, "build", "python")):
    sys.path.insert(0, p)

import make_walker  # noqa: E402
import scene_lib  # noqa: E402
import shared_scenes  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def _arg(name, default, n=1):
    if name not in args:
        return default
    i = args.index(name)
    vals = [int(v) for v in args[i + 1:i + 1 + n]]
    return vals[0] if n == 1 else tuple(vals)


SPP, REPS, BOUNCES = _arg("--spp", 32), _arg("--reps", 3), _arg("--bounces", 8)
RES = _arg("--res", (320, 240), 2)
MODEL = args[args.index("--model") + 1] if "--model" in args else None
FRAME = _arg("--frame", 10)


def build_model_scene(name, res, frame):
    """A glTF model of ../shared/scenes framed by its bounds at `frame`, with a ground, a sun and a world."""
    import numpy as np
    from mathutils import Vector
    for a, t in (("bool", bool), ("int", int), ("float", float), ("object", object)):
        if a not in np.__dict__:
            setattr(np, a, t)  # Debian Blender 3.4's glTF importer still uses these numpy aliases
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene_lib.register_addon()
    sc = bpy.context.scene
    bpy.ops.import_scene.gltf(filepath=os.path.join(shared_scenes.scenes_dir(), name))
    sc.frame_set(frame)
    dg = bpy.context.evaluated_depsgraph_get()
    pts = [ob.evaluated_get(dg).matrix_world @ Vector(c) for ob in sc.objects if ob.type == "MESH"
           for c in ob.evaluated_get(dg).bound_box]
    lo = Vector([min(p[i] for p in pts) for i in range(3)])
    hi = Vector([max(p[i] for p in pts) for i in range(3)])
    centre, radius = (lo + hi) / 2, (hi - lo).length / 2
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    sc.collection.objects.link(cam)
    cam.location = centre + Vector((0.9, -2.2, 0.8)).normalized() * radius * 2.6
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
    sc.camera = cam
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy, sun.rotation_euler = 3.0, (0.6, 0.2, 0.8)
    sc.collection.objects.link(sun)
    sc.world = bpy.data.worlds.new("world")
    sc.world.use_nodes = True
    sc.world.node_tree.nodes["Background"].inputs[0].default_value = (0.3, 0.35, 0.4, 1.0)
    bpy.ops.mesh.primitive_plane_add(size=radius * 20, location=(centre.x, centre.y, lo.z))
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = res[0], res[1], 100
    sc.render.use_motion_blur = True
    return sc


def set_walker_steps(scene, mode):
    for ob in scene.objects:
        if ob.type == "MESH" and ob.name != "Ground":
            if mode == "AUTO":
                scene_lib.set_steps(ob, "AUTO", tolerance=0.002, dense=49)
            else:
                ob.stbvh.steps_mode = "DEFAULT"


def render_seconds(scene, engine_name):
    scene.render.engine = engine_name
    scene.render.filepath = os.path.join(bpy.app.tempdir, "e2e_%s.png" % engine_name)
    t = time.perf_counter()
    bpy.ops.render.render(write_still=False)
    return time.perf_counter() - t


def main():
    if MODEL:
        scene = build_model_scene(MODEL, RES, FRAME)
    else:
        scene_lib.register_addon()
        scene = make_walker.build_walker(make_walker.DEFAULTS["model"], RES, SPP, make_walker.DEFAULTS["frame"])
    c = scene.cycles
    c.device, c.samples, c.use_adaptive_sampling, c.use_denoising = "CPU", SPP, False, False
    c.max_bounces = BOUNCES
    scene.stbvh.samples, scene.stbvh.max_bounces = SPP, BOUNCES
    scene.stbvh.use_denoising = False  # against Cycles without its denoiser
    from stbvh_render import engine
    runs = (("stbvh_default", "DEFAULT"), ("stbvh_unfiltered", "DEFAULT")) if MODEL else \
        (("stbvh_default", "DEFAULT"), ("stbvh_auto", "AUTO"))
    if MODEL:  # the first render of the process makes the linear texture copies that later ones find
        first = render_seconds(scene, "STBVH")
        print("first STBVH render (makes the texture copies): %.2f s, render phase %.2f s" % (
            first, engine.LAST["stats"]["render"]["seconds"]), flush=True)
    times = {"cycles": [], **{key: [] for key, _ in runs}}
    render_phase = {key: [] for key, _ in runs}
    for rep in range(REPS):
        times["cycles"].append(render_seconds(scene, "CYCLES"))
        for key, mode in runs:
            set_walker_steps(scene, mode)
            scene.stbvh.texture_differentials = key != "stbvh_unfiltered"
            times[key].append(render_seconds(scene, "STBVH"))
            assert engine.LAST["status"] == "finished", engine.LAST
            render_phase[key].append(engine.LAST["stats"]["render"]["seconds"])
            print("  %s: %s" % (key, engine.LAST["stats"]["steps_summary"]), flush=True)
        print("rep %d: " % rep + ", ".join("%s %.2f s" % (k, v[-1]) for k, v in times.items()), flush=True)
    med = {k: statistics.median(v) for k, v in times.items()}
    print("\nEnd to end, %s %dx%d, %d spp, %d bounces, %d repetitions (median, min-max):" % (
        "%s frame %d" % (MODEL, FRAME) if MODEL else "walker", RES[0], RES[1], SPP, BOUNCES, REPS))
    for k, v in times.items():
        extra = ""
        if k in render_phase:
            extra = "; render phase %.2f s, sampling+export+build %.2f s; time / Cycles %.2f" % (
                statistics.median(render_phase[k]), med[k] - statistics.median(render_phase[k]), med[k] / med["cycles"])
        print("  %-14s %.2f s (%.2f-%.2f)%s" % (k, med[k], min(v), max(v), extra))


main()
