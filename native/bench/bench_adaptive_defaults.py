"""Render time and error of both engines at their defaults, with adaptive sampling (issue 21 item 5, issue 20's
defaults): does STBVH with Cycles' Max Samples default (4096) stay comparable with Cycles?

    /work/main/build/venv-bpy45/bin/python native/bench/bench_adaptive_defaults.py [RES_X RES_Y]
    blender -b --factory-startup -noaudio --python native/bench/bench_adaptive_defaults.py -- [RES_X RES_Y]

The scene of tests/blender/test_denoise_cycles.py (floor, red box, rough gold and chrome spheres, area light and
world; 12 bounces), 160x120 by default. Rows, one after the other in one process:
- Cycles at its defaults: adaptive sampling, Noise Threshold 0.01, Min Samples automatic, Max Samples 4096,
  OpenImageDenoise when this Cycles has it (Blender 4.5; Debian's 3.4 has none: said in the row);
- STBVH adaptive 0.01, Max Samples 4096, Denoise (what 4096 as the default would give);
- STBVH adaptive 0.01, Max Samples 128, Denoise (the default: see the README);
- STBVH 128 fixed samples, Denoise (the default before adaptive sampling);
- both engines adaptive 0.01, Max 4096, no denoiser (equal quality: the noise threshold; Cycles' mean
  samples per pixel from its Debug Sample Count pass, one more render).
Each against its own engine's 1024-spp undenoised reference (another seed): seconds (the whole F12 as the
caller sees it), mean samples per pixel where known, RMSE of pixels, of 8x8 tiles and of display-referred
pixels (the Standard view's sRGB encoding of [0, 1]-clipped values: what the artist sees; the scene-linear
pixel RMSE is set by a few pixels of the light's reflection in the chrome sphere). Writes
build/bench_adaptive_defaults.json. STBVH_BENCH_REUSE=1 reuses the references of an earlier run.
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
REF = int(os.environ.get("STBVH_BENCH_REF", "1024"))
REUSE = os.environ.get("STBVH_BENCH_REUSE") == "1"  # reuse the references of an earlier run


def load_exr(path):
    import numpy as np
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        return px.reshape(h, w, 4)[..., :3].astype(np.float64)
    finally:
        bpy.data.images.remove(img)


def timed(f, *a, **k):
    t0 = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t0


def cycles_adaptive(sc, path, denoise):
    c = t.lib.cycles_recipe(sc, 4096, 0)
    c.use_adaptive_sampling = True
    c.adaptive_threshold, c.adaptive_min_samples, c.time_limit = 0.01, 0, 0.0
    c.use_denoising = denoise
    if denoise:
        c.denoiser, c.denoising_input_passes, c.denoising_prefilter = "OPENIMAGEDENOISE", "RGB_ALBEDO_NORMAL", "ACCURATE"
    return t.render_exr(sc, path)


def cycles_mean_spp(sc, out_dir):
    """Cycles' mean samples per pixel of the last adaptive settings: its Debug Sample Count pass (samples /
    max samples) through the compositor, in one more render of the same seed."""
    import blender_versions
    vl = sc.view_layers[0]
    vl.cycles.pass_debug_sample_count = True
    undo = blender_versions.composite_pass(sc, "Debug Sample Count")
    sc.render.use_compositing = True
    try:
        counts = t.render_exr(sc, os.path.join(out_dir, "c_count.exr"))
    finally:
        undo()
        vl.cycles.pass_debug_sample_count = False
    return float(counts[..., 0].mean() * sc.cycles.samples)


def stbvh_run(sc, path, samples, denoise, adaptive):
    from stbvh_render import engine
    sc.render.engine = "STBVH"
    s = sc.stbvh
    s.samples, s.seed, s.use_denoising = samples, 0, denoise
    s.use_adaptive_sampling = adaptive
    s.adaptive_threshold, s.adaptive_min_samples, s.time_limit = 0.01, 0, 0.0
    px = t.render_exr(sc, path)
    assert engine.LAST["status"] == "finished", engine.LAST
    if denoise:
        assert engine.LAST["stats"].get("denoised") is True, engine.LAST["reports"]
    return px, engine.LAST["stats"]["render"].get("mean_samples")


def main():
    out_dir = os.path.join(ROOT, "build", "bench_adaptive")
    os.makedirs(out_dir, exist_ok=True)
    sc = t.make_scene()
    sc.render.resolution_x, sc.render.resolution_y = RES
    oidn = t.cycles_has_oidn()
    rows = []

    def row(engine, setting, img, sec, ref, spp=None):
        rows.append({"engine": engine, "setting": setting, "seconds": sec, "mean_spp": spp,
                     "rmse": t.rmse(img, ref), "tile_rmse": t.tile_rmse(img, ref),
                     "display_rmse": t.rmse(t.display_referred(img), t.display_referred(ref))})
        print(rows[-1], flush=True)

    refs = {}
    for engine, render in (("c", t.cycles_render), ("s", t.stbvh_render)):
        path = os.path.join(out_dir, "%s_ref_%dx%d_%d.exr" % (engine, RES[0], RES[1], REF))
        if REUSE and os.path.exists(path):  # the reference of an earlier run (same scene, size and samples)
            refs[engine] = load_exr(path)
            print("%s reference %d spp: reused %s" % (engine, REF, path), flush=True)
            continue
        refs[engine], sec = timed(render, sc, path, REF, False, seed=7)
        print("%s reference %d spp: %.1f s" % (engine, REF, sec), flush=True)
    ref_c, ref_s = refs["c"], refs["s"]
    img, sec = timed(cycles_adaptive, sc, os.path.join(out_dir, "c_default.exr"), oidn)
    row("cycles", "defaults (adaptive 0.01, max 4096%s)" % (", OIDN" if oidn else ", NO denoiser here"), img, sec,
        ref_c)
    (img, spp), sec = timed(stbvh_run, sc, os.path.join(out_dir, "s_ad_dn.exr"), 4096, True, True)
    row("stbvh", "adaptive 0.01, max 4096, Denoise", img, sec, ref_s, spp)
    (img, spp), sec = timed(stbvh_run, sc, os.path.join(out_dir, "s_128_ad_dn.exr"), 128, True, True)
    row("stbvh", "adaptive 0.01, max 128, Denoise (the default)", img, sec, ref_s, spp)
    (img, spp), sec = timed(stbvh_run, sc, os.path.join(out_dir, "s_128_dn.exr"), 128, True, False)
    row("stbvh", "128 fixed, Denoise (the old default)", img, sec, ref_s, spp)
    img, sec = timed(cycles_adaptive, sc, os.path.join(out_dir, "c_ad.exr"), False)
    row("cycles", "adaptive 0.01, max 4096, no denoiser", img, sec, ref_c, cycles_mean_spp(sc, out_dir))
    (img, spp), sec = timed(stbvh_run, sc, os.path.join(out_dir, "s_ad.exr"), 4096, False, True)
    row("stbvh", "adaptive 0.01, max 4096, no denoiser", img, sec, ref_s, spp)
    result = {"blender": bpy.app.version_string, "resolution": RES, "reference_spp": REF, "rows": rows}
    with open(os.path.join(ROOT, "build", "bench_adaptive_defaults.json"), "w") as f:
        json.dump(result, f, indent=1)
    print("\n%-8s %-44s %8s %8s %8s %10s %13s" % ("engine", "setting", "seconds", "spp", "RMSE", "tile RMSE",
                                                  "display RMSE"))
    for r in rows:
        print("%-8s %-44s %8.2f %8s %8.5f %10.5f %13.5f" % (r["engine"], r["setting"], r["seconds"],
                                                           "%.0f" % r["mean_spp"] if r["mean_spp"] else "-",
                                                           r["rmse"], r["tile_rmse"], r["display_rmse"]))


main()
