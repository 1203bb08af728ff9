"""Spinning wheel and scene-sync figures of issue 11, through the add-on in Blender (printed, never asserted).

    blender -b --factory-startup -noaudio --python native/bench/bench_wheel_blender.py -- [--spp N] [--objects N] [--repeat N] [--only wheel|truck|sync]

1. The spinning wheel of tests/blender/test_instancing.py (six spokes, 150 degrees during the shutter) rendered
   by STBVH with vertex baking at 2, 9 and 33 steps, transform motion at 3 samples (the default), Auto, and by
   Cycles at its default (3 transform samples) and at motion_steps 4 (17): tile RMSE (4x4-pixel tile means)
   and plain RMSE against an STBVH reference with 129 vertex steps at 4x the samples, the STBVH
   acceleration-structure bytes (top-level tree + geometry + prototypes) and render wall time.
2. The same table for CesiumMilkTruck (../shared/scenes) with its wheels spinning as fast (`--only truck`).
3. Scene sync: N objects (default 8,000) linked to one mesh, half of them moving, 1 sample: wall time of the
   whole render for STBVH (and its phases: motion sampling, export, build, render) and for Cycles, the engines
   alternating --repeat times (default 5) in one process; medians. Each engine's own time (STBVH's render(),
   Cycles' update() + render()) is told apart from Blender's around it.
"""

import math
import os
import sys
import tempfile
import time

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "tests", "blender"))
sys.path.insert(0, os.path.join(ROOT, "build", "python"))

import addon_testlib as lib  # noqa: E402
import test_instancing as wheel  # noqa: E402
import test_shading_vs_cycles as cmp  # noqa: E402
from stbvh_render import engine  # noqa: E402
from stbvh_render import native as addon_native  # noqa: E402
from stbvh_render.sync import objects as sync_objects  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
SPP = int(args[args.index("--spp") + 1]) if "--spp" in args else 64
OBJECTS = int(args[args.index("--objects") + 1]) if "--objects" in args else 8000
REPEAT = int(args[args.index("--repeat") + 1]) if "--repeat" in args else 5
TMP = tempfile.mkdtemp(prefix="stbvh_wheel_")


def render(sc, eng, name, spp, seed=0):
    cmp.SAMPLES = spp
    t0 = time.perf_counter()
    img = cmp._render(sc, eng, os.path.join(TMP, name + ".exr"), seed=seed)
    wall = time.perf_counter() - t0
    st = dict(engine.LAST.get("stats", {}).get("accel", {})) if eng == "STBVH" else {}
    return img, wall, st


def rmse(a, b):
    return float(np.sqrt(((a[..., :3] - b[..., :3]) ** 2).mean()))


def truck_scene(turn_per_frame=math.radians(300)):
    """CesiumMilkTruck (../shared/scenes) standing still, its two wheel sets spinning about their axles at
    `turn_per_frame` (150 degrees during the 0.5-frame shutter, as the wheel), grey diffuse, seen from the
    side with a sun and a grey world."""
    from test_addon_gltf import import_gltf
    sc = import_gltf("CesiumMilkTruck.glb")
    sc.render.resolution_x, sc.render.resolution_y = 128, 72
    for ob in [o for o in sc.objects if o.type == "CAMERA"]:
        bpy.data.objects.remove(ob, do_unlink=True)
    for name in ("Wheels", "Wheels.001"):
        w = bpy.data.objects[name]
        w.animation_data_clear()
        w.rotation_mode = "XYZ"  # the glTF quaternion turns about the local z axis (the axle)
        lib.key_linear(w, "rotation_euler", [(1, 0.0), (11, 10 * turn_per_frame)], index=2)
    cmp.grey_everything(sc)
    lib.add_camera(sc, location=(7.5, 0.0, 1.4), look_at=(0.0, 0.0, 1.1), lens=35.0)
    wheel.add_sun(sc, 60, 70)
    world = bpy.data.worlds.new("World")
    world.color = (0.2, 0.2, 0.2)
    world.use_nodes = False
    sc.world = world
    sc.view_settings.view_transform = "Standard"
    sc.render.engine = "STBVH"
    sc.stbvh.use_denoising = False  # the renderer's own noise and time
    sc.stbvh.samples, sc.stbvh.max_bounces = 16, 4  # the defaults the bench's figures were taken with
    sc.frame_set(5)
    # the wheels fill the bottom 30% of the rows (Blender's rows are bottom-up)
    return sc, [bpy.data.objects["Wheels"], bpy.data.objects["Wheels.001"]], (0.0, 0.3)


