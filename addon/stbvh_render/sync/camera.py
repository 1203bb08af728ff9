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
