"""Closure materials against closed-form answers: white furnaces of glass and mirrors, alpha
cutouts seen through and casting shadows, the two-colour form equal to a diffuse closure, and
ValueErrors for bad closures. Every expected value is computed here from a formula."""

import math

import numpy as np
import pytest

import stbvh

from test_render_analytic import add_quad, closed_box_accel, ortho_down

WORLD = [{"type": "world", "color": [1, 1, 1], "strength": 1.0}]


def planes_accel(heights, half=1000.0):
    """Horizontal squares at the given heights, material i on plane i."""
    s = stbvh.Scene()
    P, T, M = [], [], []
    for i, z in enumerate(heights):
        add_quad(P, T, (0, 0, z), (half, 0, 0), (0, half, 0))
        M += [i, i]
    s.add_triangles(np.array(P, np.float32)[None], np.array(T), materials=np.array(M))
    return s.build()


def render(acc, cam, lights, closures, **settings):
    s = {"samples": 64, "filter": "box", "max_bounces": 16}
    s.update(settings)
    return stbvh.render(acc, cam, {"closures": closures}, lights, s)


@pytest.mark.parametrize("roughness", [0.0, 0.3])
def test_glass_box_white_furnace(roughness):
    # A closed white glass box in a uniform world: smooth glass only redirects light, so every pixel
    # is the world (1). Rough single-scatter GGX glass loses a little (test_bsdf.cpp: < 4% per
    # interaction at most angles); bounded by 10% over the whole image.
    acc = closed_box_accel()
    m = np.eye(4)
    m[:3, 3] = (0.3, 0.2, 4.0)
    cam = {"transforms": m, "width": 12, "height": 12, "lens_mm": 30.0}
    glass = [{"type": "glass", "color": 1.0, "roughness": roughness, "ior": 1.45}]
    img = render(acc, cam, WORLD, [glass], samples=128, max_bounces=64)
    mean = img[..., :3].mean()
    if roughness == 0.0:
        assert abs(mean - 1.0) < 0.01, mean
    else:
        assert 0.9 < mean <= 1.005, mean


@pytest.mark.parametrize("kind", ["glossy", "principled"])
def test_mirror_plane_reflects_the_world(kind):
    # A white perfect mirror (Glossy roughness 0 / Principled metallic 1 roughness 0) over nothing:
    # the camera sees the world reflected, radiance 1 exactly.
    acc = planes_accel([0.0])
    c = ({"type": "glossy", "color": 1.0, "roughness": 0.0} if kind == "glossy" else
         {"type": "principled", "base_color": 1.0, "metallic": 1.0, "roughness": 0.0})
    img = render(acc, ortho_down(4, 1.0), WORLD, [[c]], samples=4)
    assert np.allclose(img[..., :3], 1.0, atol=1e-5), img[..., :3].mean()


@pytest.mark.parametrize("alpha", [0.25, 0.7])
def test_alpha_card_seen_through_and_shadowing(alpha):
    # A black card with Principled alpha a at z = 1 over a white Lambert ground at z = 0, lit by a
    # sun of strength S from straight above: the ground receives (1 - a)·S, so its radiance is
    # (1 - a)·S/π, and the camera sees it through the card with weight (1 - a): (1 - a)²·S/π.
    acc = planes_accel([0.0, 1.0])
    S = 2.0
    card = [{"type": "principled", "base_color": 0.0, "specular": 0.0, "alpha": alpha}]
    ground = [{"type": "diffuse", "color": 1.0}]
    img = render(acc, ortho_down(8, 1.0), [{"type": "sun", "energy": S, "angle": 0.0, "direction": (0, 0, -1)}],
                 [ground, card], samples=256)
    expect = (1 - alpha) ** 2 * S / math.pi
    assert abs(img[..., 0].mean() / expect - 1) < 0.03, (img[..., 0].mean(), expect)
    # Film transparent: the world is not seen, and alpha is the card's coverage over the void.
    acc2 = planes_accel([1.0])
    img2 = render(acc2, ortho_down(8, 1.0), WORLD, [card], samples=256, film_transparent=True)
    assert abs(img2[..., 3].mean() - alpha) < 0.03, img2[..., 3].mean()


