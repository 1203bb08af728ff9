"""Objects and instances: which sampled tracks become instances of a shared prototype and which are
baked in world space, the prototypes themselves, and the exported geometry of one track.

Cycles' counterpart: intern/cycles/blender/object.cpp and its instancing (geometry shared by key).
:func:`sync_track` handles one track (one object instance) given the prototypes found so far, so that a
change to one object does not need the whole scene; :func:`sync_tracks` runs it over a frame.
"""

import hashlib

import numpy as np

from .. import compat
from ..motion import times as motion_times
from . import mesh as mesh_sync


def terminator_offset(depsgraph, report):
    """The renderer's one shadow terminator geometry offset (Cycles' per-object setting, which lifts the shadow
    rays of smooth and custom-normal triangles near the terminator): that of the visible meshes; where they
    differ, the largest, with a warning."""
    values = {}
    for ob in depsgraph.objects:
        if ob.type == "MESH":
            values.setdefault(round(compat.shadow_terminator_geometry_offset(ob), 6), ob.name)
    if not values:
        return 0.1
    if len(values) > 1:
        report("WARNING", "objects have different Shadow Terminator Geometry Offsets (%s); STBVH uses one for "
                          "all, the largest" % ", ".join("%s %g" % (n, v) for v, n in sorted(values.items())))
    return min(max(max(values), 0.0), 1.0)


def textured_corners(tr, mats, attr_keys, report, tangent_matrix=None):
    """(corner UVs [T, 3, 2] or None, corner attributes [T, 3, C] or None) of a triangle track whose materials
    read ``attr_keys``. Tangents go to world space with ``tangent_matrix`` (baked meshes); None keeps them in
    object space (prototypes: the renderer turns them with the instance's transform at the ray time)."""
    mesh = tr.mesh
    if mesh.kind != "triangles" or not attr_keys:
        return None, None
    uvs = mesh.corner_uvs.get(mesh.render_uv)
    if uvs is None and ("uv", "") in attr_keys:
        report("WARNING", "%s: its materials read a UV map but the mesh has none; (0, 0) is read" % tr.name)
    attributes = None
    if any(k != ("uv", "") for k in attr_keys):
        attributes = mesh_sync.corner_attributes(
            mesh, mats.layout, attr_keys, np.eye(4) if tangent_matrix is None else tangent_matrix,
            lambda what, name=tr.name: report("WARNING", "%s: %s" % (name, what)))
    return uvs, attributes


def is_rigid_instance(tr):
    """Whether a track becomes an instance of its mesh's prototype with transform motion: a triangle mesh or
    curves (particle hair riding on a moving emitter) whose object-space geometry is the same at every
    sampled time (no vertex steps) and whose matrices are all invertible. Deforming meshes (see
    :func:`is_deforming_instance`), deforming curves and degenerate (zero-scale) transforms stay baked in world
    space."""
    if tr.mesh.kind not in ("triangles", "curves") or any(v is not None for v in tr.verts):
        return False
    return tr.invertible


def is_deforming_instance(tr):
    """Whether a deforming track (split by the sampler into object-space vertex steps and transform samples,
    ``tr.split``) becomes an instance of a deforming prototype; False bakes it in world space (comparisons)."""
    return tr.split is not None


def prototype_key(tr, content_key):
    """What makes tracks share one prototype: for rigid meshes the mesh content (``content_key``); for
    deforming ones the very vertex arrays of their steps (copies of one evaluated object, e.g. collection
    instances of one animated character, record the same arrays) at the same times."""
    if tr.split is None:
        return content_key
    return ("deforming", id(tr.mesh), tuple(motion_times.time_key(t) for t in tr.split.vertex_times),
            tuple(id(v) for v in tr.split.verts))


def prototype_content_key(key, attr_keys, layout):
    """What a prototype's native arrays are made of, for the Rendered viewport's reuse of built BVHs between
    syncs (viewport_cache.py): its key (:func:`prototype_key`, visibility), the corner attributes its materials
    read and the attribute layout when it was exported. None for a deforming prototype (keyed by identities
    of arrays, which a later sync may reuse)."""
    content = key[0]
    if not isinstance(content, bytes):
        return None
    return content, key[1], tuple(sorted(attr_keys)), tuple(sorted(layout.offsets.items())), layout.channels


