"""A crowd of instanced animated characters through the add-on (issue 11): bytes and build time of one
deforming prototype plus per-copy transforms against every copy baked in world space (printed, never asserted).

    blender -b --factory-startup -noaudio --python native/bench/bench_crowd_blender.py -- [--copies N] [--repeat R]

The skinned CesiumMan (../shared/scenes, 4,672 triangles) walking, its armature and mesh in one collection,
instanced N times (default 1,000) by empties on a grid, every second copy moving; the scene default steps
(3 vertex steps, 3 transform samples). Both exports run the add-on's sampler and exporter
(engine.export_frame); "baked" switches off the split of deforming meshes (motion_tracks.SPLIT_DEFORMATION), so every
copy becomes its own world-space mesh with 3 steps, as before. The builds (addon_native.build_accel: prototypes and
top level) alternate R times (default 3); medians. Bytes are the accel's own stats.
"""

import os
import sys
import time

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "tests", "blender"))
sys.path.insert(0, os.path.join(ROOT, "build", "python"))

import addon_testlib as lib  # noqa: E402
from stbvh_render import engine  # noqa: E402
from stbvh_render import dump as addon_dump  # noqa: E402
from stbvh_render import native as addon_native  # noqa: E402
from stbvh_render.motion import tracks as motion_tracks  # noqa: E402
from stbvh_render.sync import scene as sync_scene  # noqa: E402
from test_shading_vs_cycles import cesium_man  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
COPIES = int(args[args.index("--copies") + 1]) if "--copies" in args else 1000
REPEAT = int(args[args.index("--repeat") + 1]) if "--repeat" in args else 3
FRAME = 10


def crowd(n):
    sc = cesium_man()
    coll = bpy.data.collections.new("Walker")
    for ob in [o for o in sc.objects if o.type in ("MESH", "ARMATURE")]:
        sc.collection.objects.unlink(ob)
        coll.objects.link(ob)
    side = int(np.ceil(np.sqrt(n)))
    for i in range(n):
        e = bpy.data.objects.new("Copy%04d" % i, None)
        e.instance_type, e.instance_collection = "COLLECTION", coll
        sc.collection.objects.link(e)
        e.location = (1.0 * (i % side), 1.5 * (i // side), 0.0)
        e.rotation_euler = (0.0, 0.0, 0.37 * i)
        if i % 2:
            lib.key_linear(e, "location", [(FRAME, e.location[0]), (FRAME + 1, e.location[0] + 0.5)], index=0)
    sc.frame_set(FRAME)
    return sc


def export(sc, split):
    motion_tracks.SPLIT_DEFORMATION = split
    try:
        t0 = time.perf_counter()
        ex = engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(sc))
        return ex, time.perf_counter() - t0
    finally:
        motion_tracks.SPLIT_DEFORMATION = True


def main():
    stbvh = addon_native.import_stbvh()
    sc = crowd(COPIES)
    modes = {}
    for name, split in (("instanced", True), ("baked", False)):
        ex, seconds = export(sc, split)
        modes[name] = {"ex": ex, "export": seconds, "build": [], "stats": None}
    for _ in range(REPEAT):
        for name, m in modes.items():
            t0 = time.perf_counter()
            accel = addon_native.build_accel(stbvh, m["ex"])
            m["build"].append(time.perf_counter() - t0)
            m["stats"] = dict(accel.stats)
            del accel
    print("\n#### Crowd: %d collection instances of CesiumMan (4,672 triangles, skinned walk), half moving, "
          "scene default steps (median of %d builds, alternating)\n" % (COPIES, REPEAT))
    inst, baked = modes["instanced"], modes["baked"]
    print("| figure | instanced | baked | instanced / baked |\n|---|---:|---:|---:|")
    for label, fmt in (("prototypes / instances", lambda m: "%d / %d" % (m["stats"]["prototypes"],
                                                                         m["stats"]["instances"])),
                       ("baked geometries", lambda m: "%d" % sum("instance" not in g for g in m["ex"].geometries))):
        print("| %s | %s | %s | |" % (label, fmt(inst), fmt(baked)))
    for label, key in (("top-level tree bytes", "bytes"),
                       ("geometry bytes (baked vertices + instances)", "geometry_bytes"),
                       ("prototype bytes (tree + vertex steps, once)", "prototype_bytes"),
                       ("**total bytes**", "total_bytes")):
        a, b = inst["stats"][key], baked["stats"][key]
        print("| %s | {:,} | {:,} | %s |".format(a, b) % (label, "%.4f" % (a / b) if b else ""))
    a, b = float(np.median(inst["build"])), float(np.median(baked["build"]))
    print("| build seconds (addon_native.build_accel, median) | %.3f | %.3f | %.4f |" % (a, b, a / b))
    print("| sampling + export seconds (export_frame, once) | %.2f | %.2f | %.4f |" % (
        inst["export"], baked["export"], inst["export"] / baked["export"]))
    print("builds: instanced %s, baked %s" % (["%.3f" % x for x in inst["build"]],
                                              ["%.3f" % x for x in baked["build"]]))
    print(sync_scene.steps_summary(inst["ex"]))


main()
