"""stbvh: a spatial-temporal BVH (Woop, Áfra, Benthin 2017) for multi-segment motion blur.

    import stbvh
    scene = stbvh.Scene()
    gid = scene.add_triangles(positions, triangles, time_range=(0.0, 1.0))
    accel = scene.build(method="stbvh", width=8)
    hits = accel.intersect(origins, directions, times)

Instancing (a two-level STBVH)
------------------------------
A prototype is any scene built on its own (static, deforming or curves, any step counts); an instance
places it with a transform motion track::

    proto = stbvh.Scene()
    proto.add_triangles(positions, triangles, materials=mat_ids, normals=corner_normals)
    proto_accel = proto.build()                      # built once, shared by every instance
    scene = stbvh.Scene()
    iid = scene.add_instance(proto_accel, transforms, time_range=(0.0, 1.0))
    #   transforms: float [M, 4, 4] instance-to-world samples (M >= 1), equidistant over time_range
    accel = scene.build()                            # the same MBSAH builder, nodes and traversal on top

Interpolation follows Cycles (util/transform.h): each sample is decomposed into translation, rotation
quaternion and a 3x3 scale/shear (polar decomposition), consecutive quaternions are put on one
hemisphere, and a time between samples lerps translation and scale and slerps rotation, so rigid
parts follow arcs. An instance is one top-level primitive with M - 1 motion segments; its linear
bounds over any time range are conservative at every time (the rotating box sampled every 0.05 rad
plus an arc-versus-chord margin; motion/instance_bounds.h). A ray reaching an instance is moved into
its space at the ray's time (the direction is not normalized, so t is the same in both spaces), the
prototype is traversed at the ray's time, and the hit comes back with ``inst_id`` = the instance's
geometry id, ``geom_id``/``prim_id`` inside the prototype (for its materials) and a world-space
``Ng`` (det(M) M^-T Ng, as the baked triangle would have). Plain geometry and instances share one
top-level tree; hits on plain geometry have ``inst_id`` = -1. One level only: a prototype holding
instances is rejected. Outside its time range an instance does not exist.

``render`` shades instance hits with the prototype's materials and corner normals (``normals=`` of
``add_triangles``) moved to world space. Instanced emissive triangles are not sampled as lights (they
still emit when hit). ``accel.stats`` adds ``prototypes``, ``instances``, ``transform_samples``,
``instance_bytes`` (in ``geometry_bytes``), ``prototype_bytes`` (each distinct prototype once: its tree
and geometry) and ``total_bytes`` (top-level tree + geometry + prototypes).

`stbvh.kernels` names the compiled variant in use ("avx2" or "baseline"; see _kernels.py).
"""
import sys as _sys

from . import _kernels

_native, kernels = _kernels.load()
_sys.modules[__name__ + "._native"] = _native

from ._native import (VISIBLE_ALL, VISIBLE_CAMERA, VISIBLE_INDIRECT, VISIBLE_SHADOW,  # noqa: E402,F401
                      Accel, Cancelled, Scene, build_batch_async)
from .rendering import render, write_image  # noqa: E402,F401
from . import denoise  # noqa: E402,F401  (OIDN itself loads on first use)

__all__ = ["Scene", "Accel", "Cancelled", "build_batch_async", "render", "write_image", "denoise", "kernels", "VISIBLE_ALL", "VISIBLE_CAMERA",
           "VISIBLE_SHADOW", "VISIBLE_INDIRECT"]
