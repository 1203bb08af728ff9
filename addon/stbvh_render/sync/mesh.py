"""Evaluated meshes and curves -> numpy arrays (:class:`MeshArrays`), one object at a time.

Everything is read with ``foreach_get`` into numpy arrays (no per-vertex Python loops): vertices,
loop triangles, material indices, corner normals, UV maps, colour attributes and tangents.
:func:`mesh_arrays` reads one evaluated object (the shutter centre), :func:`mesh_step` its vertices (and
normals) at another sample time. Cycles' counterpart: intern/cycles/blender/mesh.cpp.
"""

import copy

import numpy as np

from .. import compat
from . import material


class MeshArrays:
    """Object-space triangles of one evaluated mesh.

    verts float32 [V,3]; triangles int32 [T,3]; material_index int32 [T]
    (local slot index); slots: material names per slot (None = empty slot).

    kind "curves": ``triangles`` holds the line segments [S,2] and ``radii``
    the object-space radius per point [V].

    corner_normals float32 [T,3,3]: object-space shading normal per triangle
    corner (smooth, flat, auto smooth and custom split normals alike), or
    None when every face is flat (the renderer then uses the geometric normal).

    corner_uvs: {UV map name: float32 [T,3,2]} per triangle corner (static: read
    once, topology does not change over the shutter); render_uv: the map marked
    active for rendering. corner_colors: {colour attribute name: float32 [T,3,4]}
    (linear RGBA; '' = the render colour attribute too); corner_tangents: {UV map
    name: float32 [T,3,4]} object-space MikkTSpace tangent and bitangent sign, for
    the maps Normal Map nodes read; texspace: (location, size) of the mesh's
    texture space (Generated coordinates). The arrays are not changed once read (the
    Rendered viewport keeps them between syncs).
    """

    def __init__(self, verts, triangles, material_index, slots, kind="triangles", radii=None,
                 corner_normals=None, corner_uvs=None, render_uv="", corner_colors=None, corner_tangents=None,
                 texspace=None):
        self.verts = verts
        self.triangles = triangles
        self.material_index = material_index
        self.slots = slots
        self.kind = kind
        self.radii = radii
        self.corner_normals = corner_normals
        self.corner_uvs = corner_uvs or {}  # UV map name -> float32 [T,3,2] per triangle corner
        self.render_uv = render_uv          # name of the active render UV map
        self.corner_colors = corner_colors or {}
        self.corner_tangents = corner_tangents or {}
        self.texspace = texspace
        self.geometry_digest = None         # sync.objects.geometry_digest, once computed

    def __repr__(self):
        return "MeshArrays(%s, V=%d, P=%d, slots=%r)" % (self.kind, len(self.verts), len(self.triangles),
                                                         self.slots)


def with_slots(arrays, ob):
    """A shallow copy of a MeshArrays kept from an earlier sync, with ``ob``'s material slots read now (the
    kept copy holds no datablocks: they may be gone since)."""
    out = copy.copy(arrays)
    out.slots = _slots(ob)
    return out


def _slots(ob):
    """The material of each slot (None for an empty slot); the datablocks themselves, so that
    materials of linked libraries ("Name [lib.blend]") are found."""
    return [s.material for s in ob.material_slots]


def curves_arrays(ob):
    """Hair curves (a ``CURVES`` object, Blender 3.3+) as line segments with per-point radius."""
    data = ob.data
    nv, nc = len(data.points), len(data.curves)
    verts = np.empty(nv * 3, dtype=np.float32)
    data.points.foreach_get("position", verts)
    radii = np.full(nv, 0.005, dtype=np.float32)  # Cycles' radius without the attribute
    if data.attributes.get("radius") is not None:
        data.points.foreach_get("radius", radii)
    offsets = np.empty(nc + 1, dtype=np.int32)
    data.curve_offset_data.foreach_get("value", offsets)
    last = np.zeros(nv, dtype=bool)
    if nv:
        last[np.clip(offsets[1:] - 1, 0, nv - 1)] = True
    start = np.flatnonzero(~last[:-1]) if nv > 1 else np.zeros(0, np.int64)
    segs = np.stack([start, start + 1], axis=1).astype(np.int32) if len(start) else np.zeros((0, 2), np.int32)
    return MeshArrays(verts.reshape(nv, 3), segs, np.zeros(len(segs), np.int32), _slots(ob),
                      kind="curves", radii=radii)


def curves_vertices(ob):
    nv = len(ob.data.points)
    verts = np.empty(nv * 3, dtype=np.float32)
    ob.data.points.foreach_get("position", verts)
    return verts.reshape(nv, 3)


def _with_mesh(ob, depsgraph, read):
    """``read(mesh)`` on the evaluated mesh of ``ob`` (freed afterwards); None if it has no mesh."""
    try:
        me = compat.to_mesh(ob, depsgraph)
    except RuntimeError:
        return None
    if me is None:
        return None
    try:
        return read(me)
    finally:
        ob.to_mesh_clear()