def stacked_steps(arrays):
    """float32 [S, ...] of S per-step arrays of one shape: for one float32 array a view of it (no copy: a
    rigid prototype's positions and corner normals are its mesh's own), else one new array each step is
    written into (no stacked copy beside a float32 copy)."""
    first = arrays[0]
    if len(arrays) == 1 and first.dtype == np.float32 and first.flags.c_contiguous:
        return first[None]
    out = np.empty((len(arrays),) + first.shape, np.float32)
    for i, a in enumerate(arrays):
        out[i] = a
    return out


def prototype(tr, mats, uvs=None, attributes=None):
    """The object-space prototype of a track: positions float32 [S, V, 3] (S = 1 for rigid meshes and
    curves, the vertex steps of a deforming mesh), corner normals [S, T, 3, 3] or None, corner UVs [T, 3, 2]
    or None, corner attributes [T, 3, C] (object-space tangents) or None, materials, visibility, kind and
    curve radii."""
    mesh = tr.mesh
    steps = tr.split.verts if tr.split is not None else [None]
    normals = tr.split.normals if tr.split is not None else [None]
    positions = stacked_steps([mesh.verts if v is None else v for v in steps])
    corner = None
    if mesh.corner_normals is not None:
        corner = stacked_steps([mesh.corner_normals if n is None else n for n in normals])
        if not np.isfinite(corner).all():  # 0 = geometric normal; a copy where corner views the mesh's
            corner = np.nan_to_num(corner, copy=corner.base is not None, nan=0.0, posinf=0.0, neginf=0.0)
    return {"name": tr.name, "positions": positions, "triangles": mesh.triangles, "normals": corner,
            "uvs": uvs, "attributes": attributes, "materials": mats.triangle_materials(mesh), "visibility": tr.visibility,
            "type": mesh.kind, "radii": mesh.radii}  # curves: object-space radii


def geometry_digest(mesh):
    """128-bit BLAKE2 digest of a MeshArrays' kind, UV map names and arrays (everything :func:`mesh_key` hashes
    but the materials), computed once per MeshArrays: the Rendered viewport keeps unchanged objects' arrays
    between syncs (viewport_cache.py), and their digest with them."""
    digest = getattr(mesh, "geometry_digest", None)  # (duck-typed meshes of tests have none)
    if digest is not None:
        return digest
    h = hashlib.blake2b(digest_size=16)
    h.update(mesh.kind.encode())
    colors = getattr(mesh, "corner_colors", None) or {}
    tangents = getattr(mesh, "corner_tangents", None) or {}
    h.update(repr((mesh.render_uv, sorted(mesh.corner_uvs), sorted(colors), sorted(tangents))).encode())
    per_corner = [d[name] for d in (mesh.corner_uvs, colors, tangents) for name in sorted(d)]
    for a in [mesh.verts, mesh.triangles, mesh.corner_normals, mesh.radii] + per_corner:
        a = np.zeros(0) if a is None else np.ascontiguousarray(a)
        h.update(repr((a.dtype.str, a.shape)).encode())
        h.update(a)  # the array's own buffer (tobytes would copy it)
    mesh.geometry_digest = h.digest()
    return mesh.geometry_digest


def mesh_key(mesh, mats):
    """What makes two exported meshes one prototype: the same kind, object-space vertices, triangles (curve
    segments), corner normals, curve radii, UV maps, colour attributes, tangents (:func:`geometry_digest`)
    and materials (objects linked to one mesh, collection, particle and geometry-nodes instances, copies of
    one furry emitter). The key is a 128-bit BLAKE2 digest."""
    h = hashlib.blake2b(geometry_digest(mesh), digest_size=16)
    h.update(np.ascontiguousarray(mats.triangle_materials(mesh), np.int32))
    return h.digest()