def test_two_colour_form_equals_a_diffuse_plus_emission_closure():
    acc = planes_accel([0.0])
    lights = [{"type": "point", "energy": 50.0, "position": (0.3, 0.1, 2.0)}] + WORLD
    s = {"samples": 16, "filter": "box"}
    a = stbvh.render(acc, ortho_down(8, 4.0), {"base_color": [[0.6, 0.5, 0.4]], "emission": [[0.1, 0.1, 0.1]]},
                     lights, s)
    b = stbvh.render(acc, ortho_down(8, 4.0), {"closures": [[{"type": "diffuse", "color": [0.6, 0.5, 0.4]},
                                                              {"type": "emission", "color": 0.1}]]}, lights, s)
    assert np.array_equal(a, b)


def test_mix_weights_scale_closures():
    # Mix Shader weights: 0.3 white diffuse + 0.7 black diffuse under the world = albedo 0.3.
    acc = planes_accel([0.0])
    img = render(acc, ortho_down(8, 1.0), WORLD, [[{"type": "diffuse", "color": 1.0, "weight": 0.3},
                                                  {"type": "diffuse", "color": 0.0, "weight": 0.7}]])
    assert abs(img[..., :3].mean() - 0.3) < 0.003


@pytest.mark.parametrize("bad, match", [
    ({"type": "velvet"}, r"\['type'\] must be one of"),
    ({"type": "glossy", "roughness": 2.0}, r"\[0\]\[0\]\['roughness'\] must be in \[0, 1\]"),
    ({"type": "diffuse", "colour": 1.0}, r"unknown keys \['colour'\]"),
    ({"type": "principled", "base_color": [1, 2]}, r"\['base_color'\] must be 3 numbers"),
    ({"type": "principled_v2", "distribution": "BECKMANN"}, r"\['distribution'\] must be one of \['GGX', 'MULTI_GGX'\]"),
    ({"type": "principled_v2", "sheen_roughness": 2.0}, r"\['sheen_roughness'\] must be in \[0, 1\]"),
    ({"type": "principled_v2", "specular": 0.5}, r"unknown keys \['specular'\] for a principled_v2"),
    ({"type": "glossy", "masking": "smith"}, r"\['masking'\] must be one of \['height_correlated', 'separable'\]"),
    ({"type": "glass", "masking": "separable"}, r"unknown keys \['masking'\] for a glass closure"),
])
def test_bad_closures_raise_value_error(bad, match):
    acc = planes_accel([0.0])
    with pytest.raises(ValueError, match=match):
        render(acc, ortho_down(2, 1.0), WORLD, [[bad]], samples=1)


def _write_texture(path, img):
    stbvh.write_image(str(path), img)
    return str(path)


def test_textured_albedo_under_a_white_world(tmp_path):
    # A plane with UVs 0..1 across the view, its diffuse colour from an 8x8 Non-Color EXR (closest):
    # under a uniform world of 1 every pixel reads the texel at its UV (open furnace: pixel = albedo).
    # The alpha channel drives a Mix Shader factor on a second plane: pixel = 0.2 + 0.6·alpha.
    n = 8
    tex = np.zeros((n, n, 4), np.float32)
    yy, xx = np.mgrid[0:n, 0:n]
    tex[..., 0], tex[..., 1], tex[..., 2] = xx / n, yy / n, 0.5
    tex[..., 3] = (xx + yy) % 2
    path = _write_texture(tmp_path / "albedo.exr", tex)
    s = stbvh.Scene()
    P = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], np.float32)
    T = np.array([[0, 1, 2], [0, 2, 3]])
    s.add_triangles(P[None], T)
    acc = s.build()
    uv_of = {0: (0, 0), 1: (1, 0), 2: (1, 1), 3: (0, 1)}
    uvs = {0: np.array([[uv_of[int(i)] for i in t] for t in T], np.float32)}
    textures = [{"path": path, "colorspace": "Non-Color", "interpolation": "Closest"}]
    mats = {"textures": textures, "closures": [[{"type": "diffuse", "color": {"texture": 0}}]]}
    cam = ortho_down(n, 1.0)
    img = stbvh.render(acc, cam, mats, WORLD, {"samples": 512, "filter": "box"}, uvs=uvs)
    # Row 0 of the picture is the top (+y, v = 1): texel row 0 of the image (top-down) as well.
    assert np.allclose(img[..., :3], tex[..., :3], atol=0.015), np.abs(img[..., :3] - tex[..., :3]).max()
    mix = {"textures": textures, "closures": [[
        {"type": "diffuse", "color": 0.2, "factors": [{"texture": 0, "channel": "alpha", "invert": True}]},
        {"type": "diffuse", "color": 0.8, "factors": [{"texture": 0, "channel": "alpha"}]}]]}
    img = stbvh.render(acc, cam, mix, WORLD, {"samples": 512, "filter": "box"}, uvs=uvs)
    assert np.allclose(img[..., 0], 0.2 + 0.6 * tex[..., 3], atol=0.015)
    with pytest.raises(ValueError, match=r"cannot read '/nonexistent.png'"):
        stbvh.render(acc, cam, {"textures": ["/nonexistent.png"], "closures": [[{"type": "diffuse"}]]}, WORLD,
                     {"samples": 1})
    with pytest.raises(ValueError, match=r"texture index must be in \[0, 1\)"):
        stbvh.render(acc, cam, {"textures": textures, "closures": [[{"type": "diffuse", "color": {"texture": 3}}]]},
                     WORLD, {"samples": 1})
    with pytest.raises(ValueError, match=r"uvs\[0\] must have shape \[2, 3, 2\]"):
        stbvh.render(acc, cam, mats, WORLD, {"samples": 1}, uvs={0: np.zeros((2, 3), np.float32)})


