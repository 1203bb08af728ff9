"""Render > Denoise (OpenImageDenoise through stbvh.denoise) inside Blender, against Cycles' own OIDN.

One small scene (a grey diffuse floor, a red diffuse box, a rough gold and a shiny glossy sphere, an area light
and the world; 64x48, no motion blur) rendered by both engines:

- STBVH with Denoise at N spp against STBVH's own high-spp reference, and Cycles with OIDN at N spp against
  Cycles' high-spp reference: image mean and RMSE over 8x8 tiles for both engines (printed), and the
  STBVH error may not be much worse than Cycles';
- the issue's bar: the 16-spp denoised image beats the 64-spp noisy one (display-referred; not met at this
  size by either engine: test_denoise_truck.py measures it on a real model);
- the Denoising Albedo and Normal passes written when the view layer asks, against Cycles' own passes
  (read through the compositor), tile RMSE;
- an OIDN that does not import: a warning report and the noisy image, bit for bit.

Samples: STBVH_DENOISE_SAMPLES (16), STBVH_DENOISE_REF (512).
"""

import math
import os
import sys

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import blender_versions
import scene_lib

RES = (64, 48)
N = int(os.environ.get("STBVH_DENOISE_SAMPLES", "16"))
REF = int(os.environ.get("STBVH_DENOISE_REF", "512"))


def _engine():
    from stbvh_render import engine
    return engine


def _denoise_module():
    from stbvh_render import native
    return native.import_stbvh().denoise


def oidn_loads():
    try:
        return _denoise_module().available()
    except Exception:  # noqa: BLE001 - no stbvh build at all
        return False


needs_oidn = pytest.mark.skipif(not oidn_loads(), reason="OpenImageDenoise does not load (make pydeps)")


def cycles_has_oidn():
    try:
        import _cycles
        return bool(getattr(_cycles, "with_openimagedenoise", False))
    except ImportError:
        return False


#: Debian's Blender 3.4 is built without OpenImageDenoise (its Denoiser menu is empty): the comparison runs
#: in Blender 4.5.
needs_cycles_oidn = pytest.mark.skipif(not cycles_has_oidn(), reason="this Blender's Cycles has no OpenImageDenoise")


