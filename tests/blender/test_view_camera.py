"""The viewport's camera (sync.camera.view_camera) against the final render's (sync.camera.camera_params).

Blender's own projection of a camera (``Object.calc_matrix_camera``, the matrix a 3D view in camera view
uses without zoom) and the camera's inverse world matrix must give the same frustum window as
``camera_params`` reads from the camera settings: perspective and orthographic, horizontal and vertical
sensor fit, with lens shift. Also the bad-input errors.
"""

import numpy as np
import pytest

import bpy

import addon_testlib as lib


def _camera(sc, kind, fit, shift):
    cam = sc.camera
    cam.data.type = kind
    cam.data.sensor_fit = fit
    cam.data.lens = 35.0
    cam.data.ortho_scale = 7.0
    cam.data.shift_x, cam.data.shift_y = shift
    cam.location = (1.0, -7.0, 2.0)
    cam.rotation_euler = (1.3, 0.1, 0.2)
    return cam


@pytest.mark.parametrize("kind,fit,shift,res", [
    ("PERSP", "AUTO", (0.0, 0.0), (64, 40)),
    ("PERSP", "HORIZONTAL", (0.2, -0.1), (64, 40)),
    ("PERSP", "VERTICAL", (0.0, 0.15), (40, 64)),
    ("ORTHO", "AUTO", (0.1, 0.05), (64, 40)),
])
def test_view_camera_matches_the_render_camera(kind, fit, shift, res):
    from stbvh_render.sync import camera as camera_sync
    sc = lib.fresh_scene(res)
    lib.add_camera(sc, location=(0, -6, 1), look_at=(0, 0, 0))
    cam = _camera(sc, kind, fit, shift)
    dg = bpy.context.evaluated_depsgraph_get()
    ev = cam.evaluated_get(dg)
    want = camera_sync.camera_params(sc, ev)
    P = np.array(ev.calc_matrix_camera(dg, x=res[0], y=res[1]))
    V = np.linalg.inv(np.array(ev.matrix_world))
    got = camera_sync.view_camera(P, V, res[0], res[1], cam.data.clip_start, cam.data.clip_end)
    assert got["type"] == kind
    np.testing.assert_allclose(got["window"], want["window"], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(got["matrix"], np.array(ev.matrix_world), atol=1e-5)
    if kind == "PERSP":
        np.testing.assert_allclose(2 * np.tan(got["fov_x"] / 2), want["window"][1] - want["window"][0], rtol=1e-4)


def test_view_camera_refuses_bad_input():
    from stbvh_render.sync import camera as camera_sync
    eye = np.eye(4)
    with pytest.raises(ValueError, match="positive"):
        camera_sync.view_camera(eye, eye, 0, 10, 0.1, 100.0)
    with pytest.raises(ValueError, match="degenerate"):
        camera_sync.view_camera(np.zeros((4, 4)), eye, 10, 10, 0.1, 100.0)
    with pytest.raises(ValueError, match="invertible"):
        camera_sync.view_camera(eye, np.zeros((4, 4)), 10, 10, 0.1, 100.0)
