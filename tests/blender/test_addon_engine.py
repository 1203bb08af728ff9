"""The STBVH render engine inside Blender: results, CLI, cancel, bad scenes, Cycles agreement.

Blender swallows exceptions raised in RenderEngine.render(), so the engine
records its outcome in ``stbvh_render.engine.LAST`` and the tests assert on it.
"""

import math
import os
import subprocess
import time

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import blender_versions as bv


def _engine():
    from stbvh_render import engine
    return engine


def _native():
    """The add-on's native-scene module (the one that imports ``stbvh``)."""
    from stbvh_render import native
    return native


def renderer_ready():
    try:
        stbvh = _native().import_stbvh()
    except Exception:  # noqa: BLE001
        return False
    try:
        stbvh.render(None, {}, {}, [], {})
    except NotImplementedError:
        return False
    except Exception:  # noqa: BLE001 - it exists and rejected the bad arguments
        return True
    return True


needs_renderer = pytest.mark.skipif(not renderer_ready(), reason="stbvh.render is not built yet")


def simple_scene(res=(32, 24), samples=4):
    """A diffuse floor, an emissive block in the upper half of the view, a sun and a camera."""
    sc = lib.fresh_scene(res)
    lib.add_camera(sc, location=(0, -6, 0), look_at=(0, 0, 0), lens=35)
    floor = lib.add_cube(sc, "Floor", size=1.0, location=(0, 0, -1.2))
    floor.scale = (6, 6, 0.2)
    import scene_lib
    floor.data.materials.append(scene_lib.diffuse_material("Grey", (0.5, 0.5, 0.5)))
    lamp = lib.add_cube(sc, "Lamp", size=1.0, location=(0, 0, 1.2))
    lamp.scale = (2.0, 0.2, 1.0)
    lamp.data.materials.append(scene_lib.material("Glow", (0, 0, 0), emission=(1, 1, 1), strength=5.0))
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy = 2.0
    sob = bpy.data.objects.new("Sun", sun)
    sc.collection.objects.link(sob)
    sc.stbvh.samples = samples
    sc.stbvh.max_bounces = 1
    sc.view_settings.view_transform = "Standard"
    sc.render.dither_intensity = 0.0
    sc.frame_set(1)
    return sc


def run_render(write_still=False):
    """bpy.ops.render.render; an ERROR report surfaces as RuntimeError from the operator."""
    try:
        bpy.ops.render.render(write_still=write_still)
    except RuntimeError as e:
        return str(e)
    return None


def render_exr(scene, path):
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = path
    err = run_render(write_still=True)
    assert err is None, err
    return load_pixels(path)


def load_pixels(path):
    """[h, w, 4] float pixels (rows bottom-up, as Blender stores them)."""
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        return px.reshape(h, w, 4)
    finally:
        bpy.data.images.remove(img)


# ---------------------------------------------------------------------------
# Bad scenes: a report, never a crash (no renderer needed up to the render call)
# ---------------------------------------------------------------------------

def test_no_camera_is_reported(tmp_path):
    """Blender refuses before the engine runs; the engine's own export (dump operator) reports too."""
    sc = lib.fresh_scene()
    lib.add_cube(sc)
    sc.camera = None
    err = run_render()
    assert err is not None and "camera" in err
    engine = _engine()
    from stbvh_render import dump as addon_dump
    with pytest.raises(engine.RenderError, match="no active camera"):
        engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(sc))
    with pytest.raises(RuntimeError, match="no active camera"):  # the operator's ERROR report
        bpy.ops.stbvh.dump_scene(filepath=str(tmp_path / "x.npz"))
    assert not (tmp_path / "x.npz").exists()


def test_missing_native_module_is_reported(monkeypatch):
    engine = _engine()

    def broken():
        raise engine.RenderError("The STBVH native module is not installed (test)")
    monkeypatch.setattr(_native(), "import_stbvh", broken)
    simple_scene()
    run_render()
    assert engine.LAST["status"] == "error"
    assert "not installed" in engine.LAST["error"]


