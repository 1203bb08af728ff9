"""stbvh: a spatial-temporal BVH (Woop, Áfra, Benthin 2017) for multi-segment motion blur.

    import stbvh
    scene = stbvh.Scene()
    gid = scene.add_triangles(positions, triangles, time_range=(0.0, 1.0))
    accel = scene.build(method="stbvh", width=8)
    hits = accel.intersect(origins, directions, times)

`stbvh.kernels` names the compiled variant in use ("avx2" or "baseline"; see _kernels.py).
"""
import sys as _sys

from . import _kernels

_native, kernels = _kernels.load()
_sys.modules[__name__ + "._native"] = _native

from ._native import Accel, Scene  # noqa: E402,F401
from .rendering import render, write_image  # noqa: E402,F401

__all__ = ["Scene", "Accel", "render", "write_image", "kernels"]
