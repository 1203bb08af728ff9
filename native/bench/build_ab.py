"""The prototype builds of one frame's export, one after another against side by side (``native.build_in_parallel``),
alternating in one Blender process: wall and CPU seconds of each (issue 21's sync phase).

    blender -b --factory-startup -noaudio --python native/bench/build_ab.py -- FILE FRAME ROOT [MODULE_DIR] [--reps 5]

Exports FILE's frame as the engine does (``engine.export_frame`` inside a 1-sample render), then builds its
prototypes ``--reps`` times each way (Scene.build in turn; ``build_in_parallel`` with one job per core),
alternating, and prints the medians with min-max and whether the two ways' Accels have the same figures (all but
the seconds and the ``peak_*`` memory counters, which builds running at once share).
"""
import os
import statistics
import sys
import time

argv = sys.argv[sys.argv.index("--") + 1:]
path, frame, root = argv[0], int(argv[1]), argv[2]
rest = argv[3:]
mod = rest.pop(0) if rest and not rest[0].startswith("--") else os.path.join(root, "build", "python")
reps = int(rest[rest.index("--reps") + 1]) if "--reps" in rest else 5

import bpy  # noqa: E402

sys.path[:0] = [os.path.join(root, "addon"), mod]
import stbvh_render  # noqa: E402
if not hasattr(bpy.types.Scene, "stbvh"):
    stbvh_render.register()
from stbvh_render import native as N  # noqa: E402

bpy.ops.wm.open_mainfile(filepath=path)
sc = bpy.context.scene
sc.render.engine = "STBVH"
sc.render.use_motion_blur = True
sc.stbvh.samples, sc.stbvh.use_denoising = 1, False
sc.frame_set(frame)
real = N.build_accel


def probe(stbvh, ex, **kw):
    steps = N.build_requests(stbvh, ex, [None] * len(ex.prototypes))
    batch = steps.send(None)
    workers = N.build_workers(0, len(batch))
    times = {"one after another": [], "side by side": []}
    figures = {}
    for rep in range(reps):
        for way in (times if rep % 2 == 0 else list(times)[::-1]):
            t0, c0 = time.perf_counter(), time.process_time()
            if way == "side by side":
                accels = N.build_in_parallel(stbvh, batch, workers, lambda f: True, method="stbvh", width=8, threads=0)
            else:
                accels = [s.build(method="stbvh", width=8, threads=0) for s, _ in batch]
            times[way].append((time.perf_counter() - t0, time.process_time() - c0))
            # the trees' figures; peak_* are the builder's memory counters, which builds running at once share
            figures[way] = [{k: v for k, v in dict(a.stats).items() if "seconds" not in k and not k.startswith("peak_")}
                            for a in accels]
    print("BUILD_AB %d prototypes, %d triangles, %d jobs side by side, load %s" % (
        len(batch), sum(n for _, n in batch), workers, open("/proc/loadavg").read().split()[:3]))
    for way, v in times.items():
        w, c = [x for x, _ in v], [y for _, y in v]
        print("BUILD_AB %-18s wall %.3f s (%.3f-%.3f), CPU %.3f s (%.3f-%.3f)" % (
            way, statistics.median(w), min(w), max(w), statistics.median(c), min(c), max(c)))
    a, b = figures["one after another"], figures["side by side"]
    differ = sorted({k for x, y in zip(a, b) for k in set(x) | set(y) if x.get(k) != y.get(k)})
    print("BUILD_AB same figures:", not differ, "(differing: %s)" % ", ".join(differ) if differ else "", flush=True)
    return real(stbvh, ex, **kw)


N.build_accel = probe
bpy.ops.render.render(write_still=False)
os._exit(0)
