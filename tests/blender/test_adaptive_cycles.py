"""Adaptive sampling (Render > Sampling: Noise Threshold, Max/Min Samples, Time Limit) against Cycles' own.

A scene where it matters: a sunlit floor and table top (bright, flat: little noise per sample) and the
shadowed floor under the table, lit only by light bounced off the floor (dark and noisy); 64x48, 12 bounces.
Both engines render it with adaptive sampling at the same Noise Threshold (0.01, Min Samples automatic,
Max Samples STBVH_ADAPTIVE_MAX, 1024 by default) and with fixed samples for a reference
(STBVH_ADAPTIVE_REF, 1024, another seed). Compared:

- (a) the adaptive images' means (each engine's against the other's, and against the references);
- (b) the per-pixel sample counts, Cycles' Debug Sample Count pass read through the compositor for both
  engines: the mean samples per pixel, the means over the pixels Cycles stopped at its first check (flat) and
  over the others (noisy), and the share of pixels that stopped at the first check (Cycles' automatic Min
  Samples at 0.01: 64, first check after 80 samples), within stated bounds;
- (c) the residual noise: each adaptive image's RMSE against its own engine's reference;
- the render times at that equal quality (printed: each engine's time, and the ratio).

Also: the settings' defaults are Cycles' (adaptive on, 0.01, 0, 0), the sync turns them into the renderer's
settings (Cycles' automatic threshold for 0), and a Time Limit stops a long render.
"""

import math
import os
import sys
import time

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import blender_versions

RES = (64, 48)
THRESHOLD = 0.01
MAX = int(os.environ.get("STBVH_ADAPTIVE_MAX", "1024"))
REF = int(os.environ.get("STBVH_ADAPTIVE_REF", "1024"))
FIRST_CHECK = 80  # Cycles at 0.01: automatic Min Samples ceil(16 / 0.01^0.3) = 64, first check after 80 samples


def diffuse(name, color):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (*color, 1.0)
    nt.links.new(d.outputs["BSDF"], out.inputs["Surface"])
    del bsdf
    return mat


def make_scene():
    sc = lib.fresh_scene(RES)
    sc.render.use_motion_blur = False
    c = lib.comparison_settings(sc)
    lib.add_camera(sc, location=(0.0, -6.0, 1.4), look_at=(0.0, 0.0, 0.35), lens=35)
    floor = lib.add_grid(sc, "Floor", x=2, y=2, size=10.0)
    floor.data.materials.append(diffuse("Grey", (0.6, 0.6, 0.6)))
    top = lib.add_cube(sc, "Table", size=1.0, location=(0.0, 0.6, 0.7))
    top.scale = (2.4, 1.6, 0.06)
    top.data.materials.append(diffuse("White", (0.8, 0.8, 0.8)))
    back = lib.add_cube(sc, "Back", size=1.0, location=(0.0, 1.4, 0.35))
    back.scale = (2.4, 0.06, 0.7)  # closes the space under the table at the back: a dark corner
    back.data.materials.append(diffuse("White2", (0.8, 0.8, 0.8)))
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.03, 0.035, 0.045, 1.0)
    sc.world = world
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 3.0
    sun.data.angle = math.radians(2.0)
    sun.rotation_euler = (math.radians(30), 0.0, math.radians(20))
    sc.collection.objects.link(sun)
    sc.frame_set(1)
    return sc


def render_exr(sc, path):
    sc.render.image_settings.file_format = "OPEN_EXR"
    sc.render.image_settings.color_depth = "32"
    sc.render.filepath = path
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - t0
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        return px.reshape(h, w, 4)[..., :3].astype(np.float64), seconds
    finally:
        bpy.data.images.remove(img)


def set_engine(sc, engine, adaptive, samples, seed):
    if engine == "CYCLES":
        c = lib.cycles_recipe(sc, samples, seed)
        c.use_adaptive_sampling = adaptive
        c.adaptive_threshold, c.adaptive_min_samples, c.time_limit = THRESHOLD, 0, 0.0
    else:
        sc.render.engine = "STBVH"
        s = sc.stbvh
        s.samples, s.seed, s.use_denoising = samples, seed, False
        s.use_adaptive_sampling = adaptive
        s.adaptive_threshold, s.adaptive_min_samples, s.time_limit = THRESHOLD, 0, 0.0


