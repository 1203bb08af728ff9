"""Emissive triangles of instances are next-event-estimation lights, placed with the instance's transform
at the ray time: the closed-form irradiance of an instanced (rotated, scaled, mirrored) emissive square, the
same mean as the square baked into world space when it moves, and far less noise than BSDF sampling alone
(which is what instanced emitters had before: the comparison can fail)."""

import math

import numpy as np
import pytest

import stbvh
from test_render_analytic import add_quad, ortho_down, rect_irradiance

LE = 2.0
MATS = {"base_color": [[1, 1, 1], [0, 0, 0]], "emission": [[0, 0, 0], [LE, LE, LE]]}
UNIT_QUAD = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
QUAD_T = np.array([[0, 1, 2], [0, 2, 3]])


def floor_scene():
    s = stbvh.Scene()
    P, T = [], []
    add_quad(P, T, (0, 0, 0), (50, 0, 0), (0, 50, 0))
    s.add_triangles(np.array(P, np.float32)[None], np.array(T), materials=np.array([0, 0]))
    return s


def emitter_prototype():
    p = stbvh.Scene()
    p.add_triangles(UNIT_QUAD[None], QUAD_T, materials=np.array([1, 1]))
    return p.build()


def placed(angle, mirror, height=1.0, shift=0.0):
    """The unit quad (2 x 2) scaled to 1 x 1, turned about z, mirrored in x, at (shift, 0, height)."""
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    m[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.diag([-0.5 if mirror else 0.5, 0.5, 0.5])
    m[:3, 3] = (shift, 0, height)
    return m


def render(accel, samples=256, seed=0):
    return stbvh.render(accel, ortho_down(4, 0.02, height=0.5), MATS, [],
                        {"samples": samples, "filter": "box", "seed": seed})


@pytest.mark.parametrize("mirror", [False, True])
def test_instanced_emissive_square_gives_the_closed_form_irradiance(mirror):
    # A square turned about its normal lights the point below it as the axis-aligned one.
    s = floor_scene()
    s.add_instance(emitter_prototype(), placed(0.7, mirror).astype(np.float32))
    img = render(s.build())
    expect = rect_irradiance(LE, 1.0, 1.0, 1.0) / math.pi
    assert abs(img[..., 0].mean() / expect - 1) < 0.01, (img[..., 0].mean(), expect)


def test_moving_instanced_emitter_matches_the_baked_one_and_is_sampled_as_a_light():
    keys = np.stack([placed(0.0, False, shift=-0.6), placed(0.9, False, shift=0.6)])  # slides across, turning
    inst = floor_scene()
    inst.add_instance(emitter_prototype(), keys.astype(np.float32))
    # Baked at many vertex steps along the same decomposed motion (rotation about z: angle lerp).
    baked = floor_scene()
    pos = []
    for t in np.linspace(0, 1, 65):
        m = placed(0.9 * t, False, shift=-0.6 + 1.2 * t)
        pos.append(UNIT_QUAD @ m[:3, :3].T.astype(np.float32) + m[:3, 3].astype(np.float32))
    baked.add_triangles(np.array(pos, np.float32), QUAD_T, materials=np.array([1, 1]))
    cam = ortho_down(32, 2.0, height=0.5)

    def two(accel):
        return [stbvh.render(accel, cam, MATS, [], {"samples": 16, "filter": "box", "seed": k})[..., 0]
                for k in (0, 1)]
    a, b = two(inst.build()), two(baked.build())
    noise_a, noise_b = (float(np.sqrt(((x[0] - x[1]) ** 2).mean() / 2)) for x in (a, b))
    n = a[0].size
    diff = abs(np.mean(a) - np.mean(b))
    print("instanced emitter: mean %.5f vs baked %.5f; pixel noise %.5f vs %.5f" % (
        np.mean(a), np.mean(b), noise_a, noise_b))
    assert diff < 4 * math.hypot(noise_a, noise_b) / math.sqrt(2 * n) + 2e-3 * np.mean(b), diff
    # NEE on the instance: its noise is the baked light's, not BSDF sampling's (several times larger).
    assert noise_a < 1.3 * noise_b, (noise_a, noise_b)


def test_emitter_instances_are_lights_each():
    # Two instances of one emitter prototype side by side (one mirrored): twice the irradiance of one.
    one, two = floor_scene(), floor_scene()
    proto = emitter_prototype()
    one.add_instance(proto, placed(0.0, False, shift=0.8).astype(np.float32))
    two.add_instance(proto, placed(0.0, False, shift=0.8).astype(np.float32))
    two.add_instance(proto, placed(0.0, True, shift=-0.8).astype(np.float32))
    e1 = render(one.build())[..., 0].mean()
    e2 = render(two.build())[..., 0].mean()
    assert abs(e2 / e1 - 2.0) < 0.03, (e1, e2)
