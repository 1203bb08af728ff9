"""OpenImageDenoise from native code (native/python/oidn_library.cpp): the render session's thread denoises the
Rendered viewport with OIDN's C API, loaded with dlopen from the library pyoidn ships, with no Python. Its result
against pyoidn's (stbvh.denoise.denoise) on the same inputs, the session's denoised images, a library that does
not load or lacks OIDN's functions, and stop() while OIDN runs."""

import ctypes.util
import os
import time

import numpy as np
import pytest

import stbvh
from stbvh import denoise

from test_denoise import LIGHTS, floor_and_box, mats, tilted_camera

pytestmark = pytest.mark.skipif(not denoise.available(), reason="OIDN does not load: %s" % denoise.unavailable_reason())

MATS = mats([{"type": "principled", "base_color": [0.7, 0.7, 0.7], "roughness": 0.4}],
            [{"type": "diffuse", "color": [0.8, 0.3, 0.1]}])


@pytest.fixture(scope="module")
def accel():
    return floor_and_box()


@pytest.fixture(scope="module")
def noisy(accel):
    return stbvh.render(accel, tilted_camera(96, 64), MATS, LIGHTS,
                        {"samples": 4, "seed": 2, "denoising_features": True})


def _wait(session, timeout=120.0):
    t0 = time.perf_counter()
    while not session.done and time.perf_counter() - t0 < timeout:
        time.sleep(0.01)
    return session.done


def _options(**kw):
    return dict({"library": denoise.library_path(), "start_sample": 1, "prefilter": False}, **kw)


def test_library_path_is_pyoidns_library_without_importing_it():
    path = denoise.library_path()
    assert os.path.isfile(path) and path.endswith(os.path.join("pyoidn", "oidn", "lib", "libOpenImageDenoise.so"))


@pytest.mark.parametrize("prefilter", [False, True])
def test_native_denoise_equals_pyoidns(noisy, prefilter):
    args = (noisy["combined"], noisy["denoising_albedo"], noisy["denoising_normal"])
    via_python = denoise.denoise(*args, prefilter=prefilter)
    native = denoise.denoise_native(*args, prefilter=prefilter)
    diff = np.abs(native - via_python)
    scale = float(np.abs(via_python[..., :3]).max())
    print("prefilter %s: native against pyoidn max |diff| %.2e of max %.3f" % (prefilter, diff.max(), scale))
    assert native.shape == via_python.shape == (64, 96, 4)
    assert np.array_equal(native[..., 3], noisy["combined"][..., 3])
    assert diff.max() <= 1e-5 * max(scale, 1.0), diff.max()
    assert np.abs(native - noisy["combined"]).max() > 1e-3  # it did denoise


def test_native_denoise_without_guides_and_bad_input(noisy):
    rgba = noisy["combined"]
    assert np.abs(denoise.denoise_native(rgba) - denoise.denoise(rgba)).max() <= 1e-5
    rgb = denoise.denoise_native(rgba[..., :3], noisy["denoising_albedo"], noisy["denoising_normal"])
    assert rgb.shape == (64, 96, 3)
    with pytest.raises(ValueError, match="albedo has 96x63 pixels"):
        denoise.denoise_native(rgba, noisy["denoising_albedo"][1:], noisy["denoising_normal"])
    with pytest.raises(ValueError, match="go together"):
        denoise.denoise_native(rgba, noisy["denoising_albedo"])
    with pytest.raises(denoise.DenoiserUnavailable, match="does not load: .*no-such-oidn.so"):
        denoise.denoise_native(rgba, library="/nonexistent/no-such-oidn.so")


