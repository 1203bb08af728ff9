"""Motion blur in the renderer: identical steps change nothing, a moving bar blurs as the shutter
predicts, a rotating spoke shows curved streaks only with many steps, camera motion equals the
opposite object motion."""

import math

import numpy as np
import pytest

import stbvh

EMIT = {"base_color": [[0.0, 0.0, 0.0]], "emission": [[1.0, 1.0, 1.0]]}


def ortho(n_x, n_y, scale, transforms=None):
    if transforms is None:
        transforms = np.eye(4)
        transforms[2, 3] = 5.0
    return {"type": "orthographic", "transforms": transforms, "width": n_x, "height": n_y, "ortho_scale": scale,
            "clip_start": 0.01, "clip_end": 100.0}


def bar_positions(x_offsets, half_width=0.05, half_height=5.0):
    """A vertical emissive bar (two triangles) at each x offset: positions [steps, 4, 3]."""
    steps = []
    for x in x_offsets:
        steps.append([[x - half_width, -half_height, 0], [x + half_width, -half_height, 0],
                      [x + half_width, half_height, 0], [x - half_width, half_height, 0]])
    return np.array(steps, np.float32)


QUAD = np.array([[0, 1, 2], [0, 2, 3]])


def render_bar(x_offsets, samples=64, shutter_curve=None, camera=None, **extra):
    s = stbvh.Scene()
    s.add_triangles(bar_positions(x_offsets), QUAD)
    settings = {"samples": samples, "filter": "box", "max_bounces": 0, "shutter_curve": shutter_curve}
    settings.update(extra)
    return stbvh.render(s.build(), camera or ortho(64, 16, 2.0), EMIT, [], settings)


def coverage_profile(n, scale, start, travel, half_width, density=None):
    """Expected pixel values across the image: fraction of the shutter each x lies under the bar
    (bar centre = start + travel * time), averaged over each pixel (box filter)."""
    xs = (np.arange(n * 64) + 0.5) / (n * 64) * scale - scale / 2
    ts = (np.arange(4096) + 0.5) / 4096
    w = np.ones_like(ts) if density is None else density(ts)
    w = w / w.sum()
    centre = start + travel * ts
    cov = (np.abs(xs[:, None] - centre[None, :]) <= half_width).astype(float) @ w
    return cov.reshape(n, 64).mean(axis=1)


def test_static_scene_same_with_one_and_nine_identical_steps():
    rng = np.random.default_rng(3)
    P = np.array([[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]], np.float32)
    box = rng.uniform(-1, 1, (8, 3)).astype(np.float32) * 0.5 + np.array([0, 0, 0.6], np.float32)
    tris_box = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 6], [6, 7, 0], [1, 3, 5], [0, 2, 4]])
    images = []
    for steps in (1, 9):
        s = stbvh.Scene()
        s.add_triangles(np.repeat(P[None], steps, 0), QUAD)
        s.add_triangles(np.repeat(box[None], steps, 0), tris_box, materials=np.ones(6, np.int64))
        cam = np.eye(4)
        cam[:3, 3] = (0, -4, 3)
        c, si = math.cos(math.radians(55)), math.sin(math.radians(55))
        cam[:3, :3] = [[1, 0, 0], [0, c, -si], [0, si, c]]
        images.append(stbvh.render(
            s.build(), {"transforms": np.repeat(cam[None], steps, 0), "width": 40, "height": 30},
            {"base_color": [[0.8, 0.8, 0.8], [0.8, 0.2, 0.1]]},
            [{"type": "world", "color": [0.3, 0.4, 0.5], "strength": 1.0},
             {"type": "sun", "energy": 3.0, "direction": (0.3, 0.2, -1.0)}], {"samples": 16}))
    a, b = images
    diff = np.abs(a - b)
    assert diff.mean() < 1e-4, diff.mean()
    # Bit-level differences of interpolated vertices may move a path at a triangle edge; allow a few pixels.
    assert (diff.max(axis=2) > 1e-3).mean() < 0.01