def glossy(name, color, roughness):
    """A Glossy BSDF material (GGX): metals, the same node in Blender 3.4 and 4.5."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    try:
        g = nt.nodes.new("ShaderNodeBsdfGlossy")
    except RuntimeError:  # 4.x: Glossy and Anisotropic are one node
        g = nt.nodes.new("ShaderNodeBsdfAnisotropic")
    g.distribution = "GGX"
    g.inputs["Color"].default_value = (*color, 1.0)
    g.inputs["Roughness"].default_value = roughness
    nt.links.new(g.outputs["BSDF"], out.inputs["Surface"])
    return mat


def make_scene():
    sc = lib.fresh_scene(RES)
    sc.render.use_motion_blur = False
    c = lib.comparison_settings(sc)
    lib.add_camera(sc, location=(0.0, -5.0, 2.2), look_at=(0.0, 0.0, 0.5), lens=40)
    floor = lib.add_grid(sc, "Floor", x=2, y=2, size=8.0)
    floor.data.materials.append(scene_lib.diffuse_material("Grey", (0.6, 0.6, 0.6)))
    box = lib.add_cube(sc, "Box", size=1.0, location=(-1.1, 0.3, 0.5))
    box.rotation_euler.z = math.radians(30)
    box.data.materials.append(scene_lib.diffuse_material("Red", (0.8, 0.15, 0.1)))
    for name, loc, mat in (("Gold", (0.9, 0.0, 0.6), glossy("Gold", (0.9, 0.6, 0.2), 0.35)),
                           ("Chrome", (0.1, 1.4, 0.6), glossy("Chrome", (0.9, 0.9, 0.9), 0.1))):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=loc, segments=32, ring_count=16)
        ob = bpy.context.active_object
        ob.name = name
        bpy.ops.object.shade_smooth()
        ob.data.materials.append(mat)
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.3, 0.35, 0.45, 1.0)
    sc.world = world
    # An area light, no sun: at 16 spp a sun's caustics through the glossy spheres are fireflies that no
    # denoiser removes (RMSE 0.35 against 0.05 at 64 spp, in a try before Filter Glossy)
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "AREA"))
    lamp.data.energy, lamp.data.size = 400.0, 2.0
    lamp.location = (2.0, -2.5, 4.0)
    lamp.rotation_euler = (math.radians(35), 0.0, math.radians(35))
    sc.collection.objects.link(lamp)
    sc.frame_set(1)
    return sc


def render_exr(sc, path):
    sc.render.image_settings.file_format = "OPEN_EXR"
    sc.render.image_settings.color_depth = "32"
    sc.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        return px.reshape(h, w, 4)[..., :3].astype(np.float64)
    finally:
        bpy.data.images.remove(img)


def stbvh_render(sc, path, samples, denoise, seed=0):
    sc.render.engine = "STBVH"
    sc.stbvh.samples, sc.stbvh.seed, sc.stbvh.use_denoising = samples, seed, denoise
    px = render_exr(sc, path)
    last = _engine().LAST
    assert last["status"] == "finished", last
    if denoise:
        assert last["stats"].get("denoised") is True, last["reports"]
    return px


def cycles_render(sc, path, samples, denoise, seed=0):
    c = lib.cycles_recipe(sc, samples, seed)
    c.use_denoising = denoise
    if denoise:
        c.denoiser = "OPENIMAGEDENOISE"
        c.denoising_input_passes = "RGB_ALBEDO_NORMAL"
        c.denoising_prefilter = "ACCURATE"
    return render_exr(sc, path)


def tiles(x, t=8):
    h, w = x.shape[0] // t, x.shape[1] // t
    return x[:h * t, :w * t].reshape(h, t, w, t, -1).mean(axis=(1, 3))


def tile_rmse(a, b):
    return float(np.sqrt(((tiles(a) - tiles(b)) ** 2).mean()))


def rmse(a, b):
    return float(np.sqrt(((a - b) ** 2).mean()))


@pytest.fixture(scope="module")
def scene():
    return make_scene()


@pytest.fixture(scope="module")
def stbvh_images(scene, tmp_path_factory):
    """STBVH's reference (REF spp, another seed), N spp denoised, N and 4N spp noisy."""
    d = tmp_path_factory.mktemp("stbvh")
    out = {"ref": stbvh_render(scene, str(d / "ref.exr"), REF, False, seed=7)}
    out["dn"] = stbvh_render(scene, str(d / "dn.exr"), N, True)
    out["dn_seconds"] = _engine().LAST["stats"]["render_seconds"]
    out["denoise_seconds"] = _engine().LAST["stats"]["denoise_seconds"]
    out["noisy"] = stbvh_render(scene, str(d / "noisy.exr"), N, False)
    out["noisy4"] = stbvh_render(scene, str(d / "noisy4.exr"), 4 * N, False)
    return out


def display_referred(x):
    """The Standard view transform (the scene's): scene-linear values clipped to [0, 1], sRGB-encoded."""
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def figures(ref, dn, noisy, noisy4=None):
    """Means, RMSEs (scene-linear pixels, 8x8 tiles, display-referred pixels) against ``ref``."""
    d = display_referred
    f = {"mean_ref": ref.mean(), "mean_dn": dn.mean(), "rmse_noisy": rmse(noisy, ref), "rmse_dn": rmse(dn, ref),
         "tile_rmse_noisy": tile_rmse(noisy, ref), "tile_rmse_dn": tile_rmse(dn, ref),
         "display_rmse_noisy": rmse(d(noisy), d(ref)), "display_rmse_dn": rmse(d(dn), d(ref))}
    if noisy4 is not None:
        f["rmse_4x_noisy"] = rmse(noisy4, ref)
        f["display_rmse_4x_noisy"] = rmse(d(noisy4), d(ref))
    return {k: round(float(v), 5) for k, v in f.items()}


