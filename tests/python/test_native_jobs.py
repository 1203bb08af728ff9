"""Builds and renders on native threads that Python polls (Scene.build_async, stbvh.rendering.render_start):
what the Rendered viewport runs beside Blender, where no Python may run on another thread. Each gives what
the blocking call gives, stops when asked, and reports bad input as the blocking call does."""

import time

import numpy as np
import pytest

import stbvh

from test_render_api import LIGHTS, MATS, camera, small_scene

SETTINGS = {"samples": 6, "seed": 5, "threads": 2, "pass_seconds": 1e-3}


def _wait(job, timeout=60.0):
    t0 = time.perf_counter()
    while not job.done and time.perf_counter() - t0 < timeout:
        time.sleep(0.005)
    return job.done


def _big_scene(n=200_000, seed=1):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1, 1, (n * 3, 3)).astype(np.float32)
    s = stbvh.Scene()
    s.add_triangles(pos, np.arange(n * 3, dtype=np.int64).reshape(n, 3))
    return s


def test_build_async_gives_the_blocking_build():
    s = small_scene()
    job = s.build_async(method="stbvh", width=8)
    assert _wait(job)
    a, b = job.result(), s.build(method="stbvh", width=8)
    for k in ("nodes", "leaves", "leaf_refs", "bytes", "sah_cost"):
        assert a.stats[k] == b.stats[k], k
    img_a = stbvh.render(a, camera(), MATS, LIGHTS, SETTINGS)
    img_b = stbvh.render(b, camera(), MATS, LIGHTS, SETTINGS)
    assert np.array_equal(img_a, img_b)
    with pytest.raises(ValueError, match="taken already"):
        job.result()


def test_build_async_cancels_and_a_dropped_job_stops():
    job = _big_scene().build_async()
    job.cancel()
    assert job.done
    with pytest.raises(stbvh.Cancelled):
        job.result()
    dropped = _big_scene(seed=2).build_async()
    del dropped  # the destructor cancels and joins: nothing is left running on freed memory


def test_build_async_refuses_bad_settings_at_once():
    with pytest.raises(ValueError):
        small_scene().build_async(method="octree")


def test_render_session_gives_the_blocking_render():
    accel = small_scene().build()
    ref = stbvh.render(accel, camera(), MATS, LIGHTS, SETTINGS)
    session = stbvh.rendering.render_start(accel, camera(), MATS, LIGHTS, SETTINGS)
    assert _wait(session)
    version, image, fraction = session.latest()
    assert version >= 1 and fraction == 1.0 and session.samples == SETTINGS["samples"] and session.error is None
    assert np.array_equal(image, ref)
    assert session.features() is None  # no denoising_features asked for


def test_render_session_hands_out_the_denoising_guides():
    accel = small_scene().build()
    s = dict(SETTINGS, denoising_features=True)
    full = stbvh.rendering.render_full(accel, camera(), MATS, LIGHTS, s)
    session = stbvh.rendering.render_start(accel, camera(), MATS, LIGHTS, s)
    assert _wait(session)
    f = session.features()
    assert np.array_equal(f["albedo"], full["denoising_albedo"])
    assert np.array_equal(f["normal"], full["denoising_normal"])


def test_render_session_stops_within_a_pass():
    accel = small_scene().build()
    session = stbvh.rendering.render_start(accel, camera(), MATS, LIGHTS,
                                           dict(SETTINGS, samples=1 << 20, pass_seconds=0.05))
    time.sleep(0.2)
    t0 = time.perf_counter()
    session.stop()
    assert session.done and time.perf_counter() - t0 < 5.0
    version, image, fraction = session.latest()
    assert version >= 1 and image is not None and 0.0 < fraction < 1.0
    del session  # stopped already: the destructor's stop is a no-op


def test_render_start_refuses_bad_input_as_render_does():
    accel = small_scene().build()
    with pytest.raises(ValueError, match="samples"):
        stbvh.rendering.render_start(accel, camera(), MATS, LIGHTS, dict(SETTINGS, samples=0))
    with pytest.raises(ValueError, match="accel"):
        stbvh.rendering.render_start("not an accel", camera(), MATS, LIGHTS, SETTINGS)


def test_build_batch_async_builds_each_scene_as_build_does():
    scenes = [small_scene(), _big_scene(n=2000, seed=3), small_scene()]
    job = stbvh.build_batch_async(scenes, method="stbvh", width=8)
    assert _wait(job)
    accels = job.result()
    assert len(accels) == 3
    for scene, accel in zip(scenes, accels):
        ref = scene.build(method="stbvh", width=8)
        assert accel.stats["nodes"] == ref.stats["nodes"] and accel.stats["sah_cost"] == ref.stats["sah_cost"]
    with pytest.raises(TypeError):
        stbvh.build_batch_async([small_scene(), "not a scene"])


def test_render_session_renders_the_coarse_passes_first():
    accel = small_scene().build()
    cam = camera()
    ref = stbvh.render(accel, cam, MATS, LIGHTS, SETTINGS)
    session = stbvh.rendering.render_start(accel, cam, MATS, LIGHTS, SETTINGS,
                                           coarse=[(cam["width"] // 4, cam["height"] // 4)])
    assert _wait(session)
    version, image, fraction = session.latest()
    assert version >= 2 and fraction == 1.0 and np.array_equal(image, ref)  # the coarse pass came before it
    with pytest.raises(ValueError, match="coarse"):
        stbvh.rendering.render_start(accel, cam, MATS, LIGHTS, SETTINGS, coarse=[(0, 4)])