def wheel_scene():
    return wheel.wheel_scene(), [bpy.data.objects["Wheel"]], (0.0, 1.0)


def rotor_figures(make_scene, title):
    """The table of one rotor scene: the spinning objects baked, as transforms, Auto, and Cycles."""
    real = sync_objects.is_rigid_instance
    sc, spinners, band = make_scene()

    def each(fn):
        for ob in spinners:
            fn(ob)
    sync_objects.is_rigid_instance = lambda tr: False
    each(lambda ob: lib.fixed(ob, 129))
    ref, _, _ = render(sc, "STBVH", "ref129", 4 * SPP)
    rows = []
    for n in (2, 9, 33):
        each(lambda ob: lib.fixed(ob, n))
        rows.append(("STBVH vertex baking, %d steps" % n,) + render(sc, "STBVH", "bake%d" % n, SPP))
    sync_objects.is_rigid_instance = real
    each(lambda ob: setattr(ob.stbvh, "steps_mode", "DEFAULT"))
    rows.append(("STBVH transform motion, 3 samples (default)",) + render(sc, "STBVH", "transform3", SPP))

    def auto(ob):
        lib.auto(ob, 0.5)
        ob.stbvh.auto_tolerance_unit = "PIXELS"
    each(auto)
    rows.append(("STBVH Auto (0.5 px)",) + render(sc, "STBVH", "auto", SPP))
    each(lambda ob: setattr(ob.stbvh, "steps_mode", "DEFAULT"))
    rows.append(("Cycles default (3 transform samples)",) + render(sc, "CYCLES", "cycles1", SPP))
    each(lambda ob: setattr(ob.cycles, "motion_steps", 4))
    rows.append(("Cycles motion_steps 4 (17 samples)",) + render(sc, "CYCLES", "cycles4", SPP))
    print("\n#### %s, %dx%d, %d spp (reference: STBVH 129 vertex steps, %d spp)\n" % (
        title, sc.render.resolution_x, sc.render.resolution_y, SPP, 4 * SPP))
    h = ref.shape[0]
    lo, hi = int(round(band[0] * h)), int(round(band[1] * h))
    print("| render | tile RMSE vs ref | RMSE vs ref | tile RMSE, rows %d-%d%% (spinning parts) | accel bytes "
          "(tree + geometry + prototypes) | wall s |" % (100 * band[0], 100 * band[1]))
    print("|---|---:|---:|---:|---:|---:|")
    for name, img, wall, st in rows:
        total = st.get("total_bytes", st.get("bytes", 0) + st.get("geometry_bytes", 0)) if st else None
        print("| %s | %.5f | %.5f | %.5f | %s | %.2f |" % (
            name, cmp.tile_rmse(img, ref), rmse(img, ref), cmp.tile_rmse(img[lo:hi], ref[lo:hi]),
            "-" if total is None else "%d" % total, wall))


