"""Cycles' Denoising Data from the renderer (settings["denoising_features"]) and stbvh.denoise (OpenImageDenoise
through PyPI's pyoidn): the guides' values on known surfaces, no change to the image, the denoised error
against a converged reference, bad images, and an OIDN that cannot load."""

import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import stbvh
from stbvh import denoise

BUILD_PYTHON = os.path.dirname(os.path.dirname(os.path.abspath(stbvh.__file__)))


def floor_and_box():
    s = stbvh.Scene()
    P = np.array([[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]], np.float32)
    s.add_triangles(P[None], np.array([[0, 1, 2], [0, 2, 3]]))
    box = np.array([[-.5, -.5, 0], [.5, -.5, 0], [.5, .5, 0], [-.5, .5, 0],
                    [-.5, -.5, 1], [.5, -.5, 1], [.5, .5, 1], [-.5, .5, 1]], np.float32)
    tris = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                     [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    s.add_triangles(box[None], tris, materials=np.ones(12, np.int64))
    return s.build()


def tilted_camera(w, h, tilt_deg=60.0):
    m = np.eye(4)
    c, si = math.cos(math.radians(tilt_deg)), math.sin(math.radians(tilt_deg))
    m[:3, :3] = [[1, 0, 0], [0, c, -si], [0, si, c]]
    m[:3, 3] = (0, -5, 3.5)
    return {"type": "perspective", "transforms": m, "width": w, "height": h, "lens_mm": 35.0}


def top_camera(w=16, h=16):
    """Orthographic, looking down -Z from z = 4 over [-1, 1]^2."""
    return {"type": "orthographic", "transforms": np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 4], [0, 0, 0, 1]]),
            "width": w, "height": h, "ortho_scale": 2.0}


WORLD = {"type": "world", "color": [0.2, 0.3, 0.4], "strength": 1.0}
LIGHTS = [WORLD, {"type": "sun", "energy": 2.0, "direction": (0.4, 0.3, -1.0), "angle": 0.1},
          {"type": "point", "energy": 50.0, "radius": 0.2, "position": (1.5, -1.5, 2.0)}]


def mats(floor, box):
    return {"closures": [floor, box]}


@pytest.fixture(scope="module")
def accel():
    return floor_and_box()


def test_diffuse_surfaces_give_their_colour_and_camera_space_normal(accel):
    out = stbvh.render(accel, top_camera(), mats([{"type": "diffuse", "color": [0.8, 0.8, 0.8]}],
                                                 [{"type": "diffuse", "color": [0.8, 0.3, 0.1]}]),
                       LIGHTS, {"samples": 4, "denoising_features": True, "filter": "box"})
    assert out["denoising_albedo"].shape == (16, 16, 3) and out["denoising_normal"].shape == (16, 16, 3)
    # The box top (|x|, |y| < 0.5: pixels 4..11) is seen straight on: its colour, its normal facing the camera
    # in Cycles' camera space (x right, y up, z forward): (0, 0, -1).
    assert np.allclose(out["denoising_albedo"][5:11, 5:11], [0.8, 0.3, 0.1], atol=1e-6)
    assert np.allclose(out["denoising_normal"][5:11, 5:11], [0, 0, -1], atol=1e-5)
    assert np.allclose(out["denoising_albedo"][0:3, 0:3], [0.8, 0.8, 0.8], atol=1e-6)


def test_normal_follows_the_camera(accel):
    # A camera tilted 60 degrees from looking down: the floor's up normal has camera y = sin 60, z = -cos 60.
    out = stbvh.render(accel, tilted_camera(32, 24), mats([{"type": "diffuse"}], [{"type": "diffuse"}]), LIGHTS,
                       {"samples": 2, "denoising_features": True, "filter": "box"})
    n = out["denoising_normal"][-3:, :4]  # bottom-left corner: floor
    assert np.allclose(n, [0, math.sin(math.radians(60)), -0.5], atol=1e-4)
    sky = out["denoising_normal"][0, :]  # the top row misses: no normal, the world's colour as albedo
    assert np.allclose(sky, 0) and np.allclose(out["denoising_albedo"][0, :], [0.2, 0.3, 0.4], atol=1e-6)


def test_a_mirror_passes_the_features_on(accel):
    # A smooth mirror floor is specular-like: the features come from what it shows (here the sky, straight up),
    # scaled as Cycles' film_write_emission_or_background_pass does: feature throughput (the mirror's albedo) x
    # the contribution (the path throughput, the mirror colour again, x the world).
    mirror = [{"type": "glossy", "color": [0.5, 0.5, 0.5], "roughness": 0.0}]
    rough = [{"type": "glossy", "color": [0.5, 0.5, 0.5], "roughness": 0.5}]  # alpha 0.25 > 0.075: diffuse-like
    box = [{"type": "diffuse", "color": [0.8, 0.3, 0.1]}]
    a = stbvh.render(accel, top_camera(), mats(mirror, box), [WORLD], {"samples": 2, "denoising_features": True,
                                                                       "filter": "box"})
    b = stbvh.render(accel, top_camera(), mats(rough, box), [WORLD], {"samples": 2, "denoising_features": True,
                                                                      "filter": "box"})
    assert np.allclose(a["denoising_albedo"][0:3, 0:3], 0.25 * np.array([0.2, 0.3, 0.4]), atol=1e-5)
    assert np.allclose(a["denoising_normal"][0:3, 0:3], 0, atol=1e-6)
    assert np.allclose(b["denoising_albedo"][0:3, 0:3], 0.5, atol=1e-6)
    assert np.allclose(b["denoising_normal"][0:3, 0:3], [0, 0, -1], atol=1e-5)


