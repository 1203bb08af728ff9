"""Renderer against closed-form answers: furnace, light irradiance in Blender's units, sun, spot,
emissive triangles, lights seen by the camera. Every expected value is computed here from a formula."""

import math

import numpy as np
import pytest

import stbvh


def add_quad(P, T, c, u, v):
    c, u, v = (np.asarray(x, np.float64) for x in (c, u, v))
    b = len(P)
    P += [c - u - v, c + u - v, c + u + v, c - u + v]
    T += [[b, b + 1, b + 2], [b, b + 2, b + 3]]


def plane_accel(half=50.0):
    s = stbvh.Scene()
    P, T = [], []
    add_quad(P, T, (0, 0, 0), (half, 0, 0), (0, half, 0))
    s.add_triangles(np.array(P, np.float32)[None], np.array(T))
    return s.build()


def ortho_down(n, scale, height=5.0, x=0.0, y=0.0):
    """Orthographic camera looking down -Z at the plane z = 0; pixel centres on a known grid."""
    m = np.eye(4)
    m[:3, 3] = (x, y, height)
    return {"type": "orthographic", "transforms": m, "width": n, "height": n, "ortho_scale": scale,
            "clip_start": 0.01, "clip_end": 100.0}


def pixel_centres(n, scale, x=0.0, y=0.0):
    """World x, y of the pixel centres of ortho_down (rows top-down)."""
    c = (np.arange(n) + 0.5) / n - 0.5
    X = x + c[None, :] * scale
    Y = y - c[:, None] * scale
    return np.broadcast_to(X, (n, n)), np.broadcast_to(Y, (n, n))


WHITE = {"base_color": [[1.0, 1.0, 1.0]]}


def render(accel, cam, lights, materials=WHITE, **settings):
    s = {"samples": 64, "filter": "box"}
    s.update(settings)
    return stbvh.render(accel, cam, materials, lights, s)


def closed_box_accel():
    s = stbvh.Scene()
    P, T = [], []
    for a in range(3):
        for sign in (-1, 1):
            c, u, v = np.zeros(3), np.zeros(3), np.zeros(3)
            c[a], u[(a + 1) % 3], v[(a + 2) % 3] = sign, 1, 1
            add_quad(P, T, c, u, v)
    s.add_triangles(np.array(P, np.float32)[None], np.array(T))
    return s.build()


@pytest.mark.parametrize("bounces", [0, 1, 4])
def test_closed_furnace_matches_cycles_bounce_counting(bounces):
    # Emission 1, albedo 0.5 everywhere (the conventions note: diffuse 0 -> 1.500, 1 -> 1.750,
    # 4 -> 1.9675 measured, 1.96875 theory): L = sum_{k=0}^{N+1} 0.5^k.
    acc = closed_box_accel()
    cam = {"transforms": np.eye(4), "width": 16, "height": 16, "clip_start": 0.01}
    img = render(acc, cam, [], {"base_color": [[0.5] * 3], "emission": [[1.0] * 3]}, max_bounces=bounces)
    expect = sum(0.5 ** k for k in range(bounces + 2))
    assert abs(img[..., :3].mean() - expect) < 0.005, (img[..., :3].mean(), expect)
    assert np.all(img[..., 3] == 1.0)


@pytest.mark.parametrize("albedo", [0.2, 0.5, 0.9])
def test_open_furnace_world_over_plane(albedo):
    # Uniform world L = 1 over an (effectively infinite) diffuse plane: pixel = albedo (Cycles [E]).
    acc = plane_accel(1000.0)
    img = render(acc, ortho_down(8, 1.0), [{"type": "world", "color": [1, 1, 1], "strength": 1.0}],
                 {"base_color": [[albedo] * 3]})
    assert abs(img[..., :3].mean() - albedo) < 0.002, img[..., :3].mean()


@pytest.mark.parametrize("radius", [0.0, 0.25, 1.0])
def test_point_light_irradiance(radius):
    # E = P cos(theta) / (4 pi (d^2 + r^2)); white Lambert: pixel = E / pi.
    acc = plane_accel()
    n, scale, P, h = 24, 4.0, 100.0, 2.0
    img = render(acc, ortho_down(n, scale), [{"type": "point", "energy": P, "radius": radius, "position": (0, 0, h)}],
                 samples=128)
    X, Y = pixel_centres(n, scale)
    d2 = X ** 2 + Y ** 2 + h ** 2
    expect = P * (h / np.sqrt(d2)) / (4 * math.pi * (d2 + radius ** 2)) / math.pi
    got = img[..., 0]
    # Tilted receivers under a large disk deviate from the cos formula (it is exact on axis only).
    centre = (X ** 2 + Y ** 2) < 0.3 ** 2
    assert abs(got[centre].mean() / expect[centre].mean() - 1) < 0.01
    if radius <= 0.25:
        assert abs(got.mean() / expect.mean() - 1) < 0.01
        assert np.max(np.abs(got / expect - 1)) < 0.05