def test_session_denoises_on_its_thread_as_pyoidn_does(accel):
    settings = {"samples": 8, "seed": 3, "threads": 2, "pass_seconds": 1e-3}
    s = stbvh.rendering.render_start(accel, tilted_camera(96, 64), MATS, LIGHTS, settings,
                                     denoise=_options(min_interval=0.0, interval_factor=0.0))
    assert _wait(s)
    assert s.error is None and s.denoise_error is None, (s.error, s.denoise_error)
    version, clean, fraction = s.latest()
    passes, image, _ = s.latest(denoised=False)
    guides = s.features()
    # every pass with a sample in every pixel (the start sample) denoised (no spacing asked), the last one at the
    # last sample: the image latest() returns
    assert 2 <= len(s.denoise_seconds) <= passes and s.denoised_samples == s.samples == 8 and fraction == 1.0
    # one version for each pass shown noisy (until the first denoised image is made), then for each denoised one
    assert version == passes + 1
    ref = denoise.denoise(image, guides["albedo"], guides["normal"], prefilter=False)
    assert np.abs(clean - ref).max() <= 1e-5, np.abs(clean - ref).max()
    assert np.abs(clean - image).max() > 1e-3


def test_session_spaces_its_denoised_images(accel):
    settings = {"samples": 400, "seed": 3, "threads": 2, "pass_seconds": 1e-3}
    s = stbvh.rendering.render_start(accel, tilted_camera(48, 32), MATS, LIGHTS, settings,
                                     denoise=_options(start_sample=5, min_interval=60.0))
    assert _wait(s)
    passes = s.latest(denoised=False)[0]
    # the first at 5 samples or more, none within the minute after, the last at the last sample
    assert passes > 4 and len(s.denoise_seconds) == 2 and s.denoised_samples == 400, (passes, s.denoise_seconds)


def test_a_library_that_does_not_load_leaves_the_noisy_image(accel):
    settings = {"samples": 4, "seed": 3, "threads": 2, "pass_seconds": 1e-3}
    ref = stbvh.render(accel, tilted_camera(48, 32), MATS, LIGHTS, dict(settings, denoising_features=True))
    libm = ctypes.util.find_library("m")  # loads, but is no OIDN
    for library, reason in (("/nonexistent/libOpenImageDenoise.so", "does not load: /nonexistent/"),
                            (libm, "has no oidnNewDevice")):
        s = stbvh.rendering.render_start(accel, tilted_camera(48, 32), MATS, LIGHTS, settings,
                                         denoise=_options(library=library))
        assert _wait(s)
        assert s.error is None and reason in (s.denoise_error or ""), s.denoise_error
        version, image, fraction = s.latest()
        assert version == s.latest(denoised=False)[0] and fraction == 1.0 and not s.denoise_seconds
        assert np.array_equal(image, ref["combined"])


def test_stop_during_denoise_returns_promptly(accel):
    settings = {"samples": 100000, "seed": 3, "threads": 2, "pass_seconds": 0.05}
    cam = tilted_camera(1920, 1080)

    def first_pass(session):
        """Wait for the first pass with a sample in every pixel: OIDN starts on it (start sample 1)."""
        t0 = time.perf_counter()
        while session.samples == 0 and time.perf_counter() - t0 < 300:
            time.sleep(0.005)
        return time.perf_counter()

    full = stbvh.rendering.render_start(accel, cam, MATS, LIGHTS, settings, denoise=_options())
    t_pass = first_pass(full)
    while not full.denoise_seconds and time.perf_counter() - t_pass < 300:
        time.sleep(0.01)
    oidn_seconds = full.denoise_seconds[0]
    full.stop()
    s = stbvh.rendering.render_start(accel, cam, MATS, LIGHTS, settings, denoise=_options())
    first_pass(s)
    time.sleep(min(0.2, 0.2 * oidn_seconds))  # OIDN runs now on the session's thread
    assert not s.denoise_seconds
    t0 = time.perf_counter()
    s.stop()
    stop_seconds = time.perf_counter() - t0
    print("1920x1080: one OIDN call %.2f s; stop() during it returned in %.3f s" % (oidn_seconds, stop_seconds))
    assert s.done and not s.denoise_seconds and s.denoise_error is None
    assert stop_seconds < max(0.3, 0.25 * oidn_seconds), (stop_seconds, oidn_seconds)
