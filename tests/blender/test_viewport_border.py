"""The viewport's render border (viewport_border.sub_window): the camera of a pixel rectangle of the region
sees exactly that part of the region's image plane, in perspective and orthographic views."""

import numpy as np
import pytest

import addon_testlib as lib  # noqa: F401 - puts the add-on on sys.path


def _persp(w, h, fov=0.9, shift=(0.1, -0.05)):
    f = 1.0 / np.tan(fov / 2)
    return np.array([[f, 0, shift[0], 0], [0, f * w / h, shift[1], 0], [0, 0, -1.002, -0.2002], [0, 0, -1, 0]])


def _ortho(w, h, scale=6.0):
    return np.array([[2 / scale, 0, 0, 0.1], [0, 2 / scale * w / h, 0, -0.2], [0, 0, -0.01, -1], [0, 0, 0, 1]])


@pytest.mark.parametrize("make", [_persp, _ortho])
def test_sub_window_is_the_slice_of_the_image_plane(make):
    from stbvh_render import viewport_border
    from stbvh_render.sync import camera as camera_sync
    W, H = 1000, 600
    P, V = make(W, H), np.eye(4)
    rect = (230, 95, 410, 260)
    full = camera_sync.view_camera(P, V, W, H, 0.1, 100.0)
    sub = camera_sync.view_camera(viewport_border.sub_window(P, W, H, rect), V, rect[2], rect[3], 0.1, 100.0)
    l, r, b, t = full["window"]
    x, y, w, h = rect
    expect = (l + (r - l) * x / W, l + (r - l) * (x + w) / W, b + (t - b) * y / H, b + (t - b) * (y + h) / H)
    assert np.allclose(sub["window"], expect, atol=1e-9), (sub["window"], expect)
    assert np.allclose(sub["matrix"], full["matrix"])
