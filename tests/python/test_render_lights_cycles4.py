"""The Cycles 4.x light model (``"convention": "cycles-4"``, what the add-on sends from Blender 4.0+) against
closed-form answers, next to the 3.4 model it replaces; and its bad input. Formulas: the module doc of
stbvh/rendering.py (from Cycles 4.5's kernel/light/*.h and scene/light.cpp)."""

import math

import numpy as np
import pytest

import stbvh
from test_render_analytic import ortho_down, pixel_centres, plane_accel, rect_irradiance, render

C4 = {"convention": "cycles-4"}


def test_area_light_radiance_is_power_over_pi_area():
    # Seen by the camera from the front: P/(pi A) in 4.x (the light emits P watts), P/(4A) in 3.4.
    acc = plane_accel(0.01)
    cam = {"transforms": np.eye(4), "width": 4, "height": 4, "lens_mm": 500.0, "clip_start": 0.01}
    light = {"type": "area", "size": 1.0, "size_y": 2.0, "shape": "RECTANGLE", "energy": 4.0,
             "position": (0, 0, -5), "direction": (0, 0, 1), "visible_camera": True}
    v4 = render(acc, cam, [dict(light, **C4)], samples=4)[..., 0].mean()
    v3 = render(acc, cam, [light], samples=4)[..., 0].mean()
    assert abs(v4 - 4.0 / (math.pi * 2.0)) < 1e-4, v4
    assert abs(v3 - 4.0 / (4.0 * 2.0)) < 1e-4, v3
    # Normalize off: the radiance is P / pi whatever the size.
    v = render(acc, cam, [dict(light, normalize=False, **C4)], samples=4)[..., 0].mean()
    assert abs(v - 4.0 / math.pi) < 1e-4, v


def test_rectangle_irradiance_in_4x():
    acc = plane_accel()
    P, a, b, h = 40.0, 1.0, 0.5, 1.2
    light = {"type": "area", "shape": "RECTANGLE", "size": a, "size_y": b, "energy": P, "position": (0, 0, h),
             "direction": (0, 0, -1), **C4}
    img = render(acc, ortho_down(4, 0.02), [light], samples=256)
    expect = rect_irradiance(P / (math.pi * a * b), a, b, h) / math.pi
    assert abs(img[..., 0].mean() / expect - 1) < 0.01, (img[..., 0].mean(), expect)


@pytest.mark.parametrize("angle_deg", [8.0, 30.0])
def test_soft_sun_irradiance_is_exactly_its_strength(angle_deg):
    # 4.x: a cone of half angle angle/2 and radiance S/(pi sin^2): E = S (a white plane renders S/pi);
    # 3.4: S (2/R^2)(sqrt(1+R^2) - 1), R = tan(angle/2) (0.12% darker at 8 degrees, 1.7% at 30).
    acc = plane_accel()
    S, ang = 3.0, math.radians(angle_deg)
    sun = {"type": "sun", "energy": S, "angle": ang, "direction": (0, 0, -1)}
    v4 = render(acc, ortho_down(4, 1.0), [dict(sun, **C4)], samples=256)[..., 0].mean()
    v3 = render(acc, ortho_down(4, 1.0), [sun], samples=256)[..., 0].mean()
    R = math.tan(ang / 2)
    assert abs(v4 / (S / math.pi) - 1) < 2e-4, v4
    assert abs(v3 / (S * (2 / R ** 2) * (math.sqrt(1 + R ** 2) - 1) / math.pi) - 1) < 2e-4, v3
    # Normalize off: the radiance is S itself, E = S pi sin^2(angle/2).
    v = render(acc, ortho_down(4, 1.0), [dict(sun, normalize=False, **C4)], samples=256)[..., 0].mean()
    assert abs(v / (S * math.sin(ang / 2) ** 2) - 1) < 2e-4, v


def test_spot_light_has_no_cosine_in_4x():
    # 45 degrees off the axis of a 120-degree spot: factor 1 in 4.x (smoothstep alone), cos 45 in 3.4.
    acc = plane_accel()
    P, h, x = 200.0, 2.0, 2.0
    spot = {"type": "spot", "energy": P, "radius": 0.0, "position": (0, 0, h), "direction": (0, 0, -1),
            "spot_size": math.radians(120), "spot_blend": 0.0}
    d2 = x * x + h * h
    E = P / (4 * math.pi) * (h / math.sqrt(d2)) / d2
    for light, factor in ((dict(spot, **C4), 1.0), (spot, math.cos(math.pi / 4))):
        got = render(acc, ortho_down(4, 0.02, x=x), [light], samples=16)[..., 0].mean()
        assert abs(got / (E * factor / math.pi) - 1) < 0.003, (light.get("convention"), got)


