"""stbvh: a spatial-temporal BVH (Woop, Áfra, Benthin 2017) for multi-segment motion blur.

    import stbvh
    scene = stbvh.Scene()
    gid = scene.add_triangles(positions, triangles, time_range=(0.0, 1.0))
    accel = scene.build(method="stbvh", width=8)
    hits = accel.intersect(origins, directions, times)
"""

from ._native import (VISIBLE_ALL, VISIBLE_CAMERA, VISIBLE_INDIRECT, VISIBLE_SHADOW,  # noqa: F401
                      Accel, Cancelled, Scene)
from .rendering import render, write_image  # noqa: F401

__all__ = ["Scene", "Accel", "Cancelled", "render", "write_image", "VISIBLE_ALL", "VISIBLE_CAMERA",
           "VISIBLE_SHADOW", "VISIBLE_INDIRECT"]
