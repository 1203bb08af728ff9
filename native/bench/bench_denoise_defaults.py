"""Which STBVH sample count gives Cycles-like noise after denoising, in what time (issue 20, the defaults).

    /work/main/build/venv-bpy45/bin/python native/bench/bench_denoise_defaults.py [RES_X RES_Y]
    blender -b --factory-startup -noaudio --python native/bench/bench_denoise_defaults.py -- [RES_X RES_Y]

The scene of tests/blender/test_denoise_cycles.py (floor, red box, rough gold and chrome spheres, sun and
world; 12 bounces) at 160x120. Cycles at its defaults (adaptive sampling to a noise threshold of 0.01,
at most 4096 samples, OpenImageDenoise with albedo and normal, Accurate prefilter), then STBVH with Denoise
at 32 ... 256 spp; each engine against its own 1024-spp undenoised reference (another seed). Prints
seconds (render, as the engines report) and RMSE (pixels and 8x8 tiles) per row, and writes
build/bench_denoise_defaults.json. Cycles' default row needs a Cycles with OIDN (Blender 4.5; Debian's
3.4 has none: that row then runs without the denoiser and says so).
"""

import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "tests", "blender"))
sys.path.insert(0, os.path.join(ROOT, "build", "python"))

import bpy  # noqa: E402

import test_denoise_cycles as t  # noqa: E402  (its scene and helpers)

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
RES = (int(args[0]), int(args[1])) if len(args) >= 2 else (160, 120)
REF = 1024


def timed(f, *a, **k):
    t0 = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t0


def main():
    out_dir = os.path.join(ROOT, "build", "bench_denoise")
    os.makedirs(out_dir, exist_ok=True)
    sc = t.make_scene()
    sc.render.resolution_x, sc.render.resolution_y = RES
    rows = []
    ref_c, sec = timed(t.cycles_render, sc, os.path.join(out_dir, "c_ref.exr"), REF, False, seed=7)
    print("Cycles reference %d spp: %.1f s" % (REF, sec), flush=True)
    c = t.lib.cycles_recipe(sc, 4096, 0)
    c.use_adaptive_sampling = True
    c.adaptive_threshold, c.adaptive_min_samples = 0.01, 0
    oidn = t.cycles_has_oidn()
    c.use_denoising = oidn
    if oidn:
        c.denoiser, c.denoising_input_passes, c.denoising_prefilter = "OPENIMAGEDENOISE", "RGB_ALBEDO_NORMAL", "ACCURATE"
    img, sec = timed(t.render_exr, sc, os.path.join(out_dir, "c_default.exr"))
    rows.append({"engine": "cycles", "setting": "defaults (adaptive 0.01, max 4096%s)" % (", OIDN" if oidn else
                                                                                        ", NO denoiser here"),
                 "seconds": sec, "rmse": t.rmse(img, ref_c), "tile_rmse": t.tile_rmse(img, ref_c)})
    print(rows[-1], flush=True)
    ref_s, sec = timed(t.stbvh_render, sc, os.path.join(out_dir, "s_ref.exr"), REF, False, seed=7)
    print("STBVH reference %d spp: %.1f s" % (REF, sec), flush=True)
    for spp in (32, 64, 128, 256):
        img, sec = timed(t.stbvh_render, sc, os.path.join(out_dir, "s_%d.exr" % spp), spp, True)
        rows.append({"engine": "stbvh", "setting": "%d spp, Denoise" % spp, "seconds": sec,
                     "rmse": t.rmse(img, ref_s), "tile_rmse": t.tile_rmse(img, ref_s)})
        print(rows[-1], flush=True)
    result = {"blender": bpy.app.version_string, "resolution": RES, "reference_spp": REF, "rows": rows}
    with open(os.path.join(ROOT, "build", "bench_denoise_defaults.json"), "w") as f:
        json.dump(result, f, indent=1)
    print("\n%-8s %-44s %8s %8s %10s" % ("engine", "setting", "seconds", "RMSE", "tile RMSE"))
    for r in rows:
        print("%-8s %-44s %8.2f %8.5f %10.5f" % (r["engine"], r["setting"], r["seconds"], r["rmse"], r["tile_rmse"]))


main()