def test_scaled_spot_cone_is_measured_in_the_light_frame():
    # 4.x: the cone is measured through the inverse of the light's matrix. Scale (1, 0.5, 1): 45 degrees off
    # the axis along local Y the local cosine is 0.707 / |(0, 1.414, -0.707)| = 0.447, outside a 120-degree
    # cone (cos 60 = 0.5): black; along X it stays inside. 3.4 ignores the scale (both lit).
    acc = plane_accel()
    P, h = 200.0, 2.0
    m = np.diag([1.0, 0.5, 1.0, 1.0])  # local -Z points down
    m[:3, 3] = (0, 0, h)
    spot = {"type": "spot", "energy": P, "radius": 0.0, "matrix": m, "spot_size": math.radians(120),
            "spot_blend": 0.0}
    E = P / (4 * math.pi) * (h / math.sqrt(2 * h * h)) / (2 * h * h) / math.pi
    for conv, lit_y in (("cycles-4", False), ("cycles-3.4", True)):
        light = dict(spot, convention=conv)
        on_x = render(acc, ortho_down(4, 0.02, x=h), [light], samples=16)[..., 0].mean()
        on_y = render(acc, ortho_down(4, 0.02, y=h), [light], samples=16)[..., 0].mean()
        factor = 1.0 if conv == "cycles-4" else math.cos(math.pi / 4)
        assert abs(on_x / (E * factor) - 1) < 0.003, (conv, on_x)
        assert (abs(on_y / (E * factor) - 1) < 0.003) if lit_y else on_y == 0.0, (conv, on_y)


def test_sphere_point_light_irradiance():
    # A sphere of radius r fully above the horizon lights like a point: E = P cos(theta) / (4 pi d^2),
    # where 3.4's disk (and 4.x's Soft Falloff) gives P cos(theta) / (4 pi (d^2 + r^2)).
    acc = plane_accel()
    n, scale, P, h, r = 16, 1.0, 100.0, 2.0, 0.5
    light = {"type": "point", "energy": P, "radius": r, "position": (0, 0, h)}
    X, Y = pixel_centres(n, scale)
    d2 = X ** 2 + Y ** 2 + h ** 2
    cos = h / np.sqrt(d2)
    sphere = render(acc, ortho_down(n, scale), [dict(light, sphere=True, **C4)], samples=256)[..., 0]
    disk = render(acc, ortho_down(n, scale), [dict(light, **C4)], samples=256)[..., 0]
    assert abs(sphere.mean() / (P * cos / (4 * math.pi * d2) / math.pi).mean() - 1) < 0.01
    assert abs(disk.mean() / (P * cos / (4 * math.pi * (d2 + r * r)) / math.pi).mean() - 1) < 0.01
    # Normalize off: radiance P / pi instead of P / (4 pi^2 r^2), i.e. x 4 pi r^2.
    un = render(acc, ortho_down(n, scale), [dict(light, sphere=True, normalize=False, **C4)], samples=256)[..., 0]
    assert abs(un.mean() / sphere.mean() / (4 * math.pi * r * r) - 1) < 0.01


def test_sphere_light_seen_by_camera_and_from_inside():
    # Seen by the camera: radiance P / (4 pi^2 r^2) over the sphere's outline. A plane point inside the
    # sphere sees that radiance all around: E = pi L over its hemisphere (a white plane renders L).
    acc = plane_accel(0.01)
    cam = {"transforms": np.eye(4), "width": 4, "height": 4, "lens_mm": 500.0, "clip_start": 0.01}
    P, r = 10.0, 0.5
    L = P / (4 * math.pi ** 2 * r * r)
    pt = {"type": "point", "energy": P, "radius": r, "position": (0, 0, -5), "visible_camera": True,
          "sphere": True, **C4}
    assert abs(render(acc, cam, [pt], samples=4)[..., 0].mean() - L) < 1e-4
    inside = dict(pt, position=(0, 0, 0.1), visible_camera=False)
    img = render(plane_accel(), ortho_down(4, 0.05), [inside], samples=256, max_bounces=0)
    assert abs(img[..., 0].mean() / L - 1) < 0.02, (img[..., 0].mean(), L)


@pytest.mark.parametrize("bad,msg", [
    ({"convention": "cycles-5"}, "convention"),
    ({"convention": ["cycles-4"]}, "convention"),
    ({"sphere": True}, "cycles-4"),
    ({"normalize": False}, "cycles-4"),
    ({"sphere": "yes", "convention": "cycles-4"}, "sphere"),
])
def test_bad_light_model_input_is_a_value_error(bad, msg):
    acc = plane_accel()
    light = {"type": "point", "energy": 10.0, "radius": 0.1, "position": (0, 0, 1), **bad}
    with pytest.raises(ValueError, match=msg):
        render(acc, ortho_down(2, 1.0), [light], samples=1)


def test_sphere_is_for_point_and_spot_lights_only():
    acc = plane_accel()
    with pytest.raises(ValueError, match="sphere"):
        render(acc, ortho_down(2, 1.0), [{"type": "area", "energy": 1.0, "position": (0, 0, 1), "sphere": True,
                                          **C4}], samples=1)
