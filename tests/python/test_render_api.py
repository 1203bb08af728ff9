"""The stbvh.render Python API: determinism, progress and cancel, AOVs, argument errors, image
output, scene dumps and the render_dump command-line tool."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import stbvh
from stbvh import render_dump, rendering


def small_scene():
    s = stbvh.Scene()
    P = np.array([[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]], np.float32)
    s.add_triangles(P[None], np.array([[0, 1, 2], [0, 2, 3]]))
    box = np.array([[-.5, -.5, 0], [.5, -.5, 0], [.5, .5, 0], [-.5, .5, 0],
                    [-.5, -.5, 1], [.5, -.5, 1], [.5, .5, 1], [-.5, .5, 1]], np.float32)
    tris = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                     [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    moving = np.stack([box, box + np.array([0.8, 0, 0], np.float32)])
    s.add_triangles(moving, tris, materials=np.ones(12, np.int64))
    return s


def camera(w=32, h=24):
    m = np.eye(4)
    c, si = math.cos(math.radians(60)), math.sin(math.radians(60))
    m[:3, :3] = [[1, 0, 0], [0, c, -si], [0, si, c]]
    m[:3, 3] = (0, -5, 3.5)
    return {"type": "perspective", "transforms": m, "width": w, "height": h, "lens_mm": 35.0}


MATS = {"base_color": [[0.8, 0.8, 0.8], [0.8, 0.3, 0.1]], "emission": [[0, 0, 0], [0, 0, 0]]}
LIGHTS = [{"type": "world", "color": [0.2, 0.3, 0.4], "strength": 1.0},
          {"type": "sun", "energy": 2.0, "direction": (0.4, 0.3, -1.0), "angle": 0.1},
          {"type": "point", "energy": 50.0, "radius": 0.2, "position": (1.5, -1.5, 2.0)}]


@pytest.fixture(scope="module")
def accel():
    return small_scene().build()


def test_same_seed_same_image_any_thread_count(accel):
    a = stbvh.render(accel, camera(), MATS, LIGHTS, {"samples": 8, "seed": 7, "threads": 1})
    b = stbvh.render(accel, camera(), MATS, LIGHTS, {"samples": 8, "seed": 7, "threads": 2, "pass_seconds": 1e-4})
    c = stbvh.render(accel, camera(), MATS, LIGHTS, {"samples": 8, "seed": 8})
    assert a.dtype == np.float32 and a.shape == (24, 32, 4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert abs(a[..., :3].mean() - c[..., :3].mean()) < 0.05 * a[..., :3].mean()


def test_rows_are_top_down(accel):
    # Sky at the top (world), ground at the bottom: top rows are the world colour exactly.
    img = stbvh.render(accel, camera(), MATS, LIGHTS[:1], {"samples": 2})
    assert np.allclose(img[0, :, :3], [0.2, 0.3, 0.4], atol=1e-6)
    assert not np.allclose(img[-1, :, :3], [0.2, 0.3, 0.4], atol=1e-3)


def test_progress_and_cancel(accel):
    calls = []

    def progress(fraction, image):
        calls.append((fraction, image.shape, image.dtype))
        return None

    stbvh.render(accel, camera(), MATS, LIGHTS, {"samples": 6, "pass_seconds": 1e-5}, progress=progress)
    assert len(calls) >= 2
    assert calls[-1][0] == 1.0 and all(c[1] == (24, 32, 4) and c[2] == np.float32 for c in calls)
    assert all(b[0] > a[0] for a, b in zip(calls, calls[1:]))

    seen = []
    out = rendering.render_full(accel, camera(), MATS, LIGHTS, {"samples": 1000, "pass_seconds": 1e-5},
                                progress=lambda f, im: seen.append(f) or False)
    assert len(seen) == 1 and out["stats"]["cancelled"] and out["stats"]["samples"] < 1000
    assert np.isfinite(out["combined"]).all() and out["combined"][..., :3].mean() > 0

    def boom(f, im):
        raise KeyError("from progress")

    with pytest.raises(KeyError):
        stbvh.render(accel, camera(), MATS, LIGHTS, {"samples": 4}, progress=boom)


def test_progress_runs_beside_the_next_pass(accel):
    """The callback of one pass and the next pass run at the same time: with a callback that sleeps, the
    render's pass time and the sleeps overlap in the wall time; the image does not depend on it."""
    import time
    sleeps = []

    def slow(fraction, image):
        if len(sleeps) == 5:
            return False
        time.sleep(0.2)
        sleeps.append(0.2)
        return True

    settings = {"samples": 100000, "pass_seconds": 0.2, "seed": 3}
    t0 = time.perf_counter()
    out = rendering.render_full(accel, camera(128, 96), MATS, LIGHTS, settings, progress=slow)
    wall = time.perf_counter() - t0
    overlap = out["stats"]["seconds"] + sum(sleeps) - wall
    assert out["stats"]["cancelled"] and len(sleeps) == 5
    assert overlap > 0.5 * sum(sleeps), (wall, out["stats"]["seconds"], sum(sleeps))

    quick = {"samples": 6, "pass_seconds": 1e-4, "seed": 3}
    plain = stbvh.render(accel, camera(), MATS, LIGHTS, quick)
    beside = stbvh.render(accel, camera(), MATS, LIGHTS, quick, progress=lambda f, im: time.sleep(0.002))
    assert np.array_equal(plain, beside)