@needs_renderer
def test_empty_mesh_and_nan_vertices_are_reported(tmp_path):
    sc = simple_scene()
    empty = bpy.data.objects.new("EmptyMesh", bpy.data.meshes.new("EmptyMesh"))
    sc.collection.objects.link(empty)
    bad = lib.add_cube(sc, "BadCube", location=(2, 0, 0))
    bad.modifiers.new("Displace", "DISPLACE").strength = float("nan")
    px = render_exr(sc, str(tmp_path / "bad.exr"))
    last = _engine().LAST
    assert last["status"] == "finished", last
    msgs = " ".join(m for _, m in last["reports"])
    assert "EmptyMesh" in msgs and "no triangles" in msgs
    assert "BadCube" in msgs and "not finite" in msgs
    assert "BadCube" not in last["steps"] and "Lamp" in last["steps"]
    assert np.isfinite(px).all()


# ---------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------

@needs_renderer
def test_render_result_orientation_and_size(tmp_path):
    """Resolution percentage respected; the emissive block (upper half of the view) is at the top."""
    sc = simple_scene(res=(40, 30))
    sc.render.resolution_percentage = 50
    px = render_exr(sc, str(tmp_path / "o.exr"))
    assert px.shape == (15, 20, 4)
    assert _engine().LAST["status"] == "finished"
    rows = px[..., :3].mean(axis=(1, 2))       # rows are bottom-up
    assert rows.argmax() >= 9, rows               # the emitter is in the upper part of the frame
    assert rows[-4:].mean() > 2.0 * rows[:4].mean(), rows


@needs_renderer
def test_render_region_crop(tmp_path):
    sc = simple_scene(res=(40, 30))
    full = render_exr(sc, str(tmp_path / "full.exr"))
    sc.render.use_border = True
    sc.render.use_crop_to_border = True
    sc.render.border_min_x, sc.render.border_max_x = 0.25, 0.75
    sc.render.border_min_y, sc.render.border_max_y = 0.5, 1.0
    crop = render_exr(sc, str(tmp_path / "crop.exr"))
    assert crop.shape == (15, 20, 4)
    # same pixels as the full frame's region (same seed and samples)
    np.testing.assert_allclose(crop, full[15:30, 10:30], atol=0.15)
    sc.render.use_crop_to_border = False
    uncropped = render_exr(sc, str(tmp_path / "nocrop.exr"))
    assert uncropped.shape == full.shape
    np.testing.assert_allclose(uncropped[15:30, 10:30], full[15:30, 10:30], atol=0.15)
    assert np.abs(uncropped[:15]).max() == 0.0          # outside the region stays empty


@needs_renderer
def test_cancel_stops_the_render():
    engine = _engine()
    simple_scene(res=(64, 48), samples=4096)
    calls = []

    def break_soon():
        # "Esc" after two progressive passes of the render itself
        if engine.LAST["stats"].get("phase") == "Rendering":
            calls.append(time.perf_counter())
        return len(calls) > 2
    engine.TEST_BREAK = break_soon
    try:
        t0 = time.perf_counter()
        run_render()
        t_end = time.perf_counter()
        dt = t_end - t0
    finally:
        engine.TEST_BREAK = None
    assert engine.LAST["status"] == "cancelled", engine.LAST
    assert engine.LAST["error"] is None
    assert engine.LAST["stats"]["render"]["samples"] < 4096
    # Esc stops within a second, or within three progressive passes on a machine where one pass is longer.
    pass_time = max(b - a for a, b in zip(calls, calls[1:])) if len(calls) > 1 else 0.0
    assert t_end - calls[-1] < max(1.0, 3.0 * pass_time), (t_end - calls[-1], pass_time, dt)


