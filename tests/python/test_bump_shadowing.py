"""The bump shadowing term of diffuse lobes under a mapped normal, against its closed form: a Lambert plane
(albedo 0.8) whose Normal input is a constant normal tilted 33.7 degrees, in a uniform white world, seen from
straight above. The pixel is the cosine-weighted integral over the upper hemisphere of the term:
Cycles 3.x's (Chiang et al. 2019) gives 0.6463, Cycles 4.5's microfacet-based one (Conty Estevez et al. 2019)
0.6799 (both integrated here numerically; Cycles 4.5 itself renders 0.6799 for this scene in bpy 4.5), and no
term at all ρ(1 + cos θ)/2 = 0.7329."""

import math

import numpy as np
import pytest

import stbvh

from test_render_analytic import ortho_down
from test_render_materials import WORLD, planes_accel

N = np.array([0.4707, 0.4707, 1.0]) / np.linalg.norm([0.4707, 0.4707, 1.0])


def _chiang(n0, n, wi):
    with np.errstate(all="ignore"):
        g = (wi @ n0) / ((wi @ n) * (n0 @ n))
    return np.where(g >= 1, 1.0, np.where(g < 0, 0.0, -g ** 3 + g ** 2 + g))


def _microfacet(n0, n, wi):
    cos_i, cos_d, cos_ni = wi @ n0, n0 @ n, wi @ n
    a2 = min(max(0.125 * (1.0 / cos_d ** 2 - 1.0), 0.0), 1.0)
    with np.errstate(all="ignore"):
        g = 2.0 / (1.0 + np.sqrt(1.0 + a2 * (1.0 / cos_i ** 2 - 1.0)))
    return np.where(cos_i * cos_d * cos_ni < 0, 0.0, np.where(cos_i < 1e-6, 0.0, g))


def expected(term, n=400000):
    """0.8/π ∫ max(N·ω, 0) term(ω) dω over the upper hemisphere (stratified uniform directions)."""
    u = (np.arange(n) + 0.5) / n
    v = (np.arange(n) * 0.6180339887) % 1.0
    r = np.sqrt(1 - u * u)
    w = np.stack([r * np.cos(2 * math.pi * v), r * np.sin(2 * math.pi * v), u], 1)
    f = 0.8 / math.pi * np.maximum(w @ N, 0.0) * term(np.array([0.0, 0.0, 1.0]), N, w)
    return float(f.mean() * 2 * math.pi)


@pytest.mark.parametrize("microfacet", [False, True])
def test_mapped_lambert_plane_in_a_uniform_world(microfacet):
    acc = planes_accel([0.0])
    normal = {"program": [{"op": "const", "dst": 0, "value": N.tolist()}], "out": 0}
    c = [{"type": "diffuse", "color": 0.8, "normal": normal}]
    s = {"samples": 512, "filter": "box", "max_bounces": 4, "microfacet_bump_shadowing": microfacet}
    img = stbvh.render(acc, ortho_down(4, 1.0), {"closures": [c], "textures": []}, WORLD, s)
    got = float(img[..., :3].mean())
    want = expected(_microfacet if microfacet else _chiang)
    other = expected(_chiang if microfacet else _microfacet)
    print("bump shadowing (%s): rendered %.4f, closed form %.4f (other term %.4f)" % (
        "microfacet" if microfacet else "Chiang", got, want, other))
    assert abs(want - (0.6799 if microfacet else 0.6463)) < 5e-4
    assert abs(got - want) < 0.004, (got, want)