def test_progress_error_stops_the_pass_beside_it(accel):
    calls = []

    def boom(fraction, image):
        calls.append(fraction)
        if len(calls) == 3:
            raise KeyError("from progress")

    with pytest.raises(KeyError):
        stbvh.render(accel, camera(64, 48), MATS, LIGHTS, {"samples": 100000, "pass_seconds": 1e-3}, progress=boom)
    assert len(calls) == 3 and calls[-1] < 1.0
    # the renderer is usable afterwards: nothing was left running on it
    assert stbvh.render(accel, camera(), MATS, LIGHTS, {"samples": 2}).shape == (24, 32, 4)


def test_aovs(accel):
    cam = {"type": "orthographic", "transforms": np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 4], [0, 0, 0, 1]]),
           "width": 16, "height": 16, "ortho_scale": 2.0}
    out = stbvh.render(accel, cam, MATS, LIGHTS, {"samples": 4, "aovs": True, "filter": "box"})
    assert set(out) >= {"combined", "depth", "normal", "albedo", "stats"}
    assert out["depth"].shape == (16, 16) and out["normal"].shape == (16, 16, 3)
    # Column 11 (x in [0.375, 0.5]) sees the top face (z = 1) of the moving box all shutter long.
    assert np.allclose(out["depth"][6:10, 11], 3.0, atol=1e-4)
    assert np.allclose(out["normal"][6:10, 11], [0, 0, 1], atol=1e-4)
    assert np.allclose(out["albedo"][6:10, 11], [0.8, 0.3, 0.1], atol=1e-6)
    # Column 7 (x in [-0.125, 0]) sees the box top for t < ~0.5, the ground (depth 4) after.
    assert np.all((out["depth"][6:10, 7] > 3.2) & (out["depth"][6:10, 7] < 3.8)), out["depth"][6:10, 7]


def test_film_transparent_alpha_is_coverage(accel):
    cam = camera()
    img = stbvh.render(accel, cam, MATS, LIGHTS, {"samples": 4, "film_transparent": True})
    assert np.all(img[0, :, 3] == 0) and np.all(img[0, :, :3] == 0)
    assert np.all(img[-1, :, 3] == 1)
    opaque = stbvh.render(accel, cam, MATS, LIGHTS, {"samples": 4})
    assert np.all(opaque[..., 3] == 1)


