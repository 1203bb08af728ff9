"""Depsgraph -> numpy arrays: meshes, materials, world, lights, camera.

Everything is read with ``foreach_get`` into numpy arrays (no per-vertex
Python loops). The exported scene is first described in neutral terms
(:class:`MeshArrays`, material/light/camera dicts in Blender's conventions);
:func:`renderer_inputs` is the one small function that maps it to the dicts
``stbvh.render`` takes (format: ``native/python/stbvh/rendering.py``).
"""

import math

import numpy as np

from . import material

GREY = (0.8, 0.8, 0.8)


# ---------------------------------------------------------------------------
# Meshes
# ---------------------------------------------------------------------------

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
    texture space (Generated coordinates).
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

    def __repr__(self):
        return "MeshArrays(%s, V=%d, P=%d, slots=%r)" % (self.kind, len(self.verts), len(self.triangles),
                                                         self.slots)


def _to_mesh(ob, depsgraph):
    try:
        return ob.to_mesh(preserve_all_data_layers=False, depsgraph=depsgraph)
    except TypeError:  # older signature
        return ob.to_mesh()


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
        me = _to_mesh(ob, depsgraph)
    except RuntimeError:
        return None
    if me is None:
        return None
    try:
        return read(me)
    finally:
        ob.to_mesh_clear()


def _vertex_array(me):
    nv = len(me.vertices)
    verts = np.empty(nv * 3, dtype=np.float32)
    me.vertices.foreach_get("co", verts)
    return verts.reshape(nv, 3)


def _is_smooth(me):
    """Whether any face of the mesh is smooth-shaded or it has custom split normals."""
    if getattr(me, "has_custom_normals", False):
        return True
    n = len(me.polygons)
    if n == 0:
        return False
    smooth = np.zeros(n, dtype=bool)
    me.polygons.foreach_get("use_smooth", smooth)
    return bool(smooth.any())


