"""Viewport Denoise (issue 20): the Rendered viewport's render, denoising with OIDN after the start
sample, against its undenoised image and a high-sample reference. Runs in blender -b: the render
(viewport_render.ViewportRender, pumped here as view_draw pumps it) is what the viewport runs; the scene
camera stands in for the view.
"""

import time

import bpy
import numpy as np
import pytest

import addon_testlib as lib


def _scene():
    lib.fresh_scene(res=(160, 90))
    sc = bpy.context.scene
    bpy.ops.mesh.primitive_plane_add(size=20.0)
    bpy.ops.mesh.primitive_cube_add(size=1.5, location=(-1.2, 0.0, 0.75))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8, location=(1.3, 0.5, 0.8))
    bpy.ops.object.light_add(type="AREA", location=(0.0, -1.0, 4.0))
    bpy.context.object.data.energy = 400.0
    bpy.context.object.data.size = 1.0
    bpy.ops.object.camera_add(location=(0.0, -7.0, 3.5), rotation=(1.15, 0.0, 0.0))
    sc.camera = bpy.context.object
    sc.world = bpy.data.worlds.new("W")
    sc.world.color = (0.05, 0.05, 0.05)
    return sc


def _render(ex, settings, samples, denoise, seed=0):
    from stbvh_render import viewport_render
    s = dict(settings, samples=samples, seed=seed)
    t = viewport_render.ViewportRender(ex, {}, s, coarse=False, denoise=denoise).start()
    assert t.wait(600) and t.error is None, t.error
    return t


def test_denoised_viewport_is_closer_to_the_reference():
    from stbvh_render import native, viewport
    from stbvh_render.sync import scene as scene_sync
    sc = _scene()
    dg = bpy.context.evaluated_depsgraph_get()
    ex = scene_sync.export_frame(dg, lambda f, s=0.0: None, motion_blur=False, instance_all=True)
    try:
        stbvh = native.import_stbvh()
        try:
            stbvh.denoise.load()
        except stbvh.denoise.DenoiserUnavailable as e:
            pytest.skip("OIDN does not load here: %s" % e)
        settings = viewport.viewport_settings(sc)
        assert viewport.denoise_of(sc) is None  # off by default, as Cycles' (3.4 and 4.5)
        sc.stbvh.use_preview_denoising = True
        assert viewport.denoise_of(sc) == {"start_sample": 1, "prefilter": False}  # Cycles' Start Sample, Fast
        ref = _render(ex, settings, 512, None, seed=7).latest()[1][..., :3]
        noisy_t = _render(ex, settings, 16, None)
        noisy = noisy_t.latest()[1][..., :3]
        den_t = _render(ex, settings, 16, {"start_sample": 1, "prefilter": False})
        den = den_t.latest()[1][..., :3]
        rmse = lambda a: float(np.sqrt(np.mean((np.clip(a, 0, 4) - np.clip(ref, 0, 4)) ** 2)))  # noqa: E731
        print("viewport 160x90, 16 spp: RMSE vs 512 spp undenoised %.4f, denoised %.4f (%d denoised images, "
              "OIDN %s s)" % (rmse(noisy), rmse(den), den_t.denoised, ["%.2f" % d for d in den_t.denoise_seconds]))
        assert den_t.denoised >= 1 and den_t.samples == 16 and den_t.denoise_error is None, den_t.denoise_error
        assert noisy_t.denoised == 0
        assert rmse(den) < 0.8 * rmse(noisy), (rmse(den), rmse(noisy))
    finally:
        ex.cleanup()


def test_denoised_images_are_spaced_by_the_interval():
    from stbvh_render import viewport_denoise as vd
    assert vd.interval(0.0) == vd.MIN_INTERVAL == 1.0   # at least a second apart
    assert vd.interval(2.0) == 6.0                       # 3 x the last OIDN call (OIDN runs on the main thread)


def test_coarse_sizes_follow_cycles_start_resolution_divider():
    from stbvh_render import viewport_render
    assert viewport_render.coarse_sizes(1024, 600) == [(128, 75), (256, 150), (512, 300)]  # dividers 8, 4, 2
    assert viewport_render.coarse_sizes(100, 60) == [(25, 15), (50, 30)]
    assert viewport_render.coarse_sizes(20, 12) == []