@pytest.mark.parametrize("args, match", [
    (dict(camera={"transforms": np.eye(4), "height": 4}), r"camera\['width'\]"),
    (dict(camera={"transforms": np.full((4, 4), np.nan), "width": 4, "height": 4}), r"camera\['transforms'\].*\[0, 0, 0\]"),
    (dict(camera={"transforms": np.eye(4), "width": 4, "height": 4, "lens": 3}), r"unknown key 'lens'"),
    (dict(lights=[{"type": "lamp"}]), r"lights\[0\]\['type'\]"),
    (dict(lights=[{"type": "point", "energy": -1, "position": (0, 0, 1)}]), r"lights\[0\]\['energy'\]"),
    (dict(lights=[{"type": "point", "energy": 1}]), r"lights\[0\] needs 'matrix' or 'position'"),
    (dict(lights=[{"type": "world"}, {"type": "world"}]), r"lights\[1\]: at most one world"),
    (dict(materials={"base_color": [[0.5, 0.5]]}), r"materials\['base_color'\]"),
    (dict(materials={"base_color": [[0.5, -0.5, 0.5]]}), r"materials\['base_color'\]\[0\]\[1\]"),
    (dict(settings={"samples": 0}), r"settings\['samples'\]"),
    (dict(settings={"filter": "mitchell"}), r"settings\['filter'\]"),
    (dict(settings={"sample": 3}), r"unknown key 'sample'"),
    (dict(settings={"shutter_curve": [1.0, -1.0]}), r"shutter_curve\[1\]"),
    (dict(settings={"filter_glossy": -1.0}), r"settings\['filter_glossy'\]"),
    (dict(settings={"filter_glossy": float("nan")}), r"settings\['filter_glossy'\]"),
    (dict(settings={"light_threshold": 2.0}), r"settings\['light_threshold'\]"),
    (dict(settings={"caustics_reflective": "no"}), r"settings\['caustics_reflective'\]"),
    (dict(accel="not an accel"), r"accel must be"),
])
def test_bad_input_raises_value_error(accel, args, match):
    kw = dict(accel=accel, camera={"transforms": np.eye(4), "width": 4, "height": 4}, materials=MATS, lights=[],
              settings={"samples": 1})
    kw.update(args)
    with pytest.raises(ValueError, match=match):
        stbvh.render(kw["accel"], kw["camera"], kw["materials"], kw["lights"], kw["settings"])


def test_write_image_exr_and_png(tmp_path):
    img = np.zeros((3, 5, 4), np.float32)
    img[..., 0] = np.linspace(0, 2, 5)[None, :]
    img[..., 1] = 0.18
    img[..., 3] = 1.0
    img[0, 0, 2] = 7.5
    stbvh.write_image(tmp_path / "a.exr", img)
    back = rendering.read_image(tmp_path / "a.exr")
    assert back.shape == (3, 5, 4) and np.array_equal(back, img)
    stbvh.write_image(str(tmp_path / "a.png"), img)
    png = rendering.read_image(tmp_path / "a.png")
    assert png.shape == (3, 5, 4)
    # Linear 0.18 -> sRGB 0.461 (Blender's Standard view: the note's table), linear 1.0 -> 1.0.
    assert abs(png[0, 1, 1] - 0.461) < 2.5 / 255
    assert png[0, 2, 0] == 1.0 and png[0, 4, 0] == 1.0
    with pytest.raises(ValueError):
        stbvh.write_image(tmp_path / "b.exr", np.zeros((3, 5, 7)))
    with pytest.raises((ValueError, RuntimeError)):
        stbvh.write_image(tmp_path / "missing_dir" / "x.exr", img)