def index_array(collection, prop, n):
    """int32 [n] of an unsigned index property (``loop_triangles`` "loops", ``loops`` "vertex_index"), read with
    ``foreach_get`` into a uint32 buffer: Blender copies its unsigned fields raw only into a buffer of their own
    type, and takes the per-item path for any other (int32: 10x slower in 3.4, 100x in 4.5 for "loops"). The
    bits are viewed as int32 (indices are below 2**31), the values those of an int32 read. (Gathers by these
    indices use ``np.take``, half the time of fancy indexing, the same values.)"""
    out = np.empty(n, dtype=np.uint32)
    collection.foreach_get(prop, out)
    return out.view(np.int32)


def triangle_loops(me):
    """int32 [T*3]: the loop (face corner) of each loop triangle's corner."""
    return index_array(me.loop_triangles, "loops", len(me.loop_triangles) * 3)


def _vertex_array(me):
    nv = len(me.vertices)
    verts = np.empty(nv * 3, dtype=np.float32)
    compat.vertex_positions(me, verts)
    return verts.reshape(nv, 3)


def _triangle_materials(me, nt):
    """int32 [T]: each loop triangle's material slot index, what ``loop_triangles``' "material_index" gives
    (its face's), from the face attribute gathered by the triangles' faces (:func:`compat.face_material_indices`)."""
    faces = compat.face_material_indices(me)
    if faces is None:
        mat = np.empty(nt, dtype=np.int32)
        me.loop_triangles.foreach_get("material_index", mat)
        return mat
    if not faces.any():
        return np.zeros(nt, dtype=np.int32)
    return np.take(faces, index_array(me.loop_triangles, "polygon_index", nt))


def _is_smooth(me):
    """Whether any face of the mesh is smooth-shaded or it has custom split normals."""
    if compat.has_custom_normals(me):
        return True
    n = len(me.polygons)
    if n == 0:
        return False
    smooth = np.zeros(n, dtype=bool)
    me.polygons.foreach_get("use_smooth", smooth)
    return bool(smooth.any())


def _corner_normals(me, loops=None):
    """Object-space split normals per triangle corner float32 [T,3,3], or None if every face is flat.
    ``loops``: :func:`triangle_loops` of ``me``, if read already.

    (:func:`compat.corner_normals`: ``mesh.corner_normals`` in 4.1+, ``calc_normals_split`` before.)
    """
    if not _is_smooth(me):
        return None
    nt, nl = len(me.loop_triangles), len(me.loops)
    if loops is None:
        loops = triangle_loops(me)
    normals = np.empty(nl * 3, dtype=np.float32)
    compat.corner_normals(me, normals)
    return np.take(normals.reshape(nl, 3), loops, axis=0).reshape(nt, 3, 3)


def _corner_uvs(me, loops):
    """({UV map name: float32 [T,3,2] per triangle corner}, active render map name); ``loops``:
    :func:`triangle_loops` of ``me``."""
    out, active = {}, ""
    nt = len(me.loop_triangles)
    if nt == 0 or not me.uv_layers:
        return out, active
    for layer in me.uv_layers:
        uv = np.empty(len(me.loops) * 2, dtype=np.float32)
        layer.data.foreach_get("uv", uv)
        out[layer.name] = np.take(uv.reshape(-1, 2), loops, axis=0).reshape(nt, 3, 2)
        if layer.active_render:
            active = layer.name
    return out, active or next(iter(out))


def _corner_colors(me, loops, nt, tris):
    """{colour attribute name: float32 [T,3,4]} (linear), '' = the render colour attribute; ``loops``
    (:func:`triangle_loops`) and ``tris`` (int32 [T*3], each corner's vertex) of ``me``."""
    out = {}
    layers, render = compat.color_layers(me)
    for name, domain, data in layers:
        n = len(data)
        px = np.empty(n * 4, dtype=np.float32)
        data.foreach_get("color", px)
        px = px.reshape(n, 4)
        if domain == "CORNER":
            out[name] = np.take(px, loops, axis=0).reshape(nt, 3, 4)
        elif domain == "POINT":
            out[name] = np.take(px, tris, axis=0).reshape(nt, 3, 4)
    if render is not None and render in out:
        out[""] = out[render]
    elif out:
        out[""] = next(iter(out.values()))
    return out