def test_spot_light_cone_and_cosine():
    # Spot of 120 degrees, no blend, 2 m above: under it E as the point light; 45 degrees off
    # axis the 3.4 spot factor is cos(45); beyond 60 degrees black.
    acc = plane_accel()
    P, h = 200.0, 2.0
    lights = [{"type": "spot", "energy": P, "radius": 0.0, "position": (0, 0, h), "direction": (0, 0, -1),
               "spot_size": math.radians(120), "spot_blend": 0.0}]
    for x, factor in ((0.0, 1.0), (2.0, math.cos(math.pi / 4)), (4.0, 0.0)):
        img = render(acc, ortho_down(4, 0.02, x=x), lights, samples=16)
        d2 = x * x + h * h
        E = P / (4 * math.pi) * (h / math.sqrt(d2)) / d2 * factor
        assert abs(img[..., 0].mean() - E / math.pi) < 0.003 * P / (4 * math.pi * h * h), (x, img[..., 0].mean())


def test_disk_area_light_irradiance():
    # Disk of radius R at height h facing down, radiance P/(4A): E = pi L R^2 / (h^2 + R^2) = P / (4 (h^2 + R^2)).
    acc = plane_accel()
    P, R, h = 50.0, 0.75, 1.5
    light = {"type": "area", "shape": "DISK", "size": 2 * R, "energy": P, "position": (0, 0, h),
             "direction": (0, 0, -1)}
    img = render(acc, ortho_down(4, 0.02), [light], samples=256)
    expect = P / (4 * (h * h + R * R)) / math.pi
    assert abs(img[..., 0].mean() / expect - 1) < 0.01, (img[..., 0].mean(), expect)


def rect_irradiance(L, a, b, h):
    """Irradiance under the centre of an a x b rectangle of radiance L at height h (4 corner rectangles)."""
    def corner(x, y):
        X, Y = x / h, y / h
        return (X / math.sqrt(1 + X * X) * math.atan(Y / math.sqrt(1 + X * X)) +
                Y / math.sqrt(1 + Y * Y) * math.atan(X / math.sqrt(1 + Y * Y))) / (2 * math.pi)
    return 4 * math.pi * L * corner(a / 2, b / 2)


def test_rectangle_area_light_irradiance_and_matrix():
    # Rectangle from a Blender-style matrix (object scale 2 in x enlarges the light, as in Cycles).
    acc = plane_accel()
    P, sx, sy, h = 40.0, 0.5, 1.0, 1.2
    m = np.diag([2.0, 1.0, 1.0, 1.0])  # local -Z points down already; X scaled by 2
    m[:3, 3] = (0, 0, h)
    light = {"type": "area", "shape": "RECTANGLE", "size": sx, "size_y": sy, "energy": P, "matrix": m}
    img = render(acc, ortho_down(4, 0.02), [light], samples=256)
    a, b = 2 * sx, sy
    expect = rect_irradiance(P / (4 * a * b), a, b, h) / math.pi
    assert abs(img[..., 0].mean() / expect - 1) < 0.01, (img[..., 0].mean(), expect)


@pytest.mark.parametrize("tilt_deg", [0.0, 60.0])
def test_sun_white_plane_is_strength_over_pi(tilt_deg):
    acc = plane_accel()
    t = math.radians(tilt_deg)
    S = 3.0
    img = render(acc, ortho_down(4, 1.0), [{"type": "sun", "energy": S, "angle": 0.0,
                                             "direction": (math.sin(t), 0, -math.cos(t))}], samples=4)
    assert abs(img[..., 0].mean() - S * math.cos(t) / math.pi) < 1e-4


def test_sun_with_angle():
    acc = plane_accel()
    S, ang = 1.0, math.radians(10.0)
    img = render(acc, ortho_down(4, 1.0), [{"type": "sun", "energy": S, "angle": ang, "direction": (0, 0, -1)}],
                 samples=64)
    R = math.tan(ang / 2)
    expect = S * (2 / R ** 2) * (math.sqrt(1 + R ** 2) - 1) / math.pi  # note: 0.31770 for 10 degrees
    assert abs(img[..., 0].mean() - expect) < 2e-4