def _equirect(path, w=64, h=32, sun=(0.3, 0.75), sun_radius=3, sun_value=200.0, base=0.5):
    """A small equirectangular EXR: a uniform base and a bright sun-like spot at (u, v)."""
    img = np.full((h, w, 4), base, np.float32)
    img[..., 3] = 1
    yy, xx = np.mgrid[0:h, 0:w]
    cx, cy = sun[0] * w, (1 - sun[1]) * h  # image rows top-down, v up
    img[((xx + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2) < sun_radius ** 2, :3] = sun_value
    stbvh.write_image(str(path), img)
    return img


def test_environment_furnace_and_constant_world(tmp_path):
    # An environment map of constant 0.5 behaves as a constant world of 0.5: a white closed-off
    # furnace (plane) reads 0.5, the world seen by the camera reads 0.5.
    _equirect(tmp_path / "flat.exr", sun_value=0.5)
    env = {"type": "world", "strength": 2.0, "color": [1, 1, 1],
           "environment": {"path": str(tmp_path / "flat.exr"), "colorspace": "Non-Color"}}
    acc = planes_accel([0.0])
    img = render(acc, ortho_down(8, 1.0), [env], [[{"type": "diffuse", "color": 0.8}]])
    assert abs(img[..., :3].mean() - 0.8) < 0.005, img[..., :3].mean()


def test_environment_sun_spot_irradiance(tmp_path):
    # A bright spot in the map lights a white plane: the irradiance is the map's integral over the
    # upper hemisphere weighted by cos θ, computed here from the pixels (texel centres, solid angle
    # of each texel); importance sampling must reproduce it (few samples, small error).
    w, h = 64, 32
    img = _equirect(tmp_path / "sun.exr", w, h, sun=(0.3, 0.8), sun_value=200.0, base=0.2)
    v = 1 - (np.arange(h) + 0.5) / h
    theta = np.pi * (1 - v)
    dA = (2 * np.pi / w) * (np.pi / h) * np.sin(theta)
    cos_t = np.cos(theta)
    E = (img[..., 0] * (dA * np.clip(cos_t, 0, None))[:, None]).sum()
    acc = planes_accel([0.0])
    lights = [{"type": "world", "environment": {"path": str(tmp_path / "sun.exr"), "colorspace": "Non-Color",
                                                 "interpolation": "Closest"}}]
    out = render(acc, ortho_down(4, 1.0), lights, [[{"type": "diffuse", "color": 1.0}]], samples=256, max_bounces=0)
    got = out[..., 0].mean()
    assert abs(got / (E / np.pi) - 1) < 0.02, (got, E / np.pi)
    # Rotating the map by 180° about x puts the spot below the horizon: only the base lights it.
    R = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
    lights[0]["environment"]["rotation"] = R
    out = render(acc, ortho_down(4, 1.0), lights, [[{"type": "diffuse", "color": 1.0}]], samples=256, max_bounces=0)
    flipped = img[::-1, ::-1]  # R·d flips z and y: v -> 1 - v, and u mirrored
    E2 = (flipped[..., 0] * (dA * np.clip(cos_t, 0, None))[:, None]).sum()
    assert abs(out[..., 0].mean() / (E2 / np.pi) - 1) < 0.02, (out[..., 0].mean(), E2 / np.pi)


def test_textured_scene_dump_round_trip(tmp_path):
    # A scene dump of a textured material keeps its texture table (it failed to load before: the closures
    # named texture 0 of an empty table) and renders the same image as the scene it was written from.
    from stbvh import render_dump
    tex = np.zeros((4, 4, 4), np.float32)
    tex[..., 0], tex[..., 3] = np.arange(16).reshape(4, 4) / 16.0, 1.0
    path = _write_texture(tmp_path / "albedo.exr", tex)
    P = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], np.float32)
    T = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    uv_of = {0: (0, 0), 1: (1, 0), 2: (1, 1), 3: (0, 1)}
    uvs = np.array([[uv_of[int(i)] for i in t] for t in T], np.float32)
    mats = {"base_color": [[0.8, 0.8, 0.8]], "textures": [{"path": path, "colorspace": "Non-Color"}],
            "closures": [[{"type": "diffuse", "color": {"texture": 0}}]]}
    cam, settings = ortho_down(8, 1.0), {"samples": 4, "filter": "box"}
    dump_path = tmp_path / "scene.npz"
    render_dump.save_dump(dump_path, [{"positions": P, "indices": T, "uvs": uvs}], cam, mats, WORLD, settings)
    d = render_dump.load_dump(dump_path)
    assert d["materials"]["textures"] == mats["textures"]
    from_dump = stbvh.render(render_dump.build_scene(d), d["camera"], d["materials"], d["lights"], d["settings"],
                             uvs=render_dump.dump_uvs(d))
    s = stbvh.Scene()
    s.add_triangles(P[None], T)
    direct = stbvh.render(s.build(), cam, mats, WORLD, settings, uvs={0: uvs})
    assert np.array_equal(from_dump, direct)
    assert from_dump[..., 0].max() > 0.5  # the texture was read