@needs_oidn
def test_denoised_beats_four_times_the_samples(stbvh_images):
    im = stbvh_images
    s = figures(im["ref"], im["dn"], im["noisy"], im["noisy4"])
    print("\nSTBVH denoise (Blender %s, %d spp, reference %d spp; render %.2f s of which denoise %.3f s): %s"
          % (bpy.app.version_string, N, REF, im["dn_seconds"], im["denoise_seconds"], s), file=sys.stderr)
    assert abs(s["mean_dn"] - s["mean_ref"]) < 0.01 * s["mean_ref"] + 0.002, s  # the denoiser keeps the mean
    assert s["tile_rmse_dn"] < s["tile_rmse_noisy"], s
    assert s["display_rmse_dn"] < s["display_rmse_noisy"], s
    if not s["display_rmse_dn"] < s["display_rmse_4x_noisy"]:  # the bar: 16 denoised beats 64 noisy
        pytest.xfail("16 spp denoised (display-referred RMSE %.4f) does not beat 64 spp noisy (%.4f) at 64x48, "
                     "where a sphere is 20 pixels wide; nor does Cycles' OIDN (test_denoised_against_cycles_oidn "
                     "prints it); at 320x240 both engines meet it (2026-12-24); test_denoise_truck.py measures it "
                     "on a real model" % (s["display_rmse_dn"], s["display_rmse_4x_noisy"]))


@needs_oidn
@needs_cycles_oidn
def test_denoised_against_cycles_oidn(scene, stbvh_images, tmp_path):
    sc = scene
    ref_c = cycles_render(sc, str(tmp_path / "c_ref.exr"), REF, False, seed=7)
    c_dn = cycles_render(sc, str(tmp_path / "c_dn.exr"), N, True)
    c_noisy = cycles_render(sc, str(tmp_path / "c_noisy.exr"), N, False)
    c_noisy4 = cycles_render(sc, str(tmp_path / "c_noisy4.exr"), 4 * N, False)
    sc.render.engine = "STBVH"
    im = stbvh_images
    s, c = figures(im["ref"], im["dn"], im["noisy"], im["noisy4"]), figures(ref_c, c_dn, c_noisy, c_noisy4)
    cross = round(tile_rmse(im["ref"], ref_c), 5)
    print("\nDenoise vs Cycles (Blender %s, %d spp with OIDN, each against its own %d-spp reference):\n"
          "  STBVH  %s\n  Cycles %s\n  references STBVH vs Cycles: tile RMSE %s"
          % (bpy.app.version_string, N, REF, s, c, cross), file=sys.stderr)
    # Our denoised error is within 1.5x Cycles' (each against its own converged image), in 8x8 tiles and in
    # display-referred pixels. Scene-linear pixel RMSE is printed only: at 64x48 it is set by a few pixels of
    # the area light's reflection in the shiny sphere (values near 20), and it swings 0.078-0.134 from seed to
    # seed for Cycles' own 16-spp image (4 seeds, 2026-12-24).
    assert s["tile_rmse_dn"] < 1.5 * c["tile_rmse_dn"] + 0.002, (s, c)
    assert s["display_rmse_dn"] < 1.5 * c["display_rmse_dn"] + 0.002, (s, c)


def cycles_pass(sc, path, pass_name, samples):
    """A Cycles pass through the compositor (Render Layers -> Composite), as float EXR."""
    c = lib.cycles_recipe(sc, samples, 0)
    c.use_denoising = False
    undo = blender_versions.composite_pass(sc, pass_name)
    sc.render.use_compositing = True
    try:
        return render_exr(sc, path)
    finally:
        undo()