def test_moving_bar_blur_width_follows_the_shutter():
    # Bar 0.1 wide moving 1.0 to the right over the shutter, 2.0 units across 64 px.
    img = render_bar([-0.5, 0.5], samples=128)
    profile = img[..., 0].mean(axis=0)
    expect = coverage_profile(64, 2.0, -0.5, 1.0, 0.05)
    assert np.max(np.abs(profile - expect)) < 0.008, np.max(np.abs(profile - expect))  # plateau 0.1
    # Full width at half maximum = travel (32 px); full extent = travel + bar width (35.2 px).
    assert abs((profile > 0.05).sum() - 32) <= 1
    assert abs((profile > 0.001).sum() - 35.2) <= 1.5
    # The static bar is 0.1 wide: ~3.2 px.
    static = render_bar([0.0])[..., 0].mean(axis=0)
    assert 2.5 <= static.sum() <= 3.9 and (static > 0.5).sum() in (2, 3, 4)


def test_shutter_curve_shifts_the_blur():
    # Ramp curve w(t) = t: the bar spends 2/3 of its exposure-weighted time right of centre.
    img = render_bar([-0.5, 0.5], shutter_curve=[0.0, 1.0], samples=64)
    profile = img[..., 0].mean(axis=0)
    xs = (np.arange(64) + 0.5) / 64 * 2.0 - 1.0
    centroid = (profile * xs).sum() / profile.sum()
    assert abs(centroid - (-0.5 + 2.0 / 3.0)) < 0.02, centroid
    expect = coverage_profile(64, 2.0, -0.5, 1.0, 0.05, density=lambda t: t)
    assert np.max(np.abs(profile - expect)) < 0.01


def test_rolling_shutter_slants_a_moving_bar():
    # Duration 0: each row sees one instant, t = 1 - row_from_bottom / H (Cycles): the top row sees
    # the bar at its start, the bottom row near its end. Duration 1: no rolling effect.
    img = render_bar([-0.5, 0.5], samples=16, camera=ortho(64, 16, 2.0), rolling_shutter="TOP",
                     rolling_shutter_duration=0.0)[..., 0]
    xs = (np.arange(64) + 0.5) / 64 * 2.0 - 1.0
    for row in (0, 7, 15):
        centroid = (img[row] * xs).sum() / img[row].sum()
        t = 1.0 - (15 - row) / 16.0
        assert abs(centroid - (-0.5 + t)) < 0.02, (row, centroid)
        assert img[row].sum() < 4.5  # sharp: about 0.1 wide (3.2 px), not blurred over 1.0
    same = render_bar([-0.5, 0.5], samples=16, rolling_shutter=True, rolling_shutter_duration=1.0)
    assert np.array_equal(same, render_bar([-0.5, 0.5], samples=16))


def spoke_positions(steps, radius=0.9, half_width=0.04, angle=math.pi / 2):
    """A spoke from the centre to `radius` rotating by `angle` about +Z over the shutter."""
    out = []
    for k in range(steps):
        a = angle * k / (steps - 1)
        c, s = math.cos(a), math.sin(a)
        local = [(0, -half_width), (radius, -half_width), (radius, half_width), (0, half_width)]
        out.append([[c * x - s * y, s * x + c * y, 0.0] for x, y in local])
    return np.array(out, np.float32)


def test_rotating_spoke_curves_only_with_many_steps():
    imgs = {}
    for steps in (2, 33):
        s = stbvh.Scene()
        s.add_triangles(spoke_positions(steps), QUAD)
        cam = np.eye(4)
        cam[:3, 3] = (0.5, 0.5, 5.0)
        imgs[steps] = stbvh.render(s.build(), ortho(64, 64, 1.2, cam), EMIT, [],
                                   {"samples": 64, "filter": "box", "max_bounces": 0})[..., 0]
    n = 64
    c = (np.arange(n) + 0.5) / n * 1.2 - 0.6
    X = 0.5 + c[None, :]
    Y = 0.5 - c[:, None]
    r = np.hypot(X, Y)
    ang = np.degrees(np.arctan2(Y, X))
    # Near the arc's middle (r ~ 0.85, 35..55 degrees): the true (33-step) rotation passes, the
    # 2-step linear interpolation cuts the chord (tip at r = 0.9 cos 45 = 0.64 at mid-shutter).
    arc = (r > 0.8) & (r < 0.88) & (ang > 35) & (ang < 55)
    assert imgs[33][arc].mean() > 0.02, imgs[33][arc].mean()
    assert imgs[2][arc].mean() < 0.002, imgs[2][arc].mean()
    # Expected exposure there with 33 steps: angular width (2 * 0.04 / r) over the 90 degree sweep.
    expect = (2 * 0.04 / r[arc]) / (math.pi / 2)
    assert abs(imgs[33][arc].mean() / expect.mean() - 1) < 0.15
    # Inside the chord both show the streak; the end positions (0 and 90 degrees) agree.
    inner = (r > 0.15) & (r < 0.3) & (ang > 30) & (ang < 60)
    assert imgs[2][inner].mean() > 0.05 and imgs[33][inner].mean() > 0.05
    # Total exposure: the 2-step spoke shrinks mid-shutter, so it covers less.
    assert imgs[2].sum() < imgs[33].sum()


