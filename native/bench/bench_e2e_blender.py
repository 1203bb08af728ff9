"""End-to-end frame time against Cycles through the add-on in Blender (printed, never asserted; issue 12).

    blender -b --factory-startup -noaudio --python native/bench/bench_e2e_blender.py -- [--spp N] [--reps N]
        [--res W H] [--bounces N]

The scene is blend_scenes/make_walker.py's skinned CesiumMan walking on a ground under a sun and a world,
motion blur over one frame. Each repetition renders it with Cycles (its defaults: 3 deformation samples)
and with STBVH twice: the walker at the scene default (3 fixed steps) and at Auto (tolerance 0.002, 49
dense samples, as make_walker.py sets it). Both engines render the same samples and bounces; wall time of
the whole `render.render` call (motion sampling, export, build and render for STBVH; sync, BVH and render
for Cycles), alternated in one run so machine load hits both alike. Printed: the medians, the spread, the
STBVH/Cycles time ratios, and STBVH's render-phase seconds (the rest is sampling, export and build).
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

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def _arg(name, default, n=1):
    if name not in args:
        return default
    i = args.index(name)
    vals = [int(v) for v in args[i + 1:i + 1 + n]]
    return vals[0] if n == 1 else tuple(vals)


SPP, REPS, BOUNCES = _arg("--spp", 32), _arg("--reps", 3), _arg("--bounces", 8)
RES = _arg("--res", (320, 240), 2)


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
    scene_lib.register_addon()
    scene = make_walker.build_walker(make_walker.DEFAULTS["model"], RES, SPP, make_walker.DEFAULTS["frame"])
    c = scene.cycles
    c.device, c.samples, c.use_adaptive_sampling, c.use_denoising = "CPU", SPP, False, False
    c.max_bounces = BOUNCES
    scene.stbvh.samples, scene.stbvh.max_bounces = SPP, BOUNCES
    from stbvh_render import engine
    times = {"cycles": [], "stbvh_default": [], "stbvh_auto": []}
    render_phase = {"stbvh_default": [], "stbvh_auto": []}
    for rep in range(REPS):
        times["cycles"].append(render_seconds(scene, "CYCLES"))
        for key, mode in (("stbvh_default", "DEFAULT"), ("stbvh_auto", "AUTO")):
            set_walker_steps(scene, mode)
            times[key].append(render_seconds(scene, "STBVH"))
            assert engine.LAST["status"] == "finished", engine.LAST
            render_phase[key].append(engine.LAST["stats"]["render"]["seconds"])
            print("  %s: %s" % (key, engine.LAST["stats"]["steps_summary"]), flush=True)
        print("rep %d: " % rep + ", ".join("%s %.2f s" % (k, v[-1]) for k, v in times.items()), flush=True)
    med = {k: statistics.median(v) for k, v in times.items()}
    print("\nEnd to end, walker %dx%d, %d spp, %d bounces, %d repetitions (median, min-max):" % (
        RES[0], RES[1], SPP, BOUNCES, REPS))
    for k, v in times.items():
        extra = ""
        if k in render_phase:
            extra = "; render phase %.2f s, sampling+export+build %.2f s; time / Cycles %.2f" % (
                statistics.median(render_phase[k]), med[k] - statistics.median(render_phase[k]), med[k] / med["cycles"])
        print("  %-14s %.2f s (%.2f-%.2f)%s" % (k, med[k], min(v), max(v), extra))


main()