class InstanceGeometry(dict):
    """An exported geometry that is an instance (``g["instance"]``: prototype index and [M, 4, 4] matrices).
    Its world-space ``positions`` and ``normals``, which the native side does not need, are baked from the
    track only when asked for (scene dumps, tests)."""

    def __init__(self, track, fields):
        super().__init__(fields)
        self._track = track

    def release_track(self):
        """Forget the track (its sampled arrays): ``positions`` and ``normals`` can no longer be baked."""
        self._track = None

    def __missing__(self, key):
        if key in ("positions", "normals") and self._track is None:
            raise KeyError("%s: the instance's world-space %s are not kept after the native build "
                           "(native.build_accel's release)" % (self.get("name"), key))
        if key == "positions":
            value = self._track.bake()
        elif key == "normals":
            value = self._track.bake_normals()
        else:
            raise KeyError(key)
        self[key] = value
        return value


def step_views(tr, proto):
    """[(step array, view)]: a deforming track's vertex steps and corner normals (``tr.split``) paired with the
    equal steps of its prototype ``proto`` (:func:`prototype`), for :meth:`Track.share_steps`: float32 steps
    only, and normals only where the prototype kept them as they are (no non-finite values zeroed)."""
    pairs = [(v, proto["positions"][i]) for i, v in enumerate(tr.split.verts)
             if v is not None and v.dtype == np.float32]  # float32 steps: the prototype's are equal
    corner = proto["normals"]
    if corner is not None:
        for i, n in enumerate(tr.split.normals):
            if n is not None and n.dtype == np.float32 and np.array_equal(n, corner[i]):
                pairs.append((n, corner[i]))
    return pairs


def sync_track(ex, tr, mats, report, key, shared, prototype_of, instance_rigid=True, shared_steps=None):
    """Append ONE sampled track (one object instance) to ``ex``: an instance of the prototype of ``key``
    (made on first use; ``prototype_of`` maps keys to indices in ``ex.prototypes``) when its motion or
    ``shared`` (other tracks use the same key) asks for one, else its geometry baked in world space.
    Empty and non-finite meshes are reported and skipped.

    ``shared_steps`` ({key: [step_views pairs, tracks left]}, given by :func:`sync_tracks` with the number of
    tracks of each key): a deforming instance then holds views of its prototype's steps instead of its own
    step arrays (:meth:`Track.share_steps`), so those are freed once the key's last track is synced."""
    mesh = tr.mesh
    if len(mesh.triangles) == 0:
        report("INFO", "%s: no %s, skipped" % (
            tr.name, "triangles" if mesh.kind == "triangles" else "curve segments"))
        return
    attr_keys, _ = mats.attributes(mesh)
    # Moving meshes follow their transforms' arcs (deforming ones over object-space vertex steps); static
    # ones are instanced only when shared. Textured ones too (the prototype carries the corner attributes),
    # and emissive ones (the light set holds their triangles per instance).
    if tr.split is not None and is_deforming_instance(tr):
        matrices = tr.split.matrices
    elif tr.split is None and instance_rigid and is_rigid_instance(tr):
        matrices = tr.matrices
    else:
        matrices = None
    if matrices is not None and (len(matrices) > 1 or shared):
        pid = prototype_of.get(key)
        if pid is None:
            pid = prototype_of[key] = len(ex.prototypes)
            ex.prototypes.append(prototype(tr, mats, *textured_corners(tr, mats, attr_keys, report)))
            ex.prototype_keys.append(prototype_content_key(key, attr_keys, mats.layout))
            if shared_steps is not None and tr.split is not None and key in shared_steps:
                shared_steps[key][0] = step_views(tr, ex.prototypes[pid])
        if shared_steps is not None and tr.split is not None and key in shared_steps:
            entry = shared_steps[key]
            tr.share_steps(entry[0])
            entry[1] -= 1
            if entry[1] <= 0:  # the key's last track: the step arrays are no longer held here
                del shared_steps[key]
        vertex_steps = ex.prototypes[pid]["positions"].shape[0]
        ex.geometries.append(InstanceGeometry(tr, {
            "name": tr.name, "type": mesh.kind, "radii": mesh.radii, "triangles": mesh.triangles,
            "materials": ex.prototypes[pid]["materials"], "steps": len(matrices),
            "vertex_steps": vertex_steps,
            "time_range": (0.0, 1.0), "mode": tr.plan.mode, "auto_error": tr.auto_error,
            "dense": tr.plan.sample_count, "num_vertices": len(mesh.verts), "visibility": tr.visibility,
            "key": tr.key, "instance": {"prototype": pid, "matrices": np.array(matrices, np.float32)}}))
        ex.steps[tr.name] = vertex_steps if tr.split is not None else len(matrices)
        return
    pos = tr.bake()
    finite = np.isfinite(pos).all(axis=2)
    if not finite.all():
        s, v = np.argwhere(~finite)[0]
        report("WARNING", "%s: vertex %d is not finite at step %d (NaN or infinity, e.g. "
                          "from a modifier); object skipped" % (tr.name, v, s))
        return
    normals = tr.bake_normals() if mesh.kind == "triangles" else None
    if normals is not None:
        np.nan_to_num(normals, copy=False, nan=0.0, posinf=0.0, neginf=0.0)  # 0 = geometric normal
    tri_materials = mats.triangle_materials(mesh)
    uvs, attributes = textured_corners(tr, mats, attr_keys, report, tr.centre_matrix)
    ex.geometries.append({
        "name": tr.name, "type": mesh.kind, "radii": tr.world_radii(),
        "positions": pos, "triangles": mesh.triangles, "normals": normals, "visibility": tr.visibility,
        "uvs": uvs, "attributes": attributes, "materials": tri_materials, "steps": pos.shape[0],
        "time_range": (0.0, 1.0), "mode": tr.plan.mode, "auto_error": tr.auto_error,
        "dense": tr.plan.sample_count, "num_vertices": pos.shape[1],
        "key": tr.key, "centre_matrix": np.array(tr.centre_matrix, np.float64),
    })
    ex.steps[tr.name] = pos.shape[0]