def test_features_do_not_change_the_image(accel):
    m = mats([{"type": "principled", "roughness": 0.3}], [{"type": "glass", "roughness": 0.0}])
    plain = stbvh.render(accel, tilted_camera(24, 16), m, LIGHTS, {"samples": 4, "seed": 3})
    out = stbvh.render(accel, tilted_camera(24, 16), m, LIGHTS, {"samples": 4, "seed": 3, "denoising_features": True})
    assert isinstance(plain, np.ndarray) and np.array_equal(plain, out["combined"])
    assert np.isfinite(out["denoising_albedo"]).all() and np.isfinite(out["denoising_normal"]).all()


def rmse(a, b):
    return float(np.sqrt(((a[..., :3].astype(np.float64) - b[..., :3]) ** 2).mean()))


@pytest.mark.skipif(not denoise.available(), reason="OIDN does not load: %s" % denoise.unavailable_reason())
def test_denoised_4_spp_beats_16_spp(accel):
    # 128x96: OIDN's own error on smaller images (its border pixels, edges a few pixels wide) is the size of the
    # 64-spp noise of this low-noise scene (at 64x48: 16 spp denoised 0.0095, 64 spp 0.0073)
    m = mats([{"type": "principled", "base_color": [0.7, 0.7, 0.7], "roughness": 0.4}],
             [{"type": "diffuse", "color": [0.8, 0.3, 0.1]}])
    cam = tilted_camera(128, 96)
    ref = stbvh.render(accel, cam, m, LIGHTS, {"samples": 1024, "seed": 99})
    noisy16 = stbvh.render(accel, cam, m, LIGHTS, {"samples": 16, "seed": 1})
    out4 = stbvh.render(accel, cam, m, LIGHTS, {"samples": 4, "seed": 1, "denoising_features": True})
    den4 = denoise.denoise(out4["combined"], out4["denoising_albedo"], out4["denoising_normal"])
    assert den4.shape == (96, 128, 4) and np.array_equal(den4[..., 3], out4["combined"][..., 3])
    e4, e16, d4 = rmse(out4["combined"], ref), rmse(noisy16, ref), rmse(den4, ref)
    print("native scene RMSE against 1024 spp: 4 spp %.4f, 16 spp %.4f, 4 spp denoised %.4f" % (e4, e16, d4))
    assert d4 < e16 < e4


@pytest.mark.skipif(not denoise.available(), reason="OIDN does not load: %s" % denoise.unavailable_reason())
def test_denoise_without_guides_and_bad_images():
    rng = np.random.default_rng(0)
    img = (0.5 + 0.1 * rng.standard_normal((20, 30, 3))).astype(np.float32)
    out = denoise.denoise(img)
    assert out.shape == (20, 30, 3) and out.dtype == np.float32 and out.std() < img.std() / 2
    with pytest.raises(ValueError, match="color must have shape"):
        denoise.denoise(img[..., :2])
    with pytest.raises(ValueError, match="albedo has 30x19 pixels"):
        denoise.denoise(img, img[1:])
    with pytest.raises(ValueError, match="normal needs albedo"):
        denoise.denoise(img, None, img)
    bad = img.copy()
    bad[3, 4, 1] = np.nan
    with pytest.raises(ValueError, match=r"color must be finite: color\[3, 4, 1\]"):
        denoise.denoise(bad)


def _python_with(path_entries, code):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(path_entries))
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)


CHECK_UNAVAILABLE = """
import numpy as np, stbvh
from stbvh import denoise
assert not denoise.available()
try:
    denoise.denoise(np.zeros((4, 4, 3), np.float32))
except denoise.DenoiserUnavailable as e:
    print("UNAVAILABLE:", e)
"""


def test_no_pyoidn_is_a_clear_error(tmp_path):
    # The stbvh package alone, without the pydeps folder beside it (an add-on shipped without the bundle).
    shutil.copytree(os.path.join(BUILD_PYTHON, "stbvh"), tmp_path / "stbvh",
                    ignore=shutil.ignore_patterns("__pycache__"))
    r = _python_with([str(tmp_path)], CHECK_UNAVAILABLE)
    assert r.returncode == 0, r.stderr
    assert "UNAVAILABLE: OpenImageDenoise is not installed: the Python package pyoidn does not import" in r.stdout


@pytest.mark.skipif(not os.path.isdir(os.path.join(BUILD_PYTHON, "pydeps", "pyoidn")), reason="no pydeps")
def test_a_bundle_without_the_library_is_a_clear_error(tmp_path):
    # pyoidn and cffi import, but the OIDN shared libraries are missing from the bundle.
    shutil.copytree(os.path.join(BUILD_PYTHON, "stbvh"), tmp_path / "stbvh",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(os.path.join(BUILD_PYTHON, "pydeps"), tmp_path / "pydeps",
                    ignore=shutil.ignore_patterns("__pycache__", "lib"))
    r = _python_with([str(tmp_path)], CHECK_UNAVAILABLE)
    assert r.returncode == 0, r.stderr
    assert "UNAVAILABLE: the OpenImageDenoise library does not load" in r.stdout