def test_camera_motion_equals_opposite_object_motion():
    cam0 = np.eye(4)
    cam0[2, 3] = 5.0
    cam1 = cam0.copy()
    cam1[0, 3] = 0.5
    moving_camera = render_bar([0.0], camera=ortho(64, 16, 2.0, np.stack([cam0, cam1])))
    moving_bar = render_bar([0.0, -0.5])
    assert np.abs(moving_camera - moving_bar).mean() < 1e-3
    assert np.abs(moving_camera[..., 0].mean(axis=0) - moving_bar[..., 0].mean(axis=0)).max() < 0.02


def test_camera_rotation_interpolates_on_the_arc():
    # A camera yawing 90 degrees over 2 steps is interpolated by slerp: at mid-shutter it looks
    # 45 degrees round, where an emissive square sits (a shutter curve keeps rays near t = 0.5).
    s = stbvh.Scene()
    P = bar_positions([0.0], half_width=1.0, half_height=1.0)[0]
    R = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], np.float32)  # maps the XY quad into the YZ plane
    P = P @ R.T + np.array([-5 / math.sqrt(2), 0, -5 / math.sqrt(2)], np.float32)
    s.add_triangles(P[None], QUAD)
    cam0 = np.eye(4)
    cam1 = np.eye(4)
    cam1[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # yaw 90 degrees: now looking down -X
    # Shutter curve concentrated at mid-shutter: all rays at t ~ 0.5.
    curve = np.zeros(257)
    curve[127:130] = 1.0
    img = stbvh.render(s.build(), {"transforms": np.stack([cam0, cam1]), "width": 16, "height": 16,
                                   "lens_mm": 50.0}, EMIT, [], {"samples": 16, "shutter_curve": curve,
                                                                 "max_bounces": 0, "filter": "box"})
    assert img[6:10, 6:10, 0].mean() > 0.9


def test_depth_of_field_blur_disk_follows_the_thin_lens():
    # Orthographic camera with aperture radius R = 1 / (2 fstop) (Cycles), focused at f: a tiny
    # emitter at depth d is spread over a disk of radius R |1 - d / f|; E[r^2] of a uniform disk = rho^2 / 2.
    fstop, f, d = 2.0, 4.0, 6.0
    s = stbvh.Scene()
    q = 0.01
    P = np.array([[-q, -q, 0], [q, -q, 0], [q, q, 0], [-q, q, 0]], np.float32)
    s.add_triangles(P[None], QUAD)
    acc = s.build()
    cam = np.eye(4)
    cam[2, 3] = d
    camera = dict(ortho(64, 64, 1.0, cam), use_dof=True, focus_distance=f, aperture_fstop=fstop)
    img = stbvh.render(acc, camera, EMIT, [], {"samples": 256, "filter": "box", "max_bounces": 0})[..., 0]
    c = (np.arange(64) + 0.5) / 64 - 0.5
    r2 = c[None, :] ** 2 + c[:, None] ** 2
    rho = math.sqrt(2 * (img * r2).sum() / img.sum())
    expect = (1 / (2 * fstop)) * abs(1 - d / f)
    assert abs(rho / expect - 1) < 0.05, (rho, expect)
    # Total light is conserved (the emitter's area over the pixel area, radiance 1).
    assert abs(img.sum() * (1 / 64) ** 2 / (2 * q) ** 2 - 1) < 0.03
    # In focus (d == f) it stays sharp; hexagonal blades keep the same blur size roughly.
    cam[2, 3] = f
    sharp = stbvh.render(acc, dict(camera, transforms=cam), EMIT, [], {"samples": 64, "filter": "box",
                                                                       "max_bounces": 0})[..., 0]
    assert (sharp > 0.01).sum() <= 9
    with pytest.raises(ValueError, match=r"aperture_blades"):
        stbvh.render(acc, dict(camera, aperture_blades=2), EMIT, [], {"samples": 1})
