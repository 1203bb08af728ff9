"""Per-geometry ray visibility (Scene.add_triangles(visibility=...)): camera, shadow, indirect rays."""

import numpy as np
import pytest

import stbvh


def quad(z, size, name_shift=0.0):
    s = size / 2
    pos = np.array([[[-s + name_shift, -s, z], [s + name_shift, -s, z], [s + name_shift, s, z],
                     [-s + name_shift, s, z]]], np.float32)
    return pos, np.array([[0, 1, 2], [0, 2, 3]], np.int32)


def render(blocker_visibility):
    """A white floor at z=0 under a sun from +z, a red blocker quad at z=1 between floor and camera."""
    scene = stbvh.Scene()
    scene.add_triangles(*quad(0.0, 20.0), materials=np.zeros(2, np.int32))
    scene.add_triangles(*quad(1.0, 2.0), materials=np.ones(2, np.int32), visibility=blocker_visibility)
    accel = scene.build()
    cam = np.eye(4, dtype=np.float32)
    cam[2, 3] = 10.0  # at z = 10 looking down -z
    camera = {"transforms": cam, "width": 16, "height": 16, "lens_mm": 50.0}
    materials = {"base_color": np.array([[0.8, 0.8, 0.8], [0.8, 0.0, 0.0]], np.float32)}
    lights = [{"type": "sun", "energy": 3.0, "direction": [0.0, 0.0, -1.0], "angle": 0.0}]
    img = stbvh.render(accel, camera, materials, lights, {"samples": 4, "max_bounces": 0})
    return img[8, 8, :3]  # the pixel straight below the camera: the blocker's middle


def test_all_rays_see_the_blocker():
    r, g, b = render(stbvh.VISIBLE_ALL)
    assert r > 0.1 and g < 1e-3  # red blocker


def test_camera_invisible_blocker_still_shadows():
    r, g, b = render(stbvh.VISIBLE_SHADOW | stbvh.VISIBLE_INDIRECT)
    assert r < 1e-3 and g < 1e-3  # the floor, in the blocker's shadow


def test_shadow_invisible_camera_invisible_blocker_is_gone():
    r, g, b = render(stbvh.VISIBLE_INDIRECT)
    assert r > 0.1 and abs(r - g) < 1e-3  # the lit white floor


def test_intersect_sees_every_geometry_and_bad_visibility_is_rejected():
    scene = stbvh.Scene()
    scene.add_triangles(*quad(1.0, 2.0), visibility=0)
    hits = scene.build().intersect(np.array([[0, 0, 5]], np.float32), np.array([[0, 0, -1]], np.float32),
                                   np.zeros(1, np.float32))
    assert hits["prim_id"][0] == -1  # visible to no ray kind: not even queries hit it
    with pytest.raises(ValueError, match="visibility"):
        stbvh.Scene().add_triangles(*quad(1.0, 2.0), visibility=8)
