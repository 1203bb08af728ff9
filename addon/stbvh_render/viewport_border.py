"""The Rendered viewport's render border: the part of the region that is rendered, as Cycles'
``blender_camera_border`` (intern/cycles/blender/camera.cpp) picks it.

In camera view the scene's render border (Output > Format > Render Region, ``render.use_border``) is a
rectangle of the camera frame, found here by projecting the camera's ``view_frame`` into the region; in other
views the viewport's own render region (View > Clipping Region / Render Region, ``space.use_render_border``)
is a rectangle of the region. :func:`sub_window` narrows the region's window matrix to that rectangle, so
``sync.camera.view_camera`` makes the camera of the rectangle alone (its pixels are the region's pixels).
"""

import numpy as np


def _camera_frame(context, scene):
    """(x0, y0, x1, y1) of the camera frame in region pixels (bottom-left origin), or None."""
    cam = scene.camera
    region, rv3d = context.region, context.region_data
    if cam is None or cam.type != "CAMERA":
        return None
    M = np.array(cam.matrix_world, dtype=np.float64)
    P = np.array(rv3d.perspective_matrix, dtype=np.float64)
    xs, ys = [], []
    for v in cam.data.view_frame(scene=scene):
        p = P @ (M @ np.array([v[0], v[1], v[2], 1.0]))
        if p[3] <= 0.0:
            return None
        xs.append((p[0] / p[3] + 1.0) * 0.5 * region.width)
        ys.append((p[1] / p[3] + 1.0) * 0.5 * region.height)
    return min(xs), min(ys), max(xs), max(ys)


def border_rect(context, scene):
    """(x, y, w, h) in region pixels (bottom-left origin, inside the region) of the render border in this
    view, or None when the whole region is rendered (no border, or one that covers nothing)."""
    region, rv3d, space = context.region, context.region_data, context.space_data
    W, H = region.width, region.height
    if rv3d.view_perspective == "CAMERA":
        r = scene.render
        if not r.use_border:
            return None
        frame = _camera_frame(context, scene)
        if frame is None:
            return None
        fx0, fy0, fx1, fy1 = frame
        x0 = fx0 + r.border_min_x * (fx1 - fx0)
        x1 = fx0 + r.border_max_x * (fx1 - fx0)
        y0 = fy0 + r.border_min_y * (fy1 - fy0)
        y1 = fy0 + r.border_max_y * (fy1 - fy0)
    else:
        if not getattr(space, "use_render_border", False):
            return None
        x0, x1 = space.render_border_min_x * W, space.render_border_max_x * W
        y0, y1 = space.render_border_min_y * H, space.render_border_max_y * H
    x0, x1 = int(round(max(0.0, min(x0, W)))), int(round(max(0.0, min(x1, W))))
    y0, y1 = int(round(max(0.0, min(y0, H)))), int(round(max(0.0, min(y1, H))))
    if x1 - x0 < 1 or y1 - y0 < 1:
        return None
    if (x0, y0, x1, y1) == (0, 0, W, H):
        return None
    return x0, y0, x1 - x0, y1 - y0


def border_key(context, scene):
    """What of the border settings restarts the render when it changes (``view_draw`` compares it)."""
    r, space = scene.render, context.space_data
    return (r.use_border, r.border_min_x, r.border_min_y, r.border_max_x, r.border_max_y,
            getattr(space, "use_render_border", False), getattr(space, "render_border_min_x", 0.0),
            getattr(space, "render_border_min_y", 0.0), getattr(space, "render_border_max_x", 1.0),
            getattr(space, "render_border_max_y", 1.0))


def sub_window(window_matrix, width, height, rect):
    """The window (projection) matrix of the pixel rectangle ``rect`` = (x, y, w, h) of a ``width`` x
    ``height`` region whose window matrix is ``window_matrix``: the rectangle's NDC range mapped to [-1, 1]."""
    P = np.asarray(window_matrix, dtype=np.float64).reshape(4, 4)
    x, y, w, h = rect
    a, b = 2.0 * x / width - 1.0, 2.0 * (x + w) / width - 1.0
    c, d = 2.0 * y / height - 1.0, 2.0 * (y + h) / height - 1.0
    S = np.array([[2.0 / (b - a), 0.0, 0.0, -(b + a) / (b - a)],
                  [0.0, 2.0 / (d - c), 0.0, -(d + c) / (d - c)],
                  [0.0, 0.0, 1.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0]])
    return S @ P
