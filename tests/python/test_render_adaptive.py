"""Adaptive sampling and the time limit through stbvh.render: the settings' validation, the Sample Count
output, threshold 0 = the fixed-sample render bit for bit, thread independence with adaptive sampling on,
and a time limit that stops the render."""

import numpy as np
import pytest

import stbvh
from stbvh import rendering

from test_render_api import LIGHTS, MATS, camera, small_scene


@pytest.fixture(scope="module")
def accel():
    return small_scene().build()


@pytest.mark.parametrize("key,value", [
    ("adaptive_threshold", -0.01), ("adaptive_threshold", float("nan")), ("adaptive_threshold", 1.5),
    ("adaptive_threshold", "x"), ("adaptive_min_samples", -1), ("adaptive_min_samples", 2.5),
    ("time_limit", -1.0), ("time_limit", float("inf")), ("adaptive_bright_linear", "yes")])
def test_bad_values_raise_value_error(accel, key, value):
    with pytest.raises(ValueError, match=r"settings\['%s'\]" % key):
        stbvh.render(accel, camera(8, 6), MATS, LIGHTS, {"samples": 2, key: value})


def test_threshold_zero_is_the_fixed_sample_render(accel):
    plain = rendering.render_full(accel, camera(), MATS, LIGHTS, {"samples": 20, "seed": 3})
    off = rendering.render_full(accel, camera(), MATS, LIGHTS, {"samples": 20, "seed": 3, "adaptive_threshold": 0.0,
                                                                "adaptive_min_samples": 8, "time_limit": 0.0})
    assert np.array_equal(plain["combined"], off["combined"])
    assert off["sample_count"].shape == (24, 32) and (off["sample_count"] == 20).all()
    assert off["stats"]["samples"] == 20 and off["stats"]["mean_samples"] == 20


def test_adaptive_counts_and_thread_independence(accel):
    s = {"samples": 256, "seed": 1, "adaptive_threshold": 0.02, "adaptive_min_samples": 0}
    a = rendering.render_full(accel, camera(), MATS, LIGHTS, dict(s, threads=1))
    b = rendering.render_full(accel, camera(), MATS, LIGHTS, dict(s, threads=2, pass_seconds=1e-3))
    assert np.array_equal(a["combined"], b["combined"])
    assert np.array_equal(a["sample_count"], b["sample_count"])
    n = a["sample_count"]
    # 0.02: automatic Min Samples ceil(16 / 0.02^0.3) = 55, checks after 64, 80, ...: the world stops at 64
    assert n.min() == 64 and n.max() <= 256 and len(np.unique(n)) > 1
    assert (n[0] == 64).all()  # the top row sees only the uniform world: zero noise
    assert a["stats"]["mean_samples"] == pytest.approx(n.mean())
    full = rendering.render_full(accel, camera(), MATS, LIGHTS, {"samples": 256, "seed": 1})
    assert abs(a["combined"][..., :3].mean() / full["combined"][..., :3].mean() - 1) < 0.01


def test_time_limit_stops_the_render(accel):
    out = rendering.render_full(accel, camera(), MATS, LIGHTS, {"samples": 1 << 24, "time_limit": 0.5})
    st = out["stats"]
    # the render stops between tiles: at most about one pass (pass_seconds, 0.25) late, more on a loaded machine
    assert 0.5 <= st["seconds"] < 0.5 + 1.5 and not st["cancelled"]
    assert 0 < st["samples"] < 1 << 24
    assert np.isfinite(out["combined"]).all()