def test_glossy_masking_furnace():
    # A white rough Glossy plane (roughness 0.8) in a uniform white world. Head-on, height-correlated masking
    # (Cycles 4's GGX Glossy) gives the single-scatter albedo E(0.8, 1) = 0.5552 of Cycles 4's table_ggx_E (as the
    # Principled v2 GGX metal below), and so does separable masking (Cycles 3.4's): the view's masking is 1
    # there. Seen at 60 degrees from the normal, separable masking G1(o) G1(i) shadows more than the
    # height-correlated 1 / (1 + Λo + Λi), so its plane is darker.
    acc = planes_accel([0.0])
    c, s = math.cos(math.radians(60.0)), math.sin(math.radians(60.0))
    tilted = ortho_down(8, 1.0)
    tilted["transforms"] = np.array([[1, 0, 0, 0], [0, c, -s, -5 * s], [0, s, c, 5 * c], [0, 0, 0, 1]], float)
    means = {}
    for masking in ("separable", "height_correlated"):
        glossy = [[{"type": "glossy", "color": 1.0, "roughness": 0.8, "masking": masking}]]
        means[masking, "head-on"] = render(acc, ortho_down(8, 1.0), WORLD, glossy, samples=256)[..., :3].mean()
        means[masking, "60"] = render(acc, tilted, WORLD, glossy, samples=256)[..., :3].mean()
    print("glossy masking furnace:", means)
    for masking in ("separable", "height_correlated"):
        assert abs(means[masking, "head-on"] - 0.5552) < 0.01, means
    assert means["separable", "60"] < means["height_correlated", "60"] - 0.01, means


@pytest.mark.parametrize("distribution, expected, tol", [("MULTI_GGX", 1.0, 0.01), ("GGX", 0.5552, 0.01)])
def test_principled_v2_white_metal_furnace(distribution, expected, tol):
    # A white Principled v2 metal plane (roughness 0.8) in a uniform white world, seen head-on: with
    # Multiscatter GGX Cycles 4.5 preserves all the energy (pixel 1); with GGX the pixel is the
    # single-scatter albedo E(0.8, 1) of Cycles' table_ggx_E (row cos = 1, between roughness columns
    # 24 and 25: 0.592102 + 0.8 * (0.546006 - 0.592102) = 0.5552).
    acc = planes_accel([0.0])
    metal = [{"type": "principled_v2", "base_color": 1.0, "metallic": 1.0, "roughness": 0.8,
              "distribution": distribution}]
    img = render(acc, ortho_down(8, 1.0), WORLD, [metal], samples=256)
    mean = img[..., :3].mean()
    assert abs(mean - expected) < tol, mean
