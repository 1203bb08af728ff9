"""Transform-only edits of the Rendered viewport: a moved object re-places its instance, and only the top
level of the two-level STBVH is built again.

The viewport exports every rigid mesh as an instance of its own prototype (``export_frame(instance_all=True)``,
as Cycles' viewport keeps one BVH per object), and keeps the prototypes' built BVHs
(``native.build_accel(prototype_accels=...)``). When ``depsgraph.updates`` lists nothing but object
transforms, :func:`replace_transforms` reads the world matrices of the depsgraph's instances again and writes
them into the exported instances; a geometry baked in world space (a zero-scale object, a deforming one) is
moved alone, its positions and normals carried by the change of its matrix (a re-export of that object from
its own arrays, never of the scene). Nothing here reads mesh data or imports ``stbvh``.
"""

import numpy as np

from .motion import sampler as motion_sampler

#: ID types whose updates never change the image (as viewport._IGNORED).
IGNORED = {"Screen", "WindowManager", "WorkSpace", "Window", "Brush", "Palette", "Text"}


def transform_only(depsgraph):
    """Whether ``depsgraph.updates`` changes nothing but object transforms (moves, rotations, scales; a
    parent's move lists its children too). Geometry, shading or any other ID's update is not."""
    any_transform = False
    for u in depsgraph.updates:
        kind = type(u.id).__name__
        if kind in IGNORED:
            continue
        if kind != "Object" or u.is_updated_geometry or u.is_updated_shading:
            return False
        any_transform = any_transform or u.is_updated_transform
    return any_transform


def geometry_index(ex):
    """{track key: [geometry ids]} of an exported scene (hair systems under their emitter's key too)."""
    out = {}
    for gid, g in enumerate(ex.geometries):
        key = g.get("key")
        if key is None:
            continue
        out.setdefault(tuple(key[:3]), []).append(gid)
    return out


def _rebake(g, delta):
    """Move a baked geometry by ``delta`` (new world matrix @ inverse old): positions, corner normals."""
    pos = np.asarray(g["positions"], np.float64)
    g["positions"] = (pos @ delta[:3, :3].T + delta[:3, 3]).astype(np.float32)
    if g.get("normals") is not None:
        n = np.asarray(g["normals"], np.float64) @ np.linalg.inv(delta[:3, :3])  # inverse transpose
        length = np.linalg.norm(n, axis=-1, keepdims=True)
        g["normals"] = np.where(length > 0, n / np.maximum(length, 1e-30), 0.0).astype(np.float32)


def replace_transforms(ex, depsgraph, index=None):
    """Write the depsgraph's current world matrices into the exported scene ``ex``.

    Returns (instances moved, baked geometries moved), or None when this cannot be done in place (an
    instance with several transform samples, a baked geometry whose tangents or non-invertible matrix
    would need the mesh read again): the caller syncs in full then. Objects the export skipped (no
    geometry, invisible) are ignored: they have nothing to move.
    """
    index = geometry_index(ex) if index is None else index
    moved_instances = moved_baked = 0
    for inst in depsgraph.object_instances:
        ob = inst.object
        if ob.type not in motion_sampler.GEOMETRY_TYPES and not len(getattr(ob, "particle_systems", ())):
            continue
        gids = index.get(motion_sampler.instance_key(inst))
        if not gids:
            continue
        m = np.array(inst.matrix_world, dtype=np.float64).reshape(4, 4)
        for gid in gids:
            g = ex.geometries[gid]
            if "instance" in g:
                mats = g["instance"]["matrices"]
                if len(mats) != 1:
                    return None
                new = m.astype(np.float32)
                if np.array_equal(mats[0], new):
                    continue
                g["instance"]["matrices"] = new[None]
                moved_instances += 1
                continue
            old = g.get("centre_matrix")
            if old is None:
                return None
            if np.array_equal(old, m):
                continue
            if g.get("attributes") is not None or g.get("steps", 1) != 1 or g.get("type") != "triangles":
                return None  # world-space tangents, vertex steps, curve radii: the mesh is read again
            try:
                delta = m @ np.linalg.inv(old)
            except np.linalg.LinAlgError:
                return None
            if not np.isfinite(delta).all() or abs(np.linalg.det(delta[:3, :3])) < 1e-12:
                return None
            _rebake(g, delta)
            g["centre_matrix"] = m
            moved_baked += 1
    return moved_instances, moved_baked