def _corner_tangents(me, names, loops, nt, render_uv):
    """({UV map name: float32 [T,3,4]}, errors): MikkTSpace tangents (Blender's calc_tangents)."""
    out, errors = {}, []
    for name in sorted(names):
        uv = name or render_uv
        if uv not in me.uv_layers:
            errors.append("UV map '%s' for tangents does not exist" % uv)
            continue
        try:
            me.calc_tangents(uvmap=uv)
        except RuntimeError as e:  # n-gons
            errors.append("tangents of UV map '%s' cannot be computed: %s" % (uv, str(e).strip()))
            continue
        t = np.empty(len(me.loops) * 3, dtype=np.float32)
        me.loops.foreach_get("tangent", t)
        sign = np.empty(len(me.loops), dtype=np.float32)
        me.loops.foreach_get("bitangent_sign", sign)
        out[name] = np.take(np.concatenate([t.reshape(-1, 3), sign[:, None]], axis=1), loops, axis=0).reshape(nt, 3, 4)
    if names:
        me.free_tangents()
    return out, errors


def corner_attributes(mesh, layout, keys, matrix, warn):
    """float32 [T,3,C] of the render's AttributeLayout for a mesh (zeros where it lacks an attribute;
    `keys` are those its materials read, for the reports). Tangents go to world space with `matrix`
    (the object's matrix at the shutter centre: moving objects keep those tangents, re-orthogonalised
    against the moving shading normal by the renderer)."""
    T = len(mesh.triangles)
    out = np.zeros((T, 3, max(layout.channels, 1)), dtype=np.float32)
    verts = np.asarray(mesh.verts, np.float32)[mesh.triangles]  # [T,3,3] object space
    for (kind, name), off in layout.offsets.items():
        wanted = (kind, name) in keys
        if kind == "uv":
            uv = mesh.corner_uvs.get(name)
            if uv is None:
                if wanted:
                    warn("UV map '%s' does not exist; (0, 0) is read" % name)
                continue
            out[:, :, off:off + 2] = uv
        elif kind == "color":
            col = mesh.corner_colors.get(name)
            if col is None and name in mesh.corner_uvs:  # an Attribute node naming a UV map
                out[:, :, off:off + 2] = mesh.corner_uvs[name]
                out[:, :, off + 3] = 1.0
                continue
            if col is None:
                if wanted:
                    warn("colour attribute '%s' does not exist; black is read" % (name or "<render>"))
                continue
            out[:, :, off:off + 4] = col
        elif kind == "tangent":
            t = mesh.corner_tangents.get(name)
            if t is None:
                if wanted:
                    warn("no tangents for UV map '%s'; Normal Map uses the shading normal" % (name or mesh.render_uv))
                continue
            M = np.asarray(matrix, np.float64)[:3, :3]
            out[:, :, off:off + 3] = t[..., :3] @ M.T.astype(np.float32)
            out[:, :, off + 3] = t[..., 3] * (-1.0 if np.linalg.det(M) < 0 else 1.0)
        elif kind == "generated":
            loc, size = mesh.texspace if mesh.texspace is not None else ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
            size = np.where(np.abs(size) > 1e-12, size, 1.0)
            out[:, :, off:off + 3] = (verts - np.asarray(loc, np.float32)) / (2.0 * np.asarray(size, np.float32)) + 0.5
        elif kind == "object":
            out[:, :, off:off + 3] = verts
    return out


def mesh_arrays(ob, depsgraph):
    """MeshArrays of an evaluated object (None if it has no mesh)."""
    if ob.type == "CURVES":
        return curves_arrays(ob)

    def read(me):
        compat.ensure_loop_triangles(me)
        nt = len(me.loop_triangles)
        loops = triangle_loops(me)
        # each corner's vertex: what loop_triangles' "vertices" gives (loops[].vertex_index of its loops)
        tris = np.take(index_array(me.loops, "vertex_index", len(me.loops)), loops)
        mat = _triangle_materials(me, nt)
        uvs, render_uv = _corner_uvs(me, loops)
        normals = _corner_normals(me, loops)
        tangents, errors = _corner_tangents(me, material.tangent_uv_maps(_slots(ob)), loops, nt, render_uv)
        for e in errors:
            print("STBVH WARNING: %s: %s; Normal Map nodes use the shading normal" % (ob.name, e))
        texspace = compat.texture_space(me)
        return MeshArrays(_vertex_array(me), tris.reshape(nt, 3), mat, _slots(ob),
                          corner_normals=normals, corner_uvs=uvs, render_uv=render_uv,
                          corner_colors=_corner_colors(me, loops, nt, tris), corner_tangents=tangents,
                          texspace=texspace)

    return _with_mesh(ob, depsgraph, read)


def mesh_step(ob, depsgraph, normals=False):
    """(vertices float32 [V,3], corner normals [T,3,3] or None) of an evaluated object at one step.

    Returns None if it has no mesh; normals only when asked for (smooth meshes).
    """
    if ob.type == "CURVES":
        return curves_vertices(ob), None

    def read(me):
        if not normals:
            return _vertex_array(me), None
        compat.ensure_loop_triangles(me)
        return _vertex_array(me), _corner_normals(me)

    return _with_mesh(ob, depsgraph, read)