def sync_tracks(ex, tracks, mats, report, instance_rigid=True, instance_all=False):
    """Append the geometries (and the prototypes they instance) of a frame's sampled tracks to ``ex``.

    Rigid moving tracks become instances of a prototype of their mesh (when ``instance_rigid``), deforming
    ones instances of a deforming prototype, static ones only when several share a mesh; the rest are
    baked in world space. Instances follow the baked geometries, grouped by prototype and sample count
    (batched native calls); geometry ids follow this order (corner normals, corner UVs).

    ``instance_all`` makes every rigid track an instance, shared or not: the Rendered viewport's layout (as
    Cycles' viewport builds one BVH per object, its dynamic BVH), where moving an object re-places its
    instance and rebuilds only the top level. Each geometry records its track's ``key`` (and a baked one its
    ``centre_matrix``), which the viewport matches moved objects with.
    """
    prototype_of = {}  # prototype key -> index in ex.prototypes: one prototype per distinct (deforming) mesh
    meshes = {id(tr.mesh): tr.mesh for tr in tracks}  # distinct meshes: the checks below once each
    mesh_keys = {i: mesh_key(mesh, mats) for i, mesh in meshes.items()}
    keys = {id(tr): (prototype_key(tr, mesh_keys[id(tr.mesh)]), tr.visibility) for tr in tracks}
    users = {}
    for tr in tracks:
        users[keys[id(tr)]] = users.get(keys[id(tr)], 0) + 1
    # deforming prototypes' keys -> [step views, tracks left]: their tracks hold the prototype's steps
    shared_steps = {keys[id(tr)]: [[], users[keys[id(tr)]]] for tr in tracks if tr.split is not None}
    for tr in tracks:
        key = keys[id(tr)]
        sync_track(ex, tr, mats, report, key, instance_all or users[key] > 1, prototype_of, instance_rigid,
                   shared_steps)
    # Instances after the baked geometries, grouped by prototype and sample count (batched native calls);
    # geometry ids follow this order (corner_normals, corner_uvs).
    instances = sorted((g for g in ex.geometries if "instance" in g),
                       key=lambda g: (g["instance"]["prototype"], g["steps"]))
    ex.geometries = [g for g in ex.geometries if "instance" not in g] + instances
