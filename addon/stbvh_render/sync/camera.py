"""The scene camera -> camera dicts in Blender's conventions: resolution and border, lens, sensor fit,
shift, clipping, depth of field, and the pixel footprint Auto's pixel tolerances use.

Cycles' counterpart: intern/cycles/blender/camera.cpp. The camera's motion (its matrices at the sample
times) is a track of ``motion.tracks``.
"""

import math

import numpy as np

from .. import compat


def resolution(scene):
    """Full-frame render size in pixels after the resolution percentage."""
    r = scene.render
    pct = r.resolution_percentage / 100.0
    return max(1, int(r.resolution_x * pct)), max(1, int(r.resolution_y * pct))


def render_region(scene):
    """(x, y, w, h) of the render region, bottom-left origin, in full-frame pixels."""
    w, h = resolution(scene)
    r = scene.render
    if not r.use_border:
        return 0, 0, w, h
    x0 = int(round(r.border_min_x * w))
    x1 = int(round(r.border_max_x * w))
    y0 = int(round(r.border_min_y * h))
    y1 = int(round(r.border_max_y * h))
    x0, x1 = max(0, min(x0, w)), max(0, min(x1, w))
    y0, y1 = max(0, min(y0, h)), max(0, min(y1, h))
    if x1 <= x0 or y1 <= y0:
        return 0, 0, w, h
    return x0, y0, x1 - x0, y1 - y0


def camera_params(scene, cam_ob):
    """Camera intrinsics in Blender's conventions (BKE_camera_params_compute_viewplane).

    ``window`` is the image plane at distance 1 in camera space (x right, y up,
    looking down -Z) for PERSP, or in world units for ORTHO: (xmin, xmax,
    ymin, ymax) with sensor fit, pixel aspect and shift applied.
    """
    r = scene.render
    w, h = resolution(scene)
    cam = cam_ob.data
    aspx, aspy = float(r.pixel_aspect_x), float(r.pixel_aspect_y)
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if aspx * w >= aspy * h else "VERTICAL"
        sensor = cam.sensor_width
    else:
        sensor = cam.sensor_width if fit == "HORIZONTAL" else cam.sensor_height
    ycor = aspy / aspx
    viewfac = w if fit == "HORIZONTAL" else ycor * h
    ortho = cam.type == "ORTHO"
    if ortho:
        pixsize = cam.ortho_scale / viewfac
    else:
        pixsize = (sensor / cam.lens) / viewfac
    dx = cam.shift_x * viewfac
    dy = cam.shift_y * viewfac
    xmin, xmax = (-0.5 * w + dx) * pixsize, (0.5 * w + dx) * pixsize
    ymin, ymax = (-0.5 * ycor * h + dy) * pixsize, (0.5 * ycor * h + dy) * pixsize
    return {
        "type": cam.type,
        "width": w, "height": h,
        "window": (xmin, xmax, ymin, ymax),
        "lens": float(cam.lens), "sensor_fit": fit, "sensor": float(sensor),
        "blender_sensor_fit": cam.sensor_fit,
        "sensor_width": float(cam.sensor_width), "sensor_height": float(cam.sensor_height),
        "pixel_aspect": (aspx, aspy),
        "ortho_scale": float(cam.ortho_scale),
        "shift": (float(cam.shift_x), float(cam.shift_y)),
        "clip": (float(cam.clip_start), float(cam.clip_end)),
        "fov_y": 2.0 * math.atan(0.5 * (ymax - ymin)) if not ortho else 0.0,
        "fov_x": 2.0 * math.atan(0.5 * (xmax - xmin)) if not ortho else 0.0,
    }


def camera_dof(cam_ob, cam_matrix):
    """Depth of field of an evaluated camera object in the renderer's camera keys.

    A focus object (or bone) gives the distance along the view axis, as Cycles'
    ``blender_camera_focal_distance``: |dot(view axis, camera - focus point)|.
    """
    dof = cam_ob.data.dof
    out = {"use_dof": bool(dof.use_dof), "focus_distance": float(dof.focus_distance),
           "aperture_fstop": float(dof.aperture_fstop), "aperture_blades": int(dof.aperture_blades),
           "aperture_rotation": float(dof.aperture_rotation), "aperture_ratio": float(dof.aperture_ratio)}
    target = dof.focus_object
    if target is not None:
        m = np.array(target.matrix_world, dtype=np.float64).reshape(4, 4)
        point = m[:3, 3]
        bone = compat.focus_subtarget(dof)
        if bone and target.type == "ARMATURE" and target.pose is not None and bone in target.pose.bones:
            point = (m @ np.array(target.pose.bones[bone].matrix, dtype=np.float64).reshape(4, 4))[:3, 3]
        view = cam_matrix[:3, 2] / max(np.linalg.norm(cam_matrix[:3, 2]), 1e-30)
        out["focus_distance"] = float(abs(np.dot(view, cam_matrix[:3, 3] - point)))
    # Blender allows a focus distance of 0 (the camera of its world and light preview scenes has it); the
    # renderer needs > 0: a micrometre renders the same (with DOF on everything is out of focus, as Cycles)
    out["focus_distance"] = max(out["focus_distance"], 1e-6)
    return out


