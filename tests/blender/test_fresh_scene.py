"""A new user's first render in whatever Blender runs the suite (3.4, bpy 4.5, 5.0): the add-on enabled, Blender's
own default scene (cube, light, camera) rendered to EXR; then a .blend saved by this Blender with the add-on's
settings, reopened and rendered again, giving the same image."""

import os

import bpy
import numpy as np

import addon_testlib as lib
from test_addon_engine import load_pixels, needs_renderer, render_exr


def default_scene():
    """Blender's factory default scene with STBVH chosen, small and quick."""
    lib.ensure_addon()
    bpy.ops.wm.read_homefile(app_template="")
    sc = bpy.context.scene
    sc.render.engine = "STBVH"
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 48, 100
    sc.view_settings.view_transform = "Standard"
    sc.render.dither_intensity = 0.0
    return sc


@needs_renderer
def test_default_scene_renders_to_exr(tmp_path):
    sc = default_scene()
    sc.stbvh.samples = 8
    px = render_exr(sc, str(tmp_path / "default.exr"))
    from stbvh_render import engine
    assert engine.LAST["status"] == "finished", engine.LAST
    assert engine.LAST["error"] is None
    cube = px[18:30, 26:38, :3]  # the default cube sits in the middle of the default camera's view
    assert np.isfinite(px).all()
    assert cube.mean() > 0.05, cube.mean()
    assert px[..., 3].mean() == 1.0  # the world fills the background


@needs_renderer
def test_settings_saved_by_this_blender_reopen_and_render_the_same(tmp_path):
    sc = default_scene()
    sc.stbvh.seed, sc.stbvh.max_bounces = 7, 3
    sc.stbvh.use_denoising = False  # the renderer's own image, bit for bit
    sc.stbvh.adaptive_threshold, sc.stbvh.adaptive_min_samples = 0.5, 4  # adaptive checks after 16 samples
    sc.stbvh.samples = 40
    cube = bpy.data.objects["Cube"]
    cube.stbvh.steps_mode, cube.stbvh.steps = "FIXED", 5
    first = render_exr(sc, str(tmp_path / "first.exr"))
    blend = str(tmp_path / "saved.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend, check_existing=False)
    bpy.ops.wm.read_homefile(app_template="")  # forget everything, then reopen the file
    bpy.ops.wm.open_mainfile(filepath=blend)
    sc = bpy.context.scene
    assert sc.render.engine == "STBVH"
    assert (sc.stbvh.samples, sc.stbvh.seed, sc.stbvh.max_bounces, sc.stbvh.use_denoising) == (40, 7, 3, False)
    assert (sc.stbvh.use_adaptive_sampling, round(sc.stbvh.adaptive_threshold, 4), sc.stbvh.adaptive_min_samples,
            sc.stbvh.time_limit) == (True, 0.5, 4, 0.0)
    assert (bpy.data.objects["Cube"].stbvh.steps_mode, bpy.data.objects["Cube"].stbvh.steps) == ("FIXED", 5)
    again = render_exr(sc, str(tmp_path / "again.exr"))
    assert os.path.exists(str(tmp_path / "again.exr"))
    np.testing.assert_array_equal(again, first)
    assert load_pixels(str(tmp_path / "first.exr")).shape == again.shape
