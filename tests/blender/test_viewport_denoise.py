"""Viewport Denoise (issue 20): the Rendered viewport's render, denoised with OIDN after the start
sample by the render session's native thread (OIDN's C API, no Python), against its undenoised image and a
high-sample reference, against pyoidn's denoise of the same pass, with a library that does not load, and
stopped while OIDN runs. Runs in blender -b: the render (viewport_render.ViewportRender, pumped here as
view_draw pumps it) is what the viewport runs; the scene camera stands in for the view.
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


def _render(ex, settings, samples, denoise, seed=0, camera=None, wait=True):
    from stbvh_render import viewport_render
    s = dict(settings, samples=samples, seed=seed)
    t = viewport_render.ViewportRender(ex, camera or {}, s, coarse=False, denoise=denoise).start()
    if wait:
        assert t.wait(600) and t.error is None, t.error
    return t


@pytest.fixture(scope="module")
def exported():
    """(scene, exported frame, viewport settings) of _scene(); skips where OIDN does not load."""
    from stbvh_render import native, viewport
    from stbvh_render.sync import scene as scene_sync
    sc = _scene()
    dg = bpy.context.evaluated_depsgraph_get()
    ex = scene_sync.export_frame(dg, lambda f, s=0.0: None, motion_blur=False, instance_all=True)
    stbvh = native.import_stbvh()
    try:
        stbvh.denoise.load()
    except stbvh.denoise.DenoiserUnavailable as e:
        ex.cleanup()
        pytest.skip("OIDN does not load here: %s" % e)
    yield sc, ex, viewport.viewport_settings(sc)
    ex.cleanup()


def test_denoised_viewport_is_closer_to_the_reference(exported):
    from stbvh_render import viewport
    sc, ex, settings = exported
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
    sc.stbvh.use_preview_denoising = False


def test_the_sessions_denoise_equals_pyoidns_of_the_same_pass(exported):
    from stbvh_render import native
    sc, ex, settings = exported
    t = _render(ex, settings, 8, {"start_sample": 1, "prefilter": False})
    s = t.session
    _, noisy, _ = s.latest(denoised=False)  # the last pass, denoised at the last sample
    guides = s.features()
    clean = s.latest()[1]
    ref = native.import_stbvh().denoise.denoise(noisy, guides["albedo"], guides["normal"], prefilter=False)
    diff = float(np.abs(clean - ref).max())
    print("Blender %s: the session's OIDN against pyoidn's on the same pass: max |diff| %.2e (%d denoised, "
          "OIDN %s s)" % (bpy.app.version_string, diff, t.denoised, ["%.2f" % d for d in t.denoise_seconds]))
    assert t.denoised >= 1 and s.denoised_samples == 8 and t.denoise_error is None
    assert diff <= 1e-5, diff
    assert np.array_equal(t.latest()[1], clean[::-1])  # what the viewport uploads: the denoised one, bottom-up


def test_a_library_that_does_not_load_gives_the_report_and_the_noisy_image(exported):
    sc, ex, settings = exported
    t = _render(ex, settings, 4, {"start_sample": 1, "prefilter": False, "library": "/nonexistent/libOIDN.so"})
    assert t.error is None and t.denoised == 0
    assert t.denoise_error.startswith("Viewport Denoise is on, but the image is not denoised: the OpenImage"
                                      "Denoise library does not load: /nonexistent/libOIDN.so"), t.denoise_error
    version, image, fraction = t.latest()
    noisy = t.session.latest(denoised=False)[1]
    assert fraction == 1.0 and t.samples == 4 and np.array_equal(image, noisy[::-1])


def test_stop_while_oidn_runs_returns_promptly(exported):
    sc, ex, settings = exported
    big = {"width": 1920, "height": 1080}
    t = _render(ex, settings, 100000, {"start_sample": 1, "prefilter": False}, camera=big, wait=False)
    t0 = time.perf_counter()
    while t.session is None or t.session.samples == 0:  # the first full sample: OIDN starts on it
        assert time.perf_counter() - t0 < 300
        t.pump()
        time.sleep(0.005)
    time.sleep(0.2)
    running = not t.session.denoise_seconds
    t1 = time.perf_counter()
    t.stop()
    seconds = time.perf_counter() - t1
    print("1920x1080: stop() %s OIDN ran returned in %.3f s" % ("while" if running else "after", seconds))
    assert running and t.finished and t.session.done, t.session.denoise_seconds
    assert seconds < 1.0, seconds  # OIDN's call on this image takes several seconds here; it is cancelled


def test_denoised_images_are_spaced_by_the_interval():
    from stbvh_render import viewport_denoise as vd
    assert vd.interval(0.0) == vd.MIN_INTERVAL == 0.5   # at least half a second of rendering apart
    assert vd.interval(2.0) == 4.0                       # 2 x the last OIDN call: OIDN a third of the time at most


def test_coarse_sizes_follow_cycles_start_resolution_divider():
    from stbvh_render import viewport_render
    assert viewport_render.coarse_sizes(1024, 600) == [(128, 75), (256, 150), (512, 300)]  # dividers 8, 4, 2
    assert viewport_render.coarse_sizes(100, 60) == [(25, 15), (50, 30)]
    assert viewport_render.coarse_sizes(20, 12) == []
