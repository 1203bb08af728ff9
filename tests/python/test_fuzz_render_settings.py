"""Property fuzzer of stbvh.render's camera, materials, lights and settings dicts: valid dicts with 1-3 values
replaced by junk (NaN, inf, huge, negative, zero, wrong types, nested lists, out-of-range ints), keys deleted or
unknown keys added. Invariant: a ValueError naming the argument ("camera", "settings", "lights[i]",
"materials"), or a finished (or progress-cancelled) image of the right shape whose pixels are all finite.
Anything else is a finding. Runs STBVH_FUZZ_SECONDS (default 20) from a fixed seed sequence."""

import copy
import math
import os
import random
import time

import numpy as np
import pytest

import stbvh

from test_render_api import LIGHTS, MATS, camera, small_scene

SECONDS = float(os.environ.get("STBVH_FUZZ_SECONDS", "20"))
JUNK = [float("nan"), float("inf"), -float("inf"), -1, 0, 1e308, -1e308, 1e-45, 1e-300, 2**63, 10**30, -2**31, "x",
        "", None, [], [1, 2], [[1, 2, 3]], {"a": 1}, True, False, 65537, 1.5, 3, 1e6, -0.0, np.float32(1e38)]
EXTRA_LIGHTS = [{"type": "spot", "energy": 30.0, "position": (0, 0, 4), "direction": (0, 0, -1), "spot_size": 0.8},
                {"type": "area", "shape": "RECTANGLE", "size": 1.0, "size_y": 0.5, "energy": 40.0,
                 "position": (0, 0, 3), "direction": (0, 0, -1)}]
NAMES = ("camera", "materials", "lights", "settings")


def _case(rng):
    cam = camera(8, 6)
    cam.update({"use_dof": True, "focus_distance": 5.0, "aperture_fstop": 2.0, "clip_start": 0.1, "clip_end": 50.0})
    args = {"camera": cam, "materials": copy.deepcopy(MATS), "lights": copy.deepcopy(LIGHTS + EXTRA_LIGHTS),
            "settings": {"samples": 2, "seed": 1, "max_bounces": 2, "filter_width": 1.5, "clamp_direct": 0.0,
                         "rolling_shutter": False, "rolling_shutter_duration": 0.1, "pass_seconds": 0.05,
                         "adaptive_threshold": 0.05, "adaptive_min_samples": 0, "time_limit": 0.0}}
    for _ in range(rng.randint(1, 3)):
        which = rng.choice(NAMES)
        target = args[which]
        if which == "lights":
            target = rng.choice(target)
        op = rng.randrange(6)
        if op == 0 and target:
            del target[rng.choice(sorted(target))]
        elif op == 1:
            target["bogus_" + str(rng.randrange(3))] = 1
        elif target:
            target[rng.choice(sorted(target))] = rng.choice(JUNK)
    return args


def check(accel, args, label):
    started = time.monotonic()

    def progress(fraction, image):
        return time.monotonic() - started < 0.3

    try:
        img = stbvh.render(accel, args["camera"], args["materials"], args["lights"], args["settings"],
                           progress=progress)
    except ValueError as e:
        msg = str(e)
        assert any(n in msg for n in NAMES + ("accel",)), f"{label}: ValueError not naming its argument: {msg}"
        return "refused"
    except Exception as e:  # noqa: BLE001 - any other exception is a finding
        raise AssertionError(f"{label}: {type(e).__name__}: {e}\n{args}") from e
    if isinstance(img, dict):
        img = img["combined"]
    w, h = args["camera"]["width"], args["camera"]["height"]
    assert img.shape == (int(h), int(w), 4), label
    assert np.isfinite(img).all(), f"{label}: non-finite pixels for {args}"
    return "rendered"


@pytest.fixture(scope="module")
def accel():
    return small_scene().build()


def test_fuzz_render_dicts(accel):
    counts = {"rendered": 0, "refused": 0}
    end = time.monotonic() + SECONDS
    seed = 0
    while time.monotonic() < end:
        counts[check(accel, _case(random.Random(seed)), f"seed {seed}")] += 1
        seed += 1
    print(f"\nrender-dict fuzzer: {seed} cases in {SECONDS:.0f} s: {counts}")
    assert counts["refused"] > 0 and (counts["rendered"] > 0 or seed < 50)


# The fuzzer's findings, kept as cases (each gave the error shown before its fix).
FINDINGS = [
    ("settings", "filter_width", 1e-45, "settings['filter_width']"),  # was "filter_width must be > 0" from C++
    ("settings", "clamp_direct", 1e308, "settings['clamp_direct']"),  # was inf in float32, accepted
    ("camera", "height", -float("inf"), "camera['height']"),          # was OverflowError: int(inf)
    ("camera", "transforms", "", "camera['transforms']"),             # was "could not convert string to float"
    ("light0", "type", [1, 2], "lights[0]['type']"),                   # was TypeError: unhashable type: 'list'
]


@pytest.mark.parametrize("where,key,value,named", FINDINGS)
def test_fuzzer_findings_give_a_value_error_naming_the_key(accel, where, key, value, named):
    args = {"camera": camera(8, 6), "materials": copy.deepcopy(MATS), "lights": copy.deepcopy(LIGHTS),
            "settings": {"samples": 1}}
    target = args["lights"][0] if where == "light0" else args[where]
    target[key] = value
    with pytest.raises(ValueError) as e:
        stbvh.render(accel, args["camera"], args["materials"], args["lights"], args["settings"])
    assert named in str(e.value), str(e.value)


@pytest.mark.parametrize("adaptive", [0.0, 0.05])
def test_absurd_world_strength_over_many_samples_stays_finite(accel, adaptive):
    """Seed 41092's finding: a world of strength 1e38 (a float32 the validation accepts) at the default 16
    samples summed past float's range in the film (inf pixels) before contributions were bounded."""
    lights = copy.deepcopy(LIGHTS)
    lights[0]["strength"] = np.float32(1e38)
    assert lights[0]["type"] == "world"
    img = stbvh.render(accel, camera(8, 6), copy.deepcopy(MATS), lights,
                       {"samples": 16, "adaptive_threshold": adaptive})
    img = img["combined"] if isinstance(img, dict) else img
    assert np.isfinite(img).all() and img[..., :3].max() > 1e29