def test_dump_round_trip_and_command_line(tmp_path):
    rng = np.random.default_rng(0)
    box = rng.uniform(-1, 1, (3, 8, 3)).astype(np.float32)
    geoms = [
        {"type": "triangles", "positions": np.array([[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]], np.float32),
         "indices": [[0, 1, 2], [0, 2, 3]], "name": "ground"},
        {"type": "triangles", "positions": box + np.array([0, 0, 1.2], np.float32), "indices": [[0, 1, 2], [3, 4, 5]],
         "time_range": (0.25, 1.0), "materials": [1, 1]},
    ]
    cam = camera(20, 16)
    settings = {"samples": 4, "seed": 3, "shutter_curve": [1.0, 0.5, 1.0]}
    path = tmp_path / "scene.npz"
    render_dump.save_dump(path, geoms, cam, MATS, LIGHTS, settings, build={"method": "stbvh", "width": 4})
    d = render_dump.load_dump(path)
    assert d["geometries"][1]["time_range"] == (0.25, 1.0)
    assert d["geometries"][0]["name"] == "ground" and d["geometries"][0]["positions"].shape == (1, 4, 3)
    assert np.array_equal(d["camera"]["transforms"][0], np.asarray(cam["transforms"], np.float32))
    assert d["settings"] == settings and d["build"] == {"method": "stbvh", "width": 4}
    direct = stbvh.render(render_dump.build_scene(d), d["camera"], d["materials"], d["lights"], d["settings"])
    out = tmp_path / "out.exr"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.path.dirname(os.path.dirname(stbvh.__file__)) + os.pathsep + env.get("PYTHONPATH", "")
    r = subprocess.run([sys.executable, "-m", "stbvh.render_dump", str(path), str(out), "--quiet"], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert np.array_equal(rendering.read_image(out), direct)
    r = subprocess.run([sys.executable, "-m", "stbvh.render_dump", str(path), str(tmp_path / "o.png"), "--samples", "2",
                        "--aovs", "--quiet"], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o.png").exists() and (tmp_path / "o.depth.exr").exists()
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.zeros(3))
    r = subprocess.run([sys.executable, "-m", "stbvh.render_dump", str(bad), str(out)], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "not an stbvh dump" in r.stderr


def test_sample_clamps_follow_cycles():
    # Cycles' film_clamp_light: the RGB sum of a contribution is limited to 3 x clamp. A white plane
    # under a sun of strength 3 gets 3/pi per channel from direct light only.
    s = stbvh.Scene()
    s.add_triangles(np.array([[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0]], np.float32)[None],
                    np.array([[0, 1, 2], [0, 2, 3]]))
    acc = s.build()
    cam = {"type": "orthographic", "transforms": np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 3], [0, 0, 0, 1]]),
           "width": 4, "height": 4}
    sun = [{"type": "sun", "energy": 3.0, "angle": 0.0, "direction": (0, 0, -1)}]
    white = {"base_color": [[1, 1, 1]]}
    free = stbvh.render(acc, cam, white, sun, {"samples": 4})
    assert np.allclose(free[..., :3], 3 / math.pi, atol=1e-5)
    direct = stbvh.render(acc, cam, white, sun, {"samples": 4, "clamp_direct": 0.5})
    assert np.allclose(direct[..., :3], 0.5, atol=1e-5)
    indirect = stbvh.render(acc, cam, white, sun, {"samples": 4, "clamp_indirect": 0.01})
    assert np.allclose(indirect[..., :3], 3 / math.pi, atol=1e-5)


def test_cancel_returns_within_a_second_even_mid_sample(accel):
    # 1 spp of this image takes longer than the pass budget: passes stop between tiles, so the
    # callback comes (and a False return stops the render) well within a second.
    import time
    cam = camera(1280, 960)
    calls = []
    t0 = time.perf_counter()
    out = rendering.render_full(accel, cam, MATS, LIGHTS, {"samples": 64, "pass_seconds": 0.1},
                                progress=lambda f, im: calls.append((time.perf_counter() - t0, f)) or False)
    elapsed = time.perf_counter() - t0
    assert len(calls) == 1 and calls[0][1] < 1 / 64, calls  # stopped inside the first sample
    assert out["stats"]["cancelled"]
    # Latency from the False return to render's return: within a second, or within three times the time
    # the first pass took on a machine slow enough that one pass alone is longer (no failure for slowness).
    latency, first_pass = elapsed - calls[0][0], calls[0][0]
    assert latency < max(1.0, 3.0 * first_pass), (latency, first_pass)