def test_emissive_quad_acts_as_area_light():
    # A two-sided emissive square (radiance Le) above a white plane: E = rect_irradiance (NEE on
    # emissive triangles with MIS).
    s = stbvh.Scene()
    P, T = [], []
    add_quad(P, T, (0, 0, 0), (50, 0, 0), (0, 50, 0))
    add_quad(P, T, (0, 0, 1.0), (0.5, 0, 0), (0, 0.5, 0))
    s.add_triangles(np.array(P, np.float32)[None], np.array(T), materials=np.array([0, 0, 1, 1]))
    acc = s.build()
    Le = 2.0
    mats = {"base_color": [[1, 1, 1], [0, 0, 0]], "emission": [[0, 0, 0], [Le, Le, Le]]}
    img = render(acc, ortho_down(4, 0.02, height=0.5), [], mats, samples=256)
    expect = rect_irradiance(Le, 1.0, 1.0, 1.0) / math.pi
    assert abs(img[..., 0].mean() / expect - 1) < 0.01, (img[..., 0].mean(), expect)


def test_lights_seen_by_camera():
    # Area light P = 4, A = 1 seen from the front by the camera: radiance 1.0; the back: 0. Hidden
    # unless visible_camera (Blender's default for new lights is False).
    acc = plane_accel(0.01)  # a speck far away: the camera sees the lights only
    cam = {"transforms": np.eye(4), "width": 4, "height": 4, "lens_mm": 500.0, "clip_start": 0.01}
    front = {"type": "area", "size": 1.0, "energy": 4.0, "position": (0, 0, -5), "direction": (0, 0, 1),
             "visible_camera": True}
    img = render(acc, cam, [front], samples=4)
    assert abs(img[..., 0].mean() - 1.0) < 1e-4
    back = dict(front, direction=(0, 0, -1))
    assert render(acc, cam, [back], samples=4)[..., 0].max() == 0.0
    hidden = dict(front, visible_camera=False)
    assert render(acc, cam, [hidden], samples=4)[..., 0].max() == 0.0
    # Point light of radius r seen by the camera: radiance P / (4 pi^2 r^2).
    pt = {"type": "point", "energy": 10.0, "radius": 0.5, "position": (0, 0, -5), "visible_camera": True}
    img = render(acc, cam, [pt], samples=4)
    assert abs(img[..., 0].mean() - 10.0 / (4 * math.pi ** 2 * 0.25)) < 1e-4
    # World: colour x strength.
    img = render(acc, cam, [{"type": "world", "color": [0.5, 0.25, 1.0], "strength": 2.0}], samples=1)
    assert np.allclose(img[0, 0, :3], [1.0, 0.5, 2.0])


def test_corner_normals_shade_like_the_tilted_normal():
    # A flat plane whose corner normals all lean 40 degrees: under a sun from straight above the
    # white Lambert plane reads S cos(40) / pi; the normal AOV is the leaning normal. (Below 45
    # degrees: beyond it the view's mirror direction would point under the plane and Cycles'
    # ensure_valid_reflection, which the renderer follows, tilts the normal back.)
    t = math.radians(40)
    n = np.array([0.0, math.sin(t), math.cos(t)], np.float32)
    s = stbvh.Scene()
    P = np.array([[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0]], np.float32)
    s.add_triangles(np.stack([P, P]), np.array([[0, 1, 2], [0, 2, 3]]))
    acc = s.build()
    sun = [{"type": "sun", "energy": 3.0, "angle": 0.0, "direction": (0, 0, -1)}]
    corner = np.broadcast_to(n, (2, 3, 3))
    for normals in ({0: corner}, {0: np.stack([corner, corner])}):
        out = stbvh.render(acc, ortho_down(4, 1.0), WHITE, sun, {"samples": 4, "aovs": True}, normals=normals)
        assert np.allclose(out["combined"][..., :3], 3.0 * math.cos(t) / math.pi, atol=1e-5)
        assert np.allclose(out["normal"], n, atol=1e-5)
    flat = stbvh.render(acc, ortho_down(4, 1.0), WHITE, sun, {"samples": 4})
    assert np.allclose(flat[..., :3], 3.0 / math.pi, atol=1e-5)
    for bad, match in (({1: corner}, r"normals\[1\]: no such geometry"),
                       ({0: corner[:1]}, r"normals\[0\] must have shape \[2, 3, 3\]"),
                       ({0: np.stack([corner] * 3)}, r"normals\[0\]: steps must be 1 or the geometry's 2"),
                       ({0: np.full((2, 3, 3), np.nan)}, r"normals\[0\] must be finite")):
        with pytest.raises(ValueError, match=match):
            stbvh.render(acc, ortho_down(4, 1.0), WHITE, sun, {"samples": 1}, normals=bad)