@needs_renderer
@lib.needs_executable
def test_cli_render_writes_image(tmp_path):
    """blender -b scene.blend --python addon/register.py -E STBVH -f 1 -o ... writes an image."""
    simple_scene(res=(24, 16), samples=2)
    blend = str(tmp_path / "scene.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend, copy=True, check_existing=False)
    stbvh = _native().import_stbvh()
    env = dict(os.environ)
    env["STBVH_PYTHON_DIR"] = os.path.dirname(os.path.dirname(os.path.abspath(stbvh.__file__)))
    out = str(tmp_path / "out_####")
    cmd = [bpy.app.binary_path, "-b", blend, "--python", os.path.join(lib.ADDON_DIR, "register.py"),
           "-E", "STBVH", "-F", "PNG", "-o", out, "-f", "1"]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    png = tmp_path / "out_0001.png"
    assert png.exists(), p.stdout[-3000:]
    assert "Steps:" in p.stdout


@needs_renderer
def test_view_layers_get_one_result_each(tmp_path):
    sc = simple_scene(res=(16, 12), samples=1)
    sc.view_layers.new("Second")
    bv.use_multilayer_exr(sc.render.image_settings)
    path = str(tmp_path / "layers.exr")
    sc.render.filepath = path
    run_render(write_still=True)
    assert _engine().LAST["status"] == "finished"
    assert os.path.exists(path)


@needs_renderer
def test_hair_curves_render(tmp_path):
    """Thick dark hair strands in front of a bright world cover part of the frame."""
    sc = lib.fresh_scene((24, 24))
    lib.add_camera(sc, location=(0, -3, 0.25), look_at=(0, 0, 0.25))
    hair = lib.hair_object(sc, count=30)
    rad = hair.data.attributes.new("radius", "FLOAT", "POINT")
    rad.data.foreach_set("value", np.full(len(hair.data.points), 0.05, np.float32))
    hair.data.materials.append(bv.diffuse_material("Black", (0, 0, 0)))
    sc.world = bv.plain_world("W", (1, 1, 1))
    sc.stbvh.samples = 4
    px = render_exr(sc, str(tmp_path / "hair.exr"))
    last = _engine().LAST
    assert last["status"] == "finished", last
    assert last["steps"][hair.name] == 1
    lum = px[..., :3].mean(-1)
    covered = (lum < 0.5).mean()
    assert 0.005 < covered < 0.9, covered


@needs_renderer
def test_depth_and_normal_passes_when_the_layer_asks(tmp_path):
    sc = lib.fresh_scene((16, 12))
    lib.add_camera(sc, location=(0, -6, 0), look_at=(0, 0, 0))
    wall = lib.add_cube(sc, "Wall", location=(0, 3, 0))
    wall.scale = (40, 1, 40)                      # front face at y = 2.5: planar depth 8.5
    sc.stbvh.samples = 2
    vl = sc.view_layers[0]
    vl.use_pass_z = True
    vl.use_pass_normal = True
    render_exr(sc, str(tmp_path / "p.exr"))
    last = _engine().LAST
    assert last["status"] == "finished", last
    assert {"Combined", "Depth", "Normal"} <= set(last["passes"])
    depth = last["pass_images"]["Depth"]
    normal = last["pass_images"]["Normal"]
    assert depth.shape == (12, 16, 1) and normal.shape == (12, 16, 3)
    np.testing.assert_allclose(depth, 8.5, rtol=1e-3)
    np.testing.assert_allclose(normal.reshape(-1, 3), np.broadcast_to((0, -1, 0), (12 * 16, 3)), atol=1e-3)
    vl.use_pass_z = vl.use_pass_normal = False
    render_exr(sc, str(tmp_path / "q.exr"))
    assert _engine().LAST["passes"] == ["Combined"]


@needs_renderer
def test_scene_dump_renders_the_same_outside_blender(tmp_path):
    """The dump operator writes the renderer's .npz; the command-line tool renders it like Blender."""
    sc = simple_scene(res=(24, 16), samples=4)
    lamp = bpy.data.objects["Lamp"]
    lib.key_linear(lamp, "rotation_euler", [(0, 0.0), (1, 1.5)], index=1)
    lib.fixed(lamp, 7)
    sc.frame_set(3)
    dump = str(tmp_path / "scene.npz")
    assert bpy.ops.stbvh.dump_scene(filepath=dump) == {"FINISHED"}
    assert sc.frame_current == 3
    stbvh = _native().import_stbvh()
    import importlib
    rd = importlib.import_module(stbvh.__name__ + ".render_dump")
    d = rd.load_dump(dump)
    by_name = {g["name"]: g for g in d["geometries"]}
    # The emissive lamp is an instance: its prototype once, with the 7 transform samples
    assert by_name["Lamp"]["positions"].shape[0] == 1 and by_name["Lamp"]["transforms"].shape[0] == 7
    assert by_name["Floor"]["positions"].shape[0] == 1
    assert d["camera"]["width"] == 24 and d["camera"]["transforms"].shape == (1, 4, 4)
    ours = render_exr(sc, str(tmp_path / "blender.exr"))
    out = str(tmp_path / "cli.exr")
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(stbvh.__file__))))
    p = subprocess.run(["/usr/bin/python3", "-m", "stbvh.render_dump", dump, out, "--quiet"], env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    cli = load_pixels(out)
    np.testing.assert_allclose(cli, ours, atol=2e-3)


# ---------------------------------------------------------------------------
# Cycles agreement
# ---------------------------------------------------------------------------

def _cycles_settings(sc, samples):
    c = lib.cycles_recipe(sc, samples)
    c.max_bounces = 1
    c.diffuse_bounces = 1
    c.glossy_bounces = 1
    c.transparent_max_bounces = 8
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.film_exposure = 1.0
    sc.render.filter_size = 1.5


@needs_renderer
@pytest.mark.parametrize("position", ["CENTER", "START"])
def test_cycles_agreement_moving_emitter(tmp_path, position):
    """A diffuse floor lit by a sun, a fast linearly moving emissive block (2 steps in both engines).

    Tolerance: mean absolute difference of the linear RGB below 0.05 (about 3% of the mean
    brightness of 1.5-ish), and the blur streak's horizontal profile (column means of the
    upper rows) within 0.1 everywhere: both are path traced at 64 spp, so noise is about 1-2%.
    """
    sc = simple_scene(res=(48, 32), samples=64)
    lamp = bpy.data.objects["Lamp"]
    lib.key_linear(lamp, "location", [(0, (-2.0, 0, 0.9)), (2, (2.0, 0, 0.9))])
    lamp.stbvh.steps_mode = "FIXED"
    lamp.stbvh.steps = 2
    lamp.cycles.use_motion_blur = True
    lamp.cycles.motion_steps = 1
    sc.render.motion_blur_shutter = 1.0
    lib.set_position(sc, position)
    sc.frame_set(1)
    ours = render_exr(sc, str(tmp_path / "stbvh.exr"))
    assert _engine().LAST["status"] == "finished", _engine().LAST
    _cycles_settings(sc, 64)
    ref = render_exr(sc, str(tmp_path / "cycles.exr"))
    diff = np.abs(ours[..., :3] - ref[..., :3])
    print("cycles agreement: mean |diff| %.4f, mean ours %.4f, cycles %.4f"
          % (diff.mean(), ours[..., :3].mean(), ref[..., :3].mean()))
    assert ref[..., :3].max() > 1.0          # the emitter is in view
    assert diff.mean() < 0.05, diff.mean()
    prof_ours = ours[-12:, :, :3].mean(axis=(0, 2))
    prof_ref = ref[-12:, :, :3].mean(axis=(0, 2))
    assert np.abs(prof_ours - prof_ref).max() < 0.1, (prof_ours, prof_ref)


@needs_renderer
def test_cycles_agreement_rotating_emitter(tmp_path):
    """An emissive bar turning 90 degrees in the image plane during the shutter: 17 steps here,
    Cycles' motion_steps 4 (2^4 + 1 = 17 samples, slerped). Both blur along the arc.

    Tolerance: mean |diff| of linear RGB < 0.05 and each quadrant's mean (the arc sweeps two of
    them) within 10% + 0.01 of Cycles'.
    """
    sc = simple_scene(res=(40, 40), samples=64)
    lamp = bpy.data.objects["Lamp"]
    lamp.location = (0, 0, 0)
    lamp.scale = (2.0, 0.2, 0.25)
    # frames 0.5 .. 1.5 (shutter 1 centred on frame 1): 0 .. 90 degrees
    lib.key_linear(lamp, "rotation_euler", [(0.5, 0.0), (1.5, math.pi / 2)], index=1)
    lamp.stbvh.steps_mode = "FIXED"
    lamp.stbvh.steps = 17
    lamp.cycles.use_motion_blur = True
    lamp.cycles.motion_steps = 4
    sc.render.motion_blur_shutter = 1.0
    sc.frame_set(1)
    ours = render_exr(sc, str(tmp_path / "stbvh.exr"))
    assert _engine().LAST["steps"]["Lamp"] == 17
    _cycles_settings(sc, 64)
    ref = render_exr(sc, str(tmp_path / "cycles.exr"))
    diff = np.abs(ours[..., :3] - ref[..., :3])

    def quadrants(im):
        return np.array([im[r:r + 20, c:c + 20, :3].mean() for r in (0, 20) for c in (0, 20)])
    q_ours, q_ref = quadrants(ours), quadrants(ref)
    print("cycles rotation: mean |diff| %.4f, quadrants ours %s cycles %s" % (diff.mean(), q_ours, q_ref))
    # the arc sweeps the upper-left quadrant (and the lower-right), not the upper-right
    assert q_ref[2] > 2 * q_ref[3], q_ref
    assert diff.mean() < 0.05, diff.mean()
    np.testing.assert_allclose(q_ours, q_ref, rtol=0.1, atol=0.01)


@needs_renderer
@pytest.mark.parametrize("kind,fit,shift", [("PERSP", "VERTICAL", (0.15, 0.05)),
                                            ("ORTHO", "AUTO", (0.0, -0.1)),
                                            ("PERSP", "HORIZONTAL", (0.0, 0.0))])
def test_cycles_agreement_camera(tmp_path, kind, fit, shift):
    """Camera export (type, sensor fit, shift, non-square frame): the same image as Cycles.

    Tolerance: mean |diff| < 0.05 and the emitter's pixel centroid within 0.5 px.
    """
    sc = simple_scene(res=(40, 24), samples=32)
    cam = sc.camera.data
    cam.type = kind
    cam.sensor_fit = fit
    cam.sensor_height = 20.0
    cam.ortho_scale = 7.0
    cam.shift_x, cam.shift_y = shift
    ours = render_exr(sc, str(tmp_path / "stbvh.exr"))
    _cycles_settings(sc, 32)
    ref = render_exr(sc, str(tmp_path / "cycles.exr"))
    diff = np.abs(ours[..., :3] - ref[..., :3])

    def centroid(im):
        w = np.clip(im[..., :3].mean(-1) - 1.0, 0, None)   # only the emitter is brighter than 1
        ys, xs = np.mgrid[:im.shape[0], :im.shape[1]]
        return np.array([(w * xs).sum(), (w * ys).sum()]) / w.sum()
    c_ours, c_ref = centroid(ours), centroid(ref)
    print("camera %s %s: mean |diff| %.4f, centroid ours %s cycles %s" % (kind, fit, diff.mean(), c_ours, c_ref))
    assert diff.mean() < 0.05, diff.mean()
    assert np.abs(c_ours - c_ref).max() < 0.5, (c_ours, c_ref)


@needs_renderer
def test_cycles_agreement_lights(tmp_path):
    """Point, spot and area lights and a grey world exported from Blender light Cycles' way.

    Tolerance: each channel's mean within 5% of Cycles', mean |diff| < 0.05 (64 spp both).
    """
    from mathutils import Vector
    sc = simple_scene(res=(40, 30), samples=64)
    bpy.data.objects.remove(bpy.data.objects["Sun"], do_unlink=True)
    bpy.data.objects["Lamp"].hide_render = True

    def add(kind, loc, energy, **kw):
        la = bpy.data.lights.new(kind, kind)
        la.energy = energy
        for k, v in kw.items():
            setattr(la, k, v)
        ob = bpy.data.objects.new(kind, la)
        sc.collection.objects.link(ob)
        ob.location = loc
        ob.rotation_euler = (Vector((0, 0, -1.2)) - Vector(loc)).to_track_quat("-Z", "Y").to_euler()
        return ob
    add("POINT", (2, -2, 2), 150.0, shadow_soft_size=0.3, color=(1.0, 0.8, 0.6))
    add("SPOT", (-2, -2, 3), 400.0, spot_size=0.8, spot_blend=0.3)
    add("AREA", (0, 1, 3), 120.0, size=1.0, shape="RECTANGLE", size_y=0.5)
    world = bpy.data.worlds.new("W")
    world.use_nodes = False
    world.color = (0.05, 0.06, 0.08)
    sc.world = world
    ours = render_exr(sc, str(tmp_path / "stbvh.exr"))
    assert len([l for l in _engine().LAST["reports"] if l[0] == "ERROR"]) == 0
    _cycles_settings(sc, 64)
    ref = render_exr(sc, str(tmp_path / "cycles.exr"))
    m_ours, m_ref = ours[..., :3].mean((0, 1)), ref[..., :3].mean((0, 1))
    diff = np.abs(ours[..., :3] - ref[..., :3]).mean()
    print("lights: means ours %s cycles %s, mean |diff| %.4f" % (m_ours, m_ref, diff))
    np.testing.assert_allclose(m_ours, m_ref, rtol=0.05)
    assert diff < 0.05