def _corner_normals(me):
    """Object-space split normals per triangle corner float32 [T,3,3], or None if every face is flat.

    Blender 4.1+ has ``mesh.corner_normals``; 3.4 computes them with ``calc_normals_split``
    (auto smooth and custom normals honoured) into ``loops[].normal``.
    """
    if not _is_smooth(me):
        return None
    nt, nl = len(me.loop_triangles), len(me.loops)
    loops = np.empty(nt * 3, dtype=np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    normals = np.empty(nl * 3, dtype=np.float32)
    if hasattr(me, "corner_normals"):
        me.corner_normals.foreach_get("vector", normals)
    else:
        me.calc_normals_split()
        me.loops.foreach_get("normal", normals)
    return normals.reshape(nl, 3)[loops].reshape(nt, 3, 3)


def _corner_uvs(me):
    """({UV map name: float32 [T,3,2] per triangle corner}, active render map name)."""
    out, active = {}, ""
    nt = len(me.loop_triangles)
    if nt == 0 or not me.uv_layers:
        return out, active
    loops = np.empty(nt * 3, dtype=np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    for layer in me.uv_layers:
        uv = np.empty(len(me.loops) * 2, dtype=np.float32)
        layer.data.foreach_get("uv", uv)
        out[layer.name] = uv.reshape(-1, 2)[loops].reshape(nt, 3, 2)
        if layer.active_render:
            active = layer.name
    return out, active or next(iter(out))


def _corner_colors(me, loops, nt):
    """{colour attribute name: float32 [T,3,4]} (linear), '' = the render colour attribute."""
    out = {}
    attrs = getattr(me, "color_attributes", None)
    if attrs is not None:
        for a in attrs:
            n = len(a.data)
            px = np.empty(n * 4, dtype=np.float32)
            a.data.foreach_get("color", px)
            px = px.reshape(n, 4)
            if a.domain == "CORNER":
                out[a.name] = px[loops].reshape(nt, 3, 4)
            elif a.domain == "POINT":
                tri = np.empty(nt * 3, dtype=np.int32)
                me.loop_triangles.foreach_get("vertices", tri)
                out[a.name] = px[tri].reshape(nt, 3, 4)
        idx = getattr(attrs, "render_color_index", -1)
        if 0 <= idx < len(attrs) and attrs[idx].name in out:
            out[""] = out[attrs[idx].name]
        elif out:
            out[""] = next(iter(out.values()))
    elif getattr(me, "vertex_colors", None):
        for layer in me.vertex_colors:
            px = np.empty(len(me.loops) * 4, dtype=np.float32)
            layer.data.foreach_get("color", px)
            out[layer.name] = px.reshape(-1, 4)[loops].reshape(nt, 3, 4)
            if layer.active_render:
                out[""] = out[layer.name]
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
        out[name] = np.concatenate([t.reshape(-1, 3), sign[:, None]], axis=1)[loops].reshape(nt, 3, 4)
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


def _triangulate(me):
    if hasattr(me, "calc_loop_triangles"):  # implicit in 4.x
        me.calc_loop_triangles()


def mesh_arrays(ob, depsgraph):
    """MeshArrays of an evaluated object (None if it has no mesh)."""
    if ob.type == "CURVES":
        return curves_arrays(ob)

    def read(me):
        _triangulate(me)
        nt = len(me.loop_triangles)
        tris = np.empty(nt * 3, dtype=np.int32)
        me.loop_triangles.foreach_get("vertices", tris)
        mat = np.empty(nt, dtype=np.int32)
        me.loop_triangles.foreach_get("material_index", mat)
        uvs, render_uv = _corner_uvs(me)
        loops = np.empty(nt * 3, dtype=np.int32)
        me.loop_triangles.foreach_get("loops", loops)
        normals = _corner_normals(me)
        from . import material
        tangents, errors = _corner_tangents(me, material.tangent_uv_maps(_slots(ob)), loops, nt, render_uv)
        for e in errors:
            print("STBVH WARNING: %s: %s; Normal Map nodes use the shading normal" % (ob.name, e))
        texspace = (tuple(me.texspace_location), tuple(me.texspace_size)) if hasattr(me, "texspace_location") else None
        return MeshArrays(_vertex_array(me), tris.reshape(nt, 3), mat, _slots(ob),
                          corner_normals=normals, corner_uvs=uvs, render_uv=render_uv,
                          corner_colors=_corner_colors(me, loops, nt), corner_tangents=tangents, texspace=texspace)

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
        _triangulate(me)
        return _vertex_array(me), _corner_normals(me)

    return _with_mesh(ob, depsgraph, read)


# ---------------------------------------------------------------------------
# Node helpers (light node trees; materials and the world are in material.py)
# ---------------------------------------------------------------------------

# ---------------------------------------------------------------------------
# Lights
# ---------------------------------------------------------------------------

def _light_node_emission(la, report):
    """Colour x strength of a light's node tree Emission (Cycles multiplies the light by it); (1,1,1)
    without nodes. Linked inputs are reported and their default used."""
    if not la.use_nodes or la.node_tree is None:
        return (1.0, 1.0, 1.0)
    out = material.output_node(la.node_tree, "OUTPUT_LIGHT")
    shader = material.linked_node(out.inputs.get("Surface")) if out is not None else None
    if shader is None:
        return (0.0, 0.0, 0.0)  # an output with nothing linked emits nothing, as in Cycles
    if shader.type != "EMISSION":
        report("WARNING", "Light '%s': node '%s' (%s) feeds the light output; only an Emission node is "
                          "translated, the light renders with its own colour and power" %
               (la.name_full, shader.name, shader.bl_idname))
        return (1.0, 1.0, 1.0)
    for name in ("Color", "Strength"):
        sock = shader.inputs.get(name)
        if sock is not None and sock.is_linked:
            report("WARNING", "Light '%s': input '%s' of node '%s' is linked; its default value is used" %
                   (la.name_full, name, shader.name))
    col = material.socket_value(shader.inputs["Color"])[:3]
    strength = material.socket_value(shader.inputs["Strength"])
    return tuple(c * strength for c in col)


def is_portal(la):
    """Whether a light is a Cycles light portal (guides world sampling; it emits nothing)."""
    cycles = getattr(la, "cycles", None)
    return la.type == "AREA" and bool(getattr(cycles, "is_portal", False))


def lights(depsgraph, report=None):
    """Sun, point, spot and area lights at the current evaluation (Blender units); portals skipped."""
    report = report or (lambda level, msg: print("STBVH %s: %s" % (level, msg)))
    out = []
    for inst in depsgraph.object_instances:
        ob = inst.object
        if ob.type != "LIGHT":
            continue
        la = ob.data
        if is_portal(la):
            report("INFO", "Light '%s' is a portal: skipped (portals only guide Cycles' world sampling)" %
                   ob.original.name_full)
            continue
        tint = _light_node_emission(la, report)
        m = np.array(inst.matrix_world, dtype=np.float64).reshape(4, 4)
        rot = m[:3, :3]
        direction = -rot[:, 2]
        n = np.linalg.norm(direction)
        d = {
            "name": ob.original.name_full,
            "type": la.type,
            "color": tuple(float(c) * t for c, t in zip(la.color, tint)),
            "energy": float(la.energy),
            "position": tuple(float(x) for x in m[:3, 3]),
            "direction": tuple(float(x) for x in (direction / n if n > 0 else (0, 0, -1))),
            "matrix": m,
            "visible_camera": bool(getattr(ob, "visible_camera", False)),
        }
        if la.type == "SUN":
            d["angle"] = float(la.angle)
        elif la.type in ("POINT", "SPOT"):
            d["radius"] = float(la.shadow_soft_size)
            if la.type == "SPOT":
                d["spot_size"] = float(la.spot_size)
                d["spot_blend"] = float(la.spot_blend)
        elif la.type == "AREA":
            d["shape"] = la.shape
            sx = float(la.size)
            sy = float(la.size_y) if la.shape in ("RECTANGLE", "ELLIPSE") else sx
            # world-space edge vectors of the light's quad
            d["size"] = (sx, sy)
            d["axis_u"] = tuple(float(x) for x in rot[:, 0] * sx)
            d["axis_v"] = tuple(float(x) for x in rot[:, 1] * sy)
            d["spread"] = min(math.pi, float(getattr(la, "spread", math.pi)))  # float32 pi > pi
        out.append(d)
    return out


# ---------------------------------------------------------------------------
# Camera
# ---------------------------------------------------------------------------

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
        bone = getattr(dof, "focus_subtarget", "")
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


# ---------------------------------------------------------------------------
# The neutral exported scene and its mapping to the renderer
# ---------------------------------------------------------------------------

class ExportedScene:
    """Everything one frame needs, in numpy arrays and plain dicts."""

    def __init__(self):
        self.cleanup = lambda: None  # removes the temporary image files (engine.export_frame)
        self.geometries = []   # dicts: name, positions [S,V,3] f32, triangles [T,3] i32, materials [T] i32, steps
        #                        (rigid meshes: engine.InstanceGeometry with "instance": prototype, matrices)
        self.prototypes = []   # object-space meshes shared by instances: positions [1,V,3], triangles, normals, materials
        self.materials = []    # material.MaterialTable entries (name, closures, base_color, emission), index = global id
        self.lights = []
        self.world = (0.0, 0.0, 0.0)
        self.camera = None     # camera_params dict + "matrices" [S,4,4] camera-to-world, "times"
        self.settings = {}
        self.steps = {}        # object name -> steps chosen
        self.warnings = []
        self.textures = []     # the renderer's texture dicts (material.ImageTable)
        self.environment = None  # the world's environment dict (material.world_light)


def renderer_inputs(ex):
    """(camera, materials, lights, settings) in the format of ``stbvh.render``.

    The single place that knows the renderer's dict layout (the module
    docstring of native/python/stbvh/rendering.py).
    """
    cam = ex.camera
    camera = {
        "type": "orthographic" if cam["type"] == "ORTHO" else "perspective",
        "transforms": np.asarray(cam["matrices"], dtype=np.float32),
        "lens_mm": cam["lens"],
        "sensor_width": cam["sensor_width"],
        "sensor_height": cam["sensor_height"],
        "sensor_fit": cam["blender_sensor_fit"],
        "shift_x": cam["shift"][0], "shift_y": cam["shift"][1],
        "clip_start": cam["clip"][0], "clip_end": cam["clip"][1],
        "ortho_scale": cam["ortho_scale"],
        "width": int(cam["width"]), "height": int(cam["height"]),
        "pixel_aspect_x": cam["pixel_aspect"][0], "pixel_aspect_y": cam["pixel_aspect"][1],
    }
    camera.update(cam.get("dof", {}))
    materials = {
        "base_color": np.array([m["base_color"] for m in ex.materials], np.float32).reshape(-1, 3),
        "emission": np.array([m["emission"] for m in ex.materials], np.float32).reshape(-1, 3),
        "closures": [m["closures"] for m in ex.materials],
        "textures": list(getattr(ex, "textures", [])),
    }
    lights = []
    env = getattr(ex, "environment", None)
    if any(c > 0.0 for c in ex.world):
        lights.append({"type": "world", "color": [float(c) for c in ex.world], "strength": 1.0,
                       **({"environment": env} if env else {})})
    for la in ex.lights:
        d = {"type": la["type"].lower(), "name": la["name"],
             "color": [float(c) for c in la["color"]], "energy": la["energy"],
             "matrix": np.asarray(la["matrix"], np.float64).tolist(),
             "visible_camera": bool(la.get("visible_camera", False)) and la["type"] != "SUN"}
        if la["type"] == "SUN":
            d["angle"] = la["angle"]
        elif la["type"] in ("POINT", "SPOT"):
            d["radius"] = la["radius"]
            if la["type"] == "SPOT":
                d["spot_size"] = la["spot_size"]
                d["spot_blend"] = la["spot_blend"]
        elif la["type"] == "AREA":
            d["shape"] = la["shape"]
            d["size"], d["size_y"] = la["size"]
            d["spread"] = la.get("spread", math.pi)
        lights.append(d)
    s = ex.settings
    settings = {
        "samples": int(s.get("samples", 16)), "seed": int(s.get("seed", 0)),
        "threads": int(s.get("threads", 0)), "max_bounces": int(s.get("max_bounces", 4)),
        **{k: int(s[k]) for k in ("diffuse_bounces", "glossy_bounces", "transmission_bounces",
                                  "transparent_bounces") if k in s},
        "filter": s.get("filter", "blackman_harris"), "filter_width": float(s.get("filter_width", 1.5)),
        "shutter_curve": s.get("shutter_curve"),
        "film_transparent": bool(s.get("film_transparent", False)),
        "aovs": bool(s.get("aovs", False)),
        "denoising_features": bool(s.get("denoising_features", False)),
        "texture_differentials": bool(s.get("texture_differentials", True)),
        "pass_seconds": float(s.get("pass_seconds", 0.25)),
        "rolling_shutter": s.get("rolling_shutter", "NONE"),
        "rolling_shutter_duration": float(s.get("rolling_shutter_duration", 0.1)),
    }
    return camera, materials, lights, settings


def film_settings(scene):
    """Pixel filter, transparent film and the shutter curve (None when flat) of the scene."""
    r = scene.render
    out = {"filter_width": float(r.filter_size), "film_transparent": bool(r.film_transparent),
           "shutter_curve": None}
    try:
        cm = r.motion_blur_shutter_curve
        cm.initialize()
        xs = np.linspace(0.0, 1.0, 33)
        ys = np.array([cm.evaluate(cm.curves[0], float(x)) for x in xs])
        if np.ptp(ys) > 1e-4 and ys.max() > 0:
            out["shutter_curve"] = [float(y) for y in np.clip(ys, 0.0, None)]
    except Exception:  # noqa: BLE001 - the curve is optional
        pass
    return out