def sync_figures(n):
    sc = lib.fresh_scene(res=(64, 48))
    cube = lib.add_cube(sc, "Shared", size=0.3)
    me = cube.data
    side = int(math.ceil(math.sqrt(n)))
    for i in range(1, n):
        ob = bpy.data.objects.new("Obj%05d" % i, me)
        sc.collection.objects.link(ob)
        ob.location = ((i % side) * 0.5 - side * 0.25, (i // side) * 0.5, 0.0)
        if i % 2:
            lib.key_linear(ob, "location", [(1, ob.location[0]), (11, ob.location[0] + 2.0)], index=0)
    lib.add_camera(sc, location=(0, -side * 0.6, side * 0.4), look_at=(0, side * 0.25, 0), lens=35.0)
    sun = bpy.data.lights.new("Sun", "SUN")
    sc.collection.objects.link(bpy.data.objects.new("Sun", sun))
    sc.frame_set(5)
    sc.stbvh.samples = 1
    sc.cycles.samples = 1
    sc.cycles.use_denoising = False
    sc.cycles.device = "CPU"
    phases = {}

    def timed(name, fn):
        def wrapper(*a, **kw):
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                phases.setdefault(name, []).append(time.perf_counter() - t0)
        return wrapper

    real_export, real_build = engine.export_frame, addon_native.build_accel

    def export(*a, **kw):
        ex = real_export(*a, **kw)
        if ex is not None:
            phases.setdefault("sampling", []).append(ex.settings["sampling_seconds"])
        return ex
    engine.export_frame = timed("export", export)
    addon_native.build_accel = timed("build", real_build)
    # Where each engine's own code starts and ends inside bpy.ops.render.render: STBVH's render(), Cycles'
    # update() (engine.reset) and render(); the rest is Blender's (render depsgraph, result, post-processing).
    import cycles.engine as cycles_engine
    marks = {}

    def marked(mod, name, label):
        real = getattr(mod, name)

        def wrapper(*a, **kw):
            marks[label + "_in"] = time.perf_counter()
            try:
                return real(*a, **kw)
            finally:
                marks[label + "_out"] = time.perf_counter()
        setattr(mod, name, wrapper)
        return real
    real_render = marked(engine, "render", "stbvh")
    real_reset = marked(cycles_engine, "reset", "cycles_update")
    real_cycles_render = marked(cycles_engine, "render", "cycles_render")
    out = {"STBVH": [], "CYCLES": []}
    native = {"build_native": [], "render": []}
    for _ in range(REPEAT):  # alternating, so that neither engine pays the process's first-render costs alone
        for eng in ("STBVH", "CYCLES"):
            sc.render.engine = eng
            sc.render.filepath = os.path.join(TMP, "sync_" + eng)
            marks.clear()
            t0 = time.perf_counter()
            bpy.ops.render.render(write_still=False)
            t1 = time.perf_counter()
            out[eng].append(t1 - t0)
            first, last = ("stbvh_in", "stbvh_out") if eng == "STBVH" else ("cycles_update_in", "cycles_render_out")
            phases.setdefault(eng + " engine", []).append(marks[last] - marks[first])
            phases.setdefault(eng + " blender", []).append((t1 - t0) - (marks[last] - marks[first]))
            if eng == "STBVH":
                st = engine.LAST.get("stats", {})
                native["build_native"].append(st.get("accel", {}).get("build_seconds", float("nan")))
                native["render"].append(st.get("render_seconds", float("nan")))
    engine.export_frame, addon_native.build_accel, engine.render = real_export, real_build, real_render
    cycles_engine.reset, cycles_engine.render = real_reset, real_cycles_render
    st = engine.LAST.get("stats", {})
    med = {k: float(np.median(v)) for k, v in list(out.items()) + list(phases.items()) + list(native.items())}
    print("\n#### Scene sync: %d objects sharing one mesh, half moving, 1 sample, %dx%d (median of %d, "
          "engines alternating)\n" % (n, sc.render.resolution_x, sc.render.resolution_y, REPEAT))
    print("| figure | seconds |\n|---|---:|")
    print("| STBVH whole render (wall) | %.2f |" % med["STBVH"])
    print("| Cycles whole render (wall) | %.2f |" % med["CYCLES"])
    print("| STBVH / Cycles | %.2f |" % (med["STBVH"] / med["CYCLES"]))
    print("| STBVH engine (render(): sampling, export, build, render, result) | %.2f |" % med["STBVH engine"])
    print("| Cycles engine (update() + render(): sync and render) | %.2f |" % med["CYCLES engine"])
    print("| STBVH engine / Cycles engine | %.2f |" % (med["STBVH engine"] / med["CYCLES engine"]))
    print("| Blender around STBVH's render() | %.2f |" % med["STBVH blender"])
    print("| Blender around Cycles' update() and render() | %.2f |" % med["CYCLES blender"])
    print("| STBVH motion sampling (centre pass + frame_set per time + matrices) | %.2f |" % med["sampling"])
    print("| STBVH export (tracks to prototypes and instances) | %.2f |" % (med["export"] - med["sampling"]))
    print("| STBVH build (prototypes + top level, from Python) | %.3f |" % med["build"])
    print("| STBVH build (native, top level) | %.3f |" % med["build_native"])
    print("| STBVH render (native) | %.3f |" % med["render"])
    print("| STBVH rest of render() (result, stats) | %.2f |" % (
        med["STBVH engine"] - med["export"] - med["build"] - med["render"]))
    print("| prototypes / instances | %s / %s |" % (st.get("accel", {}).get("prototypes"), st.get("accel", {}).get("instances")))
    print("all runs: STBVH %s, Cycles %s" % (["%.2f" % x for x in out["STBVH"]], ["%.2f" % x for x in out["CYCLES"]]))


ONLY = args[args.index("--only") + 1] if "--only" in args else ""
if ONLY in ("", "wheel"):
    rotor_figures(wheel_scene, "Spinning wheel")
if ONLY in ("", "truck"):
    rotor_figures(truck_scene, "CesiumMilkTruck, wheels spinning 150 degrees per shutter")
if ONLY in ("", "sync"):
    sync_figures(OBJECTS)