def render(sc, engine, path, adaptive, samples, seed=0):
    """(image, seconds, samples per pixel or None). STBVH writes the Debug Sample Count pass in the same
    render (read from the engine's pass images); Cycles' pass is read through the compositor in a second
    render of the same seed (the timed render has no pass)."""
    set_engine(sc, engine, adaptive, samples, seed)
    vl = sc.view_layers[0]
    if engine == "STBVH":
        from stbvh_render import engine as stbvh_engine
        vl.cycles.pass_debug_sample_count = adaptive
        try:
            img, seconds = render_exr(sc, path)
        finally:
            vl.cycles.pass_debug_sample_count = False
        last = stbvh_engine.LAST
        assert last["status"] == "finished", last
        if not adaptive:
            return img, seconds, None
        assert "Debug Sample Count" in last["passes"], last["passes"]
        return img, seconds, last["pass_images"]["Debug Sample Count"][..., 0].astype(np.float64) * samples
    img, seconds = render_exr(sc, path)
    if not adaptive:
        return img, seconds, None
    vl.cycles.pass_debug_sample_count = True
    undo = blender_versions.composite_pass(sc, "Debug Sample Count")
    sc.render.use_compositing = True
    try:
        counts, _ = render_exr(sc, path.replace(".exr", "_count.exr"))
    finally:
        undo()
        vl.cycles.pass_debug_sample_count = False
    return img, seconds, counts[..., 0] * samples


def write_figures(name, figures):
    """Keep the figures in build/test_adaptive_cycles_<Blender version>.json (printed output is captured)."""
    import json
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    path = os.path.join(root, "build", "test_adaptive_cycles_%s.json" % bpy.app.version_string.split()[0])
    data = {}
    if os.path.exists(path):
        with open(path) as fh:
            data = json.load(fh)
    data[name] = dict(figures, blender=bpy.app.version_string, res=RES, threshold=THRESHOLD, max=MAX, ref=REF)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        json.dump(data, fh, indent=1)


def tiles(x, t=8):
    h, w = x.shape[0] // t, x.shape[1] // t
    return x[:h * t, :w * t].reshape(h, t, w, t, -1).mean(axis=(1, 3))


def rmse(a, b):
    return float(np.sqrt(((a - b) ** 2).mean()))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("adaptive")
    sc = make_scene()
    out = {}
    for engine in ("CYCLES", "STBVH"):
        out[engine] = {
            "ref": render(sc, engine, str(d / ("%s_ref.exr" % engine)), False, REF, seed=7)[0],
            "adaptive": render(sc, engine, str(d / ("%s_ad.exr" % engine)), True, MAX),
        }
    sc.render.engine = "STBVH"
    return out


def test_defaults_are_cycles():
    sc = lib.fresh_scene()
    bpy.ops.wm.read_homefile(use_empty=True)
    s = bpy.context.scene.stbvh
    assert (s.use_adaptive_sampling, round(s.adaptive_threshold, 6), s.adaptive_min_samples, s.time_limit) == \
        (True, 0.01, 0, 0.0)
    if hasattr(bpy.context.scene, "cycles"):
        c = bpy.context.scene.cycles
        assert (s.use_adaptive_sampling, s.adaptive_min_samples, s.time_limit) == \
            (c.use_adaptive_sampling, c.adaptive_min_samples, c.time_limit)
        assert abs(s.adaptive_threshold - c.adaptive_threshold) < 1e-9
    del sc


def test_sync_resolves_cycles_automatic_threshold():
    from stbvh_render.sync import scene as scene_sync
    sc = lib.fresh_scene()
    s = sc.stbvh
    s.use_adaptive_sampling, s.samples, s.adaptive_threshold, s.adaptive_min_samples = True, 200, 0.0, 0
    vl = sc.view_layers[0]
    st = scene_sync.render_settings(sc, vl)
    assert st["adaptive_threshold"] == pytest.approx(1.0 / 200) and st["adaptive_min_samples"] == 0
    s.samples = 4096  # max(0.001, 1 / samples)
    assert scene_sync.render_settings(sc, vl)["adaptive_threshold"] == pytest.approx(0.001)
    s.adaptive_threshold, s.adaptive_min_samples, s.time_limit = 0.05, 32, 2.5
    st = scene_sync.render_settings(sc, vl)
    assert (st["adaptive_threshold"], st["adaptive_min_samples"], st["time_limit"]) == \
        (pytest.approx(0.05), 32, 2.5)
    assert scene_sync.render_settings(sc, vl)["adaptive_bright_linear"] == (bpy.app.version >= (4, 0, 0))
    # the Rendered viewport (no view layer) keeps fixed samples and no time limit for now
    assert "adaptive_threshold" not in scene_sync.render_settings(sc, None)
    assert "time_limit" not in scene_sync.render_settings(sc, None)
    s.use_adaptive_sampling = False
    assert scene_sync.render_settings(sc, vl)["adaptive_threshold"] == 0.0