def test_denoising_passes_against_cycles(scene, tmp_path):
    sc = scene
    vl = sc.view_layers[0]
    vl.cycles.denoising_store_passes = True
    try:
        sc.render.engine = "STBVH"
        sc.stbvh.samples, sc.stbvh.use_denoising = 64, False
        bpy.ops.render.render()
        last = _engine().LAST
        assert last["status"] == "finished", last
        assert {"Denoising Albedo", "Denoising Normal"} <= set(last["passes"]), last["passes"]
        ours = {k: last["pass_images"][k].astype(np.float64) for k in ("Denoising Albedo", "Denoising Normal")}
        theirs = {k: cycles_pass(sc, str(tmp_path / ("c_%s.exr" % k[10:])), k, 64)[..., :3]
                  for k in ours}
    finally:
        vl.cycles.denoising_store_passes = False
        sc.render.engine = "STBVH"
    err = {k: tile_rmse(ours[k], theirs[k]) for k in ours}
    worst = {k: float(np.abs(tiles(ours[k]) - tiles(theirs[k])).max()) for k in ours}
    print("\nDenoising passes vs Cycles (Blender %s, 64 spp): tile RMSE %s, worst tile %s; means ours %s Cycles %s"
          % (bpy.app.version_string, {k: round(v, 4) for k, v in err.items()},
             {k: round(v, 4) for k, v in worst.items()},
             {k: np.round(ours[k].mean(axis=(0, 1)), 3).tolist() for k in ours},
             {k: np.round(theirs[k].mean(axis=(0, 1)), 3).tolist() for k in ours}), file=sys.stderr)
    for k in ours:
        d = np.abs(tiles(ours[k]) - tiles(theirs[k])).max(axis=2)
        ty, tx = np.unravel_index(np.argmax(d), d.shape)
        print("  %s worst tile (row %d from the bottom, column %d): ours %s, Cycles %s" % (
            k, ty, tx, np.round(tiles(ours[k])[ty, tx], 3).tolist(), np.round(tiles(theirs[k])[ty, tx], 3).tolist()),
            file=sys.stderr)
    assert err["Denoising Albedo"] < 0.03, err
    assert err["Denoising Normal"] < 0.05, err


def test_no_oidn_gives_a_report_and_the_noisy_image(scene, tmp_path):
    """pyoidn made unimportable (sys.modules entry None): Denoise on reports and writes the noisy image."""
    sc = scene
    den = _denoise_module()
    saved = (den._State.backend, den._State.error, dict(den._State.filters), sys.modules.get("pyoidn", False))
    den._State.backend, den._State.error = None, None
    den._State.filters.clear()
    sys.modules["pyoidn"] = None  # `import pyoidn` raises ImportError, from sys.path and the bundle alike
    try:
        sc.render.engine = "STBVH"
        sc.stbvh.samples, sc.stbvh.seed, sc.stbvh.use_denoising = 4, 0, True
        bpy.ops.render.render()
        last = _engine().LAST
        assert last["status"] == "finished", last
        assert last["stats"]["denoised"] is False
        warnings = [m for lv, m in last["reports"] if lv == "WARNING"]
        assert any("not denoised" in m and "OpenImageDenoise" in m for m in warnings), last["reports"]
        print("\nreport without OIDN:", warnings, file=sys.stderr)
        with_flag = last["pass_images"]["Combined"].copy()
    finally:
        den._State.backend, den._State.error = saved[0], saved[1]
        den._State.filters.clear()
        den._State.filters.update(saved[2])
        if saved[3] is False:
            sys.modules.pop("pyoidn", None)
        else:
            sys.modules["pyoidn"] = saved[3]
    sc.stbvh.use_denoising = False
    bpy.ops.render.render()
    noisy = _engine().LAST["pass_images"]["Combined"]
    assert np.array_equal(with_flag, noisy)  # the noisy image, bit for bit