def pixel_size_fn(cam, cam_matrix):
    """World size of one pixel at a world point (for Auto tolerances in pixels)."""
    xmin, xmax, _, _ = cam["window"]
    per_unit = (xmax - xmin) / cam["width"]
    inv = np.linalg.inv(cam_matrix)

    def size(point):
        if cam["type"] == "ORTHO":
            return per_unit
        p = inv[:3, :3] @ np.asarray(point, float) + inv[:3, 3]
        return per_unit * max(1e-6, -p[2])
    return size


def view_camera(window_matrix, view_matrix, width, height, clip_start, clip_end, ortho_back=0.0):
    """The camera of a 3D viewport region: camera params (as :func:`camera_params`, sensor fit HORIZONTAL,
    square pixels) plus ``"matrix"`` (camera to world, float64 [4, 4]).

    ``window_matrix`` and ``view_matrix`` are the region's ``RegionView3D.window_matrix`` and ``view_matrix``
    (row-major 4x4), which cover perspective, orthographic and camera view (zoom and offset included), as
    Cycles' ``blender_camera_from_view`` derives them. The frustum centre at unit distance is
    (M[0][2] / M[0][0], M[1][2] / M[1][1]) for a perspective matrix and (-M[0][3] / M[0][0], -M[1][3] / M[1][1])
    in world units for an orthographic one. A free orthographic view also sees what lies behind the view
    point (Blender draws -clip_end/2 .. clip_end/2): the caller moves its camera back by ``ortho_back``
    (clip_end / 2) and passes the clip range from there (0, clip_end).
    Raises ValueError for a degenerate matrix or size.
    """
    P = np.asarray(window_matrix, dtype=np.float64).reshape(4, 4)
    V = np.asarray(view_matrix, dtype=np.float64).reshape(4, 4)
    width, height = int(width), int(height)
    if width < 1 or height < 1:
        raise ValueError("view size must be positive, got %d x %d" % (width, height))
    if not (np.isfinite(P).all() and np.isfinite(V).all()) or P[0, 0] == 0.0 or P[1, 1] == 0.0:
        raise ValueError("degenerate viewport matrices")
    try:
        matrix = np.linalg.inv(V)
    except np.linalg.LinAlgError as e:
        raise ValueError("the view matrix is not invertible") from e
    ortho = abs(P[3, 3] - 1.0) < 1e-6 and abs(P[3, 2]) < 1e-9
    if ortho:
        ortho_scale = 2.0 / P[0, 0]
        cx, cy = -P[0, 3] / P[0, 0], -P[1, 3] / P[1, 1]
        shift = (cx / ortho_scale, cy / ortho_scale)
        axis = matrix[:3, 2] / max(np.linalg.norm(matrix[:3, 2]), 1e-30)
        matrix[:3, 3] += axis * float(ortho_back)  # camera +Z points away from the view direction
        lens, half = 50.0, 0.5 * ortho_scale
    else:
        half = 1.0 / P[0, 0]  # tan of the half field of view across
        cx, cy = P[0, 2] / P[0, 0], P[1, 2] / P[1, 1]
        shift = (cx / (2.0 * half), cy / (2.0 * half))
        lens, ortho_scale = 18.0 / half, 2.0 * half
    ycor = height / width
    dx, dy = shift[0] * 2.0 * half, shift[1] * 2.0 * half
    window = (-half + dx, half + dx, -half * ycor + dy, half * ycor + dy)
    return {
        "type": "ORTHO" if ortho else "PERSP",
        "width": width, "height": height, "window": window,
        "lens": float(lens), "sensor_fit": "HORIZONTAL", "sensor": 36.0, "blender_sensor_fit": "HORIZONTAL",
        "sensor_width": 36.0, "sensor_height": 36.0 * ycor, "pixel_aspect": (1.0, 1.0),
        "ortho_scale": float(ortho_scale), "shift": (float(shift[0]), float(shift[1])),
        "clip": (float(clip_start), float(clip_end)), "fov_x": 0.0 if ortho else 2.0 * math.atan(half),
        "fov_y": 0.0 if ortho else 2.0 * math.atan(half * ycor),
        "matrix": matrix,
    }