def test_time_limit_stops_the_render(tmp_path):
    from stbvh_render import engine as stbvh_engine
    sc = make_scene()
    set_engine(sc, "STBVH", False, 1 << 20, 0)
    sc.stbvh.time_limit = 1.0
    _, seconds = render_exr(sc, str(tmp_path / "limited.exr"))
    last = stbvh_engine.LAST
    assert last["status"] == "finished", last
    r = last["stats"]["render"]
    print("\nTime Limit 1 s: %d samples in %.2f s of rendering (%.2f s for the whole frame)"
          % (r["samples"], r["seconds"], seconds), file=sys.stderr)
    write_figures("time_limit", {"samples": r["samples"], "render_seconds": r["seconds"], "frame_seconds": seconds})
    assert 1.0 <= r["seconds"] < 2.5, r  # stops between tiles: about one pass late, more under load
    assert 0 < r["samples"] < 1 << 20, r


def test_adaptive_against_cycles(runs):
    c, s = runs["CYCLES"], runs["STBVH"]
    c_img, c_sec, c_n = c["adaptive"]
    s_img, s_sec, s_n = s["adaptive"]
    ref = c["ref"]
    # The regions by Cycles' own decision: the pixels it stopped at the first check (flat) and the others (noisy)
    flat = c_n <= FIRST_CHECK + 0.5
    noisy = ~flat
    f = {
        "mean_cycles": c_img.mean(), "mean_stbvh": s_img.mean(), "mean_ref_cycles": ref.mean(),
        "mean_ref_stbvh": s["ref"].mean(),
        "spp_cycles": c_n.mean(), "spp_stbvh": s_n.mean(),
        "spp_flat_cycles": c_n[flat].mean(), "spp_flat_stbvh": s_n[flat].mean(),
        "spp_noisy_cycles": c_n[noisy].mean(), "spp_noisy_stbvh": s_n[noisy].mean(),
        "first_check_share_cycles": (c_n <= FIRST_CHECK + 0.5).mean(),
        "first_check_share_stbvh": (s_n <= FIRST_CHECK + 0.5).mean(),
        "max_share_cycles": (c_n >= MAX - 0.5).mean(), "max_share_stbvh": (s_n >= MAX - 0.5).mean(),
        "rmse_cycles": rmse(c_img, ref), "rmse_stbvh": rmse(s_img, s["ref"]),
        "tile_rmse_cross": rmse(tiles(s_img), tiles(c_img)),
        "seconds_cycles": c_sec, "seconds_stbvh": s_sec,
    }
    f = {k: round(float(v), 5) for k, v in f.items()}
    write_figures("against_cycles", f)
    print("\nAdaptive sampling vs Cycles (Blender %s, %dx%d, threshold %g, max %d, refs %d spp):\n  %s\n"
          "  time at equal quality: STBVH %.2f s, Cycles %.2f s (STBVH / Cycles %.2fx, whole frames incl. sync)"
          % (bpy.app.version_string, RES[0], RES[1], THRESHOLD, MAX, REF, f, s_sec, c_sec, s_sec / c_sec),
          file=sys.stderr)
    # The pass says how many samples a pixel got: every pixel has at least the first check's and at most MAX.
    for n in (c_n, s_n):
        assert n.min() >= FIRST_CHECK - 0.5 and n.max() <= MAX + 0.5, (n.min(), n.max())
    # (a) the means agree (the references: within 1%; the adaptive images: within 2%)
    assert abs(f["mean_ref_stbvh"] / f["mean_ref_cycles"] - 1) < 0.01, f
    assert abs(f["mean_stbvh"] / f["mean_cycles"] - 1) < 0.02, f
    # (b) the sample counts: where Cycles keeps sampling STBVH does too, several times the flat pixels' count;
    # the means agree within 35% (the two integrators' per-sample noise differs a little), the share of pixels
    # stopped at the first check within 0.05
    assert noisy.mean() > 0.05, f  # the scene has a noisy part
    assert f["spp_noisy_cycles"] > 2 * f["spp_flat_cycles"], f
    assert f["spp_noisy_stbvh"] > 2 * f["spp_flat_stbvh"], f
    for k in ("spp", "spp_noisy"):
        assert abs(f[k + "_stbvh"] / f[k + "_cycles"] - 1) < 0.35, (k, f)
    assert abs(f["first_check_share_stbvh"] - f["first_check_share_cycles"]) < 0.05, f
    # (c) the residual noise against the engine's own reference: within 1.5x Cycles'
    assert f["rmse_stbvh"] < 1.5 * f["rmse_cycles"] + 0.002, f
