"""Auto steps on transform motion measure the interpolation the renderer does (decomposed transforms,
slerped rotation), not chords between vertex positions: a wheel spinning at constant speed keeps 2
transform samples where chords needed dozens; a rotation that starts mid-shutter needs more. A wheel that is
baked (instancing off) still measures chords, since its vertices are what the renderer interpolates."""

import math

import numpy as np

import addon_testlib as lib
from test_instancing import export, wheel_scene

TOL = 0.01  # world units (the wheel is 2.6 units across)


def auto_wheel(keys=None):
    sc = wheel_scene(floor=False)
    wheel = sc.objects["Wheel"]
    if keys is not None:
        wheel.animation_data_clear()
        lib.key_linear(wheel, "rotation_euler", keys, index=1)
        sc.frame_set(5)
    lib.auto(wheel, TOL, dense=33)
    return sc


def wheel_of(ex):
    return next(g for g in ex.geometries if g["name"] == "Wheel")


def test_constant_spin_keeps_two_transform_samples_at_auto():
    ex = export(auto_wheel())
    w = wheel_of(ex)
    assert "instance" in w and w["instance"]["matrices"].shape[0] == 2, w["steps"]
    assert w["auto_error"] is not None and w["auto_error"] <= TOL


def test_rotation_starting_mid_shutter_needs_more_samples():
    # Still until frame 5 (the shutter centre), then 300 degrees per frame: a kink at the centre.
    ex = export(auto_wheel([(1, 0.0), (5, 0.0), (11, 6 * math.radians(300))]))
    w = wheel_of(ex)
    n = w["instance"]["matrices"].shape[0]
    assert 2 < n < 33, n
    assert w["auto_error"] is not None and w["auto_error"] <= TOL


def test_a_baked_wheel_still_measures_chords():
    sc = auto_wheel()
    sc.stbvh.instance_rigid = False
    try:
        w = wheel_of(export(sc))
    finally:
        sc.stbvh.instance_rigid = True
    assert "instance" not in w
    assert w["steps"] > 5, w["steps"]  # 150 degrees of arc in chords within 0.01
    # The baked chords are within the tolerance of the dense arc at the kept steps' midpoints too.
    assert w["auto_error"] is not None and w["auto_error"] <= TOL
    assert np.isfinite(w["positions"]).all()
