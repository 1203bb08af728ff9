"""The render: sample motion, build the STBVH, path trace, write the result.

The only module of the add-on that imports ``stbvh``. Blender swallows
exceptions raised inside ``RenderEngine.render()``, so every error is
reported through ``RenderEngine.report`` and also recorded in :data:`LAST`
(tests assert on it).
"""

import contextlib
import gc
import hashlib
import importlib
import os
import threading
import time
import traceback

import bpy
import numpy as np

from . import export, material, motion

#: The last render's outcome: error (str or None), reports [(level, msg)],
#: steps {object: n}, stats dict, status ("finished", "cancelled", "error").
LAST = {}


def _reset_last():
    LAST.clear()
    LAST.update({"error": None, "reports": [], "steps": {}, "stats": {}, "status": None,
                 "times": [], "frames": [], "camera_steps": None, "size": None})


_reset_last()


#: The last preview render's outcome, in LAST's form (previews leave LAST to the final renders).
LAST_PREVIEW = {}

#: Test seam: a callable returning True makes the render behave as if Esc was pressed.
TEST_BREAK = None


def _test_break(engine):
    if TEST_BREAK is not None and TEST_BREAK():
        return True
    return bool(engine.test_break())


class RenderError(Exception):
    """A problem with the scene, reported to the artist (not a bug)."""


def import_stbvh():
    """The native module: the build's ``stbvh`` on sys.path, else the copy bundled in the add-on."""
    try:
        import stbvh  # noqa: F401
        return stbvh
    except ImportError as e:
        on_path = e  # a broken module on sys.path (e.g. built for another Python) says why here
    try:
        from . import stbvh as bundled
        return bundled
    except ImportError as e:
        raise RenderError("The STBVH native module is not installed or does not load (stbvh on sys.path: %s; "
                          "bundled copy: %s). Build the project (make build) or install the add-on zip."
                          % (on_path, e)) from e


def _report(engine, level, message):
    LAST["reports"].append((level, message))
    if engine is not None:
        try:
            engine.report({level}, message)
        except Exception:  # noqa: BLE001 - reporting must never fail a render
            print("STBVH %s: %s" % (level, message))
    else:
        print("STBVH %s: %s" % (level, message))


def _stats(engine, phase, info=""):
    LAST["stats"]["phase"] = phase
    if engine is not None:
        engine.update_stats(phase, info)


# ---------------------------------------------------------------------------
# Export of one frame (shared by the render and the dump operator)
# ---------------------------------------------------------------------------

@contextlib.contextmanager
def no_cyclic_gc():
    """Python's cyclic garbage collector paused: exports hold thousands of small tracks and arrays, which
    it would otherwise rescan again and again (nothing of them forms reference cycles)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def export_frame(depsgraph, frame_set, report=None, camera_model_matrix=None,
                 is_cancelled=None, stats=None, progress=None, motion_blur=True):
    """Sample and export the current frame of ``depsgraph``: an :class:`export.ExportedScene`.

    frame_set(frame, subframe) re-evaluates the depsgraph (RenderEngine.frame_set
    inside render()); the frame is restored before returning. Returns None when
    cancelled. Raises RenderError for scenes that cannot be rendered.

    Packed and generated images are written to temporary files: ``ex.cleanup()`` removes them
    (the caller does, after the render); on errors and cancels they are removed here.
    ``motion_blur`` False exports the frame sharp whatever the scene says (material previews).
    """
    with no_cyclic_gc():
        return _export_with_temp_images(depsgraph, frame_set, report, camera_model_matrix, is_cancelled, stats,
                                        progress, motion_blur)


def _export_with_temp_images(depsgraph, frame_set, report, camera_model_matrix, is_cancelled, stats, progress,
                             motion_blur=True):
    """:func:`_export_frame` with the material table whose temporary image files are removed on failure."""
    report = report or (lambda level, msg: print("STBVH %s: %s" % (level, msg)))
    mats = material.MaterialTable(report, write_exr=lambda path, px: import_stbvh().write_image(path, px))
    try:
        ex = _export_frame(depsgraph, frame_set, report, camera_model_matrix, is_cancelled, stats, progress, mats,
                           motion_blur)
    except BaseException:
        LAST["temp_image_dir"] = mats.cleanup()
        raise
    if ex is None:
        LAST["temp_image_dir"] = mats.cleanup()
        return None
    ex.cleanup = mats.cleanup
    return ex


def _export_frame(depsgraph, frame_set, report, camera_model_matrix, is_cancelled, stats, progress, mats,
                  motion_blur=True):
    scene = depsgraph.scene
    cam_ob = scene.camera
    if cam_ob is None:
        raise RenderError("Scene '%s' has no active camera" % scene.name)
    if cam_ob.type != "CAMERA":
        raise RenderError("Active camera '%s' is not a camera object" % cam_ob.name)
    shutter = motion.shutter_from_scene(scene, depsgraph.view_layer)
    if not motion_blur:
        shutter.enabled = False
    ex = export.ExportedScene()

    def on_centre(dg):
        sc = dg.scene
        cam_eval = cam_ob.original.evaluated_get(dg)
        ex.camera = export.camera_params(sc, cam_eval)
        if ex.camera["type"] not in ("PERSP", "ORTHO"):
            raise RenderError("Camera '%s' is panoramic; STBVH renders perspective and orthographic "
                              "cameras only (Camera properties > Lens > Type)" % cam_ob.name)
        ex.camera_centre_matrix = motion.camera_matrix(cam_eval, camera_model_matrix)
        ex.camera["dof"] = export.camera_dof(cam_eval, ex.camera_centre_matrix)
        ex.lights = export.lights(dg, report)
        ex.world, ex.environment = material.world_light(sc.world, report, mats.images)
        return None

    if stats:
        stats("Sampling motion", "")
    t0 = time.perf_counter()

    def pixel_size(point):
        # Auto tolerances in pixels: the camera is known after the centre pass
        return export.pixel_size_fn(ex.camera, ex.camera_centre_matrix)(point)

    def sampling_progress(fraction, info):
        if progress is not None:
            progress(fraction)
        if stats:
            stats("Sampling motion", info)

    instance_rigid = getattr(scene.stbvh, "instance_rigid", True)

    def instanced(tr):  # what the loop below decides for rigid tracks: Auto measures its interpolation
        return instance_rigid and is_rigid_instance(tr)

    res = motion.sample_scene(depsgraph, frame_set, shutter, camera_object=cam_ob,
                              on_centre=on_centre, camera_model_matrix=camera_model_matrix,
                              is_cancelled=is_cancelled, pixel_size=pixel_size,
                              progress=sampling_progress, instanced=instanced)
    if res.cancelled:
        return None
    for w in res.warnings:
        report("WARNING", w)
    ex.settings["sampling_seconds"] = time.perf_counter() - t0
    ex.settings["shutter"] = {"frame": shutter.frame, "shutter": shutter.shutter,
                              "position": shutter.position, "enabled": shutter.enabled}
    if shutter.enabled:
        ex.settings["rolling_shutter"], ex.settings["rolling_shutter_duration"] = motion.rolling_shutter(scene)
    ex.sample_times = list(res.times)
    ex.frames = list(res.frames)

    prototype_of = {}  # prototype key -> index in ex.prototypes: one prototype per distinct (deforming) mesh
    meshes = {id(tr.mesh): tr.mesh for tr in res.tracks}  # distinct meshes: the checks below once each
    mesh_keys = {i: mesh_key(mesh, mats) for i, mesh in meshes.items()}
    keys = {id(tr): (prototype_key(tr, mesh_keys[id(tr.mesh)]), tr.visibility) for tr in res.tracks}
    users = {}
    for tr in res.tracks:
        users[keys[id(tr)]] = users.get(keys[id(tr)], 0) + 1
    for tr in res.tracks:
        mesh = tr.mesh
        if len(mesh.triangles) == 0:
            report("INFO", "%s: no %s, skipped" % (
                tr.name, "triangles" if mesh.kind == "triangles" else "curve segments"))
            continue
        key = keys[id(tr)]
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
        if matrices is not None and (len(matrices) > 1 or users[key] > 1):
            pid = prototype_of.get(key)
            if pid is None:
                pid = prototype_of[key] = len(ex.prototypes)
                ex.prototypes.append(prototype(tr, mats, *textured_corners(tr, mats, attr_keys, report)))
            vertex_steps = ex.prototypes[pid]["positions"].shape[0]
            ex.geometries.append(InstanceGeometry(tr, {
                "name": tr.name, "type": mesh.kind, "radii": mesh.radii, "triangles": mesh.triangles,
                "materials": ex.prototypes[pid]["materials"], "steps": len(matrices),
                "vertex_steps": vertex_steps,
                "time_range": (0.0, 1.0), "mode": tr.plan.mode, "auto_error": tr.auto_error,
                "dense": tr.plan.sample_count, "num_vertices": len(mesh.verts), "visibility": tr.visibility,
                "instance": {"prototype": pid, "matrices": np.array(matrices, np.float32)}}))
            ex.steps[tr.name] = vertex_steps if tr.split is not None else len(matrices)
            continue
        pos = tr.bake()
        finite = np.isfinite(pos).all(axis=2)
        if not finite.all():
            s, v = np.argwhere(~finite)[0]
            report("WARNING", "%s: vertex %d is not finite at step %d (NaN or infinity, e.g. "
                              "from a modifier); object skipped" % (tr.name, v, s))
            continue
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
        })
        ex.steps[tr.name] = pos.shape[0]
    # Instances after the baked geometries, grouped by prototype and sample count (batched native calls);
    # geometry ids follow this order (corner_normals, corner_uvs).
    instances = sorted((g for g in ex.geometries if "instance" in g),
                       key=lambda g: (g["instance"]["prototype"], g["steps"]))
    ex.geometries = [g for g in ex.geometries if "instance" not in g] + instances
    ex.materials = mats.params
    ex.textures = mats.textures
    cam = res.camera
    ex.camera["matrices"] = np.stack(cam.matrices).astype(np.float64)
    ex.camera["times"] = np.asarray(cam.times, dtype=np.float64)
    ex.camera_steps = cam.chosen_steps
    return ex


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
        attributes = export.corner_attributes(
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
    return ("deforming", id(tr.mesh), tuple(motion.time_key(t) for t in tr.split.vertex_times),
            tuple(id(v) for v in tr.split.verts))


def prototype(tr, mats, uvs=None, attributes=None):
    """The object-space prototype of a track: positions float32 [S, V, 3] (S = 1 for rigid meshes and
    curves, the vertex steps of a deforming mesh), corner normals [S, T, 3, 3] or None, corner UVs [T, 3, 2]
    or None, corner attributes [T, 3, C] (object-space tangents) or None, materials, visibility, kind and
    curve radii."""
    mesh = tr.mesh
    steps = tr.split.verts if tr.split is not None else [None]
    normals = tr.split.normals if tr.split is not None else [None]
    positions = np.stack([mesh.verts if v is None else v for v in steps]).astype(np.float32)
    corner = None
    if mesh.corner_normals is not None:
        corner = np.stack([mesh.corner_normals if n is None else n for n in normals]).astype(np.float32)
        np.nan_to_num(corner, copy=False, nan=0.0, posinf=0.0, neginf=0.0)  # 0 = geometric normal
    return {"name": tr.name, "positions": positions, "triangles": mesh.triangles, "normals": corner,
            "uvs": uvs, "attributes": attributes, "materials": mats.triangle_materials(mesh), "visibility": tr.visibility,
            "type": mesh.kind, "radii": mesh.radii}  # curves: object-space radii


def mesh_key(mesh, mats):
    """What makes two exported meshes one prototype: the same kind, object-space vertices, triangles (curve
    segments), corner normals, curve radii, UV maps, colour attributes, tangents and materials (objects linked to one mesh, collection,
    particle and geometry-nodes instances, copies of one furry emitter). The key is a 128-bit BLAKE2 digest of
    the kind, the UV map names and the arrays' shapes and bytes."""
    h = hashlib.blake2b(digest_size=16)
    h.update(mesh.kind.encode())
    colors = getattr(mesh, "corner_colors", None) or {}
    tangents = getattr(mesh, "corner_tangents", None) or {}
    h.update(repr((mesh.render_uv, sorted(mesh.corner_uvs), sorted(colors), sorted(tangents))).encode())
    per_corner = [d[name] for d in (mesh.corner_uvs, colors, tangents) for name in sorted(d)]
    for a in [mesh.verts, mesh.triangles, mesh.corner_normals, mesh.radii, mats.triangle_materials(mesh)] + per_corner:
        a = np.zeros(0) if a is None else np.ascontiguousarray(a)
        h.update(repr((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.digest()


class InstanceGeometry(dict):
    """An exported geometry that is an instance (``g["instance"]``: prototype index and [M, 4, 4] matrices).
    Its world-space ``positions`` and ``normals``, which the native side does not need, are baked from the
    track only when asked for (scene dumps, tests)."""

    def __init__(self, track, fields):
        super().__init__(fields)
        self._track = track

    def __missing__(self, key):
        if key == "positions":
            value = self._track.bake()
        elif key == "normals":
            value = self._track.bake_normals()
        else:
            raise KeyError(key)
        self[key] = value
        return value


def steps_summary(ex, limit=8):
    """The stats line: steps per object and vertex memory versus one fixed count for all."""
    if not ex.geometries:
        return "no geometry"
    items = sorted(ex.steps.items(), key=lambda kv: -kv[1])
    parts = ["%s %d" % kv for kv in items[:limit]]
    if len(items) > limit:
        parts.append("+%d more" % (len(items) - limit))
    fixed = max(ex.steps.values())
    baked = [g for g in ex.geometries if "instance" not in g]
    used = sum(g["positions"].nbytes for g in baked) + sum(p["positions"].nbytes for p in ex.prototypes)
    full = sum(g["num_vertices"] * 12 * fixed for g in ex.geometries)
    line = "Steps: %s | vertices %.2f MB (fixed %d steps: %.2f MB, saved %.2f MB)" % (
        ", ".join(parts), used / 2**20, fixed, full / 2**20, (full - used) / 2**20)
    instances = len(ex.geometries) - len(baked)
    if instances:
        samples = sum(g["steps"] for g in ex.geometries if "instance" in g)
        line += " | %d prototypes, %d instances, %d transform samples" % (len(ex.prototypes), instances, samples)
    return line


# ---------------------------------------------------------------------------
# The render
# ---------------------------------------------------------------------------

#: The per-class bounce limits the integrator honours: (renderer setting, Cycles' scene.cycles property).
#: Cycles' Volume Bounces is not among them (no volumes).
BOUNCE_LIMITS = (("diffuse_bounces", "diffuse_bounces"), ("glossy_bounces", "glossy_bounces"),
                 ("transmission_bounces", "transmission_bounces"),
                 ("transparent_bounces", "transparent_max_bounces"))
#: Cycles' defaults for them (3.4 and 4.5 alike), used when the Cycles add-on is disabled.
CYCLES_BOUNCE_DEFAULTS = {"diffuse_bounces": 4, "glossy_bounces": 4, "transmission_bounces": 12,
                          "transparent_max_bounces": 8}


def _settings(scene, view_layer=None):
    s = scene.stbvh
    out = {"samples": int(s.samples), "max_bounces": int(s.max_bounces), "seed": int(s.seed),
           "threads": int(s.threads), "texture_differentials": bool(s.texture_differentials)}
    cy = getattr(scene, "cycles", None)  # Cycles' per-class bounce limits, when its add-on is enabled
    for ours, theirs in BOUNCE_LIMITS:
        if cy is not None and hasattr(cy, theirs):
            out[ours] = int(getattr(cy, theirs))
        else:  # without the Cycles add-on: Cycles' defaults
            out[ours] = CYCLES_BOUNCE_DEFAULTS[theirs]
    out.update(export.film_settings(scene))
    if view_layer is not None:
        out["aovs"] = bool(view_layer.use_pass_z or view_layer.use_pass_normal)
        out["denoising_features"] = bool(getattr(s, "use_denoising", False) or denoising_passes(view_layer))
    return out


#: Samples of material, world and light previews. Blender's preview scene is its own (preview.blend), so
#: the artist's scene.stbvh settings do not reach it; Cycles' preview renders also take theirs from it.
PREVIEW_SAMPLES = 16
#: Previews are denoised when OIDN loads, as Cycles' previews are.
PREVIEW_DENOISE = True


def preview_settings(settings):
    """The render settings of an ``is_preview`` render: PREVIEW_SAMPLES samples, the Cycles bounces, the
    denoising guides when PREVIEW_DENOISE, short progressive passes so a cancel (Blender restarting the
    preview after an edit) stops the render quickly."""
    return {"samples": PREVIEW_SAMPLES, "max_bounces": min(int(settings.get("max_bounces", 12)), 12),
            "denoising_features": PREVIEW_DENOISE, "pass_seconds": 0.05}


def denoising_passes(view_layer):
    """True when the view layer asks for Cycles' Denoising Data passes (its own switch, when Cycles is enabled)."""
    cy = getattr(view_layer, "cycles", None)
    return bool(cy is not None and getattr(cy, "denoising_store_passes", False))


def memory_limit_bytes(percent):
    """Scene.build's memory_limit for a share of physical memory (0 % = no limit)."""
    if percent <= 0:
        return 0
    return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") * percent / 100)


def build_accel(stbvh, ex, method="stbvh", width=8, threads=0, progress=None, memory_limit=None):
    """The native scene of an ExportedScene, built; ``progress(fraction)`` returning False cancels
    (raises ``stbvh.Cancelled``); ``memory_limit`` as Scene.build's (None = its default)."""
    sc = stbvh.Scene()
    kw = {} if memory_limit is None else {"memory_limit": memory_limit}
    prototypes = [None] * len(ex.prototypes)  # each built once, on first use, shared by its instances
    # Progress over all builds, weighted by primitives: the prototypes first, then the top level.
    total = max(1, sum(len(p["triangles"]) for p in ex.prototypes) + len(ex.geometries))
    done = [0]

    def part(size):
        if progress is None:
            return None
        return lambda f: progress(min(1.0, (done[0] + float(f) * size) / total))

    geoms = ex.geometries
    i = 0
    while i < len(geoms):
        g = geoms[i]
        i += 1
        inst = g.get("instance")
        if inst is not None:
            pid = inst["prototype"]
            if prototypes[pid] is None:
                p = ex.prototypes[pid]
                ps = stbvh.Scene()
                if p.get("type") == "curves":
                    ps.add_curves(p["positions"], p["triangles"], p["radii"], materials=p["materials"],
                                  visibility=p.get("visibility", stbvh.VISIBLE_ALL))
                else:
                    ps.add_triangles(p["positions"], p["triangles"], materials=p["materials"],
                                     normals=p["normals"], uvs=p.get("uvs"), attributes=p.get("attributes"),
                                     visibility=p.get("visibility", stbvh.VISIBLE_ALL))
                prototypes[pid] = ps.build(method=method, width=width, threads=threads,
                                           progress=part(len(p["triangles"])), **kw)
                done[0] += len(p["triangles"])
            # A run of instances of this prototype with as many samples over the same range: one native call.
            run = [inst["matrices"]]
            while i < len(geoms) and "instance" in geoms[i] and geoms[i]["instance"]["prototype"] == pid \
                    and geoms[i]["instance"]["matrices"].shape == run[0].shape \
                    and geoms[i]["time_range"] == g["time_range"]:
                run.append(geoms[i]["instance"]["matrices"])
                i += 1
            if len(run) == 1:
                sc.add_instance(prototypes[pid], run[0], time_range=g["time_range"])
            else:
                sc.add_instances(prototypes[pid], np.stack(run), time_range=g["time_range"])
        elif g.get("type") == "curves":
            sc.add_curves(g["positions"], g["triangles"], g["radii"], time_range=g["time_range"],
                          materials=g["materials"], visibility=g.get("visibility", stbvh.VISIBLE_ALL))
        else:
            sc.add_triangles(g["positions"], g["triangles"], time_range=g["time_range"],
                             materials=g["materials"], visibility=g.get("visibility", stbvh.VISIBLE_ALL))
    return sc.build(method=method, width=width, threads=threads, progress=part(total - done[0]), **kw)


def corner_uvs(ex):
    """The renderer's ``uvs`` argument: {geometry id: corner UVs} of meshes with a UV map."""
    return {gid: g["uvs"] for gid, g in enumerate(ex.geometries) if g.get("uvs") is not None}


def corner_attributes(ex):
    """The renderer's ``attributes`` argument: {geometry id: float32 [T,3,C]} of textured meshes."""
    return {gid: g["attributes"] for gid, g in enumerate(ex.geometries) if g.get("attributes") is not None}


def corner_normals(ex):
    """The renderer's ``normals`` argument: {geometry id: world corner normals} of smooth meshes."""
    return {gid: g["normals"] for gid, g in enumerate(ex.geometries)
            if "instance" not in g and g.get("normals") is not None}  # instances: their prototype's own


def _write_passes(result, images):
    """Write bottom-up float32 images {pass name: [h, w, channels]} into the result.

    Combined alone: one ``passes.foreach_set("rect", flat)`` (the fast path of 3.4);
    with more passes, each pass's own ``rect.foreach_set`` (shape [w*h, channels]).
    """
    passes = result.layers[0].passes
    if len(passes) == 1 and "Combined" in images:
        flat = np.ascontiguousarray(images["Combined"], dtype=np.float32).reshape(-1)
        try:
            passes.foreach_set("rect", flat)
            return
        except Exception:  # noqa: BLE001 - other layouts (4.x): per-pass fallback below
            pass
    for p in passes:
        img = images.get(p.name)
        if img is None:
            continue
        arr = np.ascontiguousarray(img, dtype=np.float32).reshape(-1, p.channels)
        p.rect.foreach_set(arr)


def _pass_images(out, crop):
    """The renderer's output (array, or dict with AOVs) as cropped bottom-up pass images."""
    if isinstance(out, dict):
        images = {"Combined": crop(np.asarray(out["combined"], np.float32))}
        if out.get("depth") is not None:
            d = np.asarray(out["depth"], np.float32)
            d = np.where(np.isfinite(d), d, 1e10).astype(np.float32)  # Cycles' miss depth
            images["Depth"] = crop(d[..., None])
        if out.get("normal") is not None:
            images["Normal"] = crop(np.asarray(out["normal"], np.float32))
        if out.get("denoising_albedo") is not None:
            images["Denoising Albedo"] = crop(np.asarray(out["denoising_albedo"], np.float32))
            images["Denoising Normal"] = crop(np.asarray(out["denoising_normal"], np.float32))
        return images
    return {"Combined": crop(np.asarray(out, np.float32))}


def _fail_frame(engine, message):
    """Report a failed frame: the Info editor and console (report), and the render's own error
    (error_set), which ``blender -b`` prints and the render window shows."""
    _report(engine, "ERROR", message)
    if engine is not None and hasattr(engine, "error_set"):
        try:
            engine.error_set(message)
        except Exception:  # noqa: BLE001 - reporting must never fail a render
            pass


#: Preview renders one at a time: Blender's icon job, the Properties preview job and a synchronous
#: wm.previews_ensure all render the one preview scene, and two exports of it at once free each other's
#: evaluated meshes (a crash, seen under Xvfb). The wait releases the GIL; PREVIEW_WAIT_SECONDS bounds it.
PREVIEW_LOCK = threading.Lock()
PREVIEW_WAIT_SECONDS = 120.0


def render(engine, depsgraph):
    """RenderEngine.render(): never raises; errors are reported and recorded in LAST."""
    if not bool(getattr(engine, "is_preview", False)):
        _render_guarded(engine, depsgraph)
        return
    if not PREVIEW_LOCK.acquire(timeout=PREVIEW_WAIT_SECONDS):
        LAST_PREVIEW.clear()
        LAST_PREVIEW.update(status="error", error="another preview render did not finish within %d s"
                            % PREVIEW_WAIT_SECONDS)
        _fail_frame(engine, "STBVH: " + LAST_PREVIEW["error"])
        return
    final = dict(LAST)  # a preview (the Material tab re-renders at any time) leaves the final render's record
    try:
        _render_guarded(engine, depsgraph)
    finally:
        LAST_PREVIEW.clear()
        LAST_PREVIEW.update(LAST)
        LAST.clear()
        LAST.update(final)
        PREVIEW_LOCK.release()


def _render_guarded(engine, depsgraph):
    """render() of one frame: errors reported and recorded in LAST."""
    _reset_last()
    try:
        _render(engine, depsgraph)
        if LAST["status"] is None:
            LAST["status"] = "finished"
    except RenderError as e:
        LAST["error"] = str(e)
        LAST["status"] = "error"
        _fail_frame(engine, str(e))
    except Exception as e:  # noqa: BLE001 - a bug must not kill Blender
        LAST["error"] = "%s: %s" % (type(e).__name__, e)
        LAST["status"] = "error"
        LAST["traceback"] = traceback.format_exc()
        traceback.print_exc()
        _fail_frame(engine, "STBVH render failed: %s: %s" % (type(e).__name__, e))


def _render(engine, depsgraph):
    scene = depsgraph.scene
    view_layer = depsgraph.view_layer
    stbvh = import_stbvh()

    def stats(phase, info=""):
        _stats(engine, phase, info)

    preview = bool(getattr(engine, "is_preview", False))
    LAST["preview"] = preview
    ex = export_frame(
        depsgraph, engine.frame_set, report=lambda lv, m: _report(engine, lv, m),
        camera_model_matrix=lambda ob: engine.camera_model_matrix(ob, use_spherical_stereo=False),
        is_cancelled=lambda: _test_break(engine), stats=stats,
        progress=lambda f: engine.update_progress(0.1 * float(f)), motion_blur=not preview)
    if ex is None:
        LAST["status"] = "cancelled"
        return
    try:
        _render_exported(engine, depsgraph, ex, stats)
    finally:
        LAST["temp_image_dir"] = ex.cleanup()  # packed / generated images' files, removed


def _render_exported(engine, depsgraph, ex, stats):
    scene = depsgraph.scene
    view_layer = depsgraph.view_layer
    stbvh = import_stbvh()
    LAST["steps"] = dict(ex.steps)
    LAST["camera_steps"] = ex.camera_steps
    LAST["times"] = ex.sample_times
    LAST["frames"] = ex.frames
    summary = steps_summary(ex)
    LAST["stats"]["steps_summary"] = summary
    if _test_break(engine):
        LAST["status"] = "cancelled"
        return

    # -- build ----------------------------------------------------------------
    s = scene.stbvh
    stats("Building BVH", summary)

    def build_progress(fraction):
        engine.update_progress(0.1 + 0.1 * float(fraction))
        engine.update_stats("Building BVH", "%d%% | %s" % (int(100 * fraction), summary))
        return not _test_break(engine)

    memory_limit = memory_limit_bytes(int(getattr(s, "memory_limit", 50)))
    try:
        accel = build_accel(stbvh, ex, method=s.bvh_method, width=int(s.bvh_width), threads=int(s.threads),
                            progress=build_progress, memory_limit=memory_limit)
    except stbvh.Cancelled:
        LAST["status"] = "cancelled"
        stats("Cancelled", summary)
        return
    st = dict(accel.stats)
    LAST["stats"]["accel"] = st
    bvh_info = "BVH %.2f MB, %s nodes (%s temporal), built in %.2fs" % (
        st.get("bytes", 0) / 2**20, st.get("nodes", "?"), st.get("temporal_nodes", "?"),
        st.get("build_seconds", 0.0))
    if st.get("instances"):
        bvh_info += " | %d prototypes %.2f MB, %d instances (%d transform samples) %.2f MB" % (
            st["prototypes"], st["prototype_bytes"] / 2**20, st["instances"], st["transform_samples"],
            st["instance_bytes"] / 2**20)
    if _test_break(engine):
        LAST["status"] = "cancelled"
        return

    # -- render ---------------------------------------------------------------
    w, h = ex.camera["width"], ex.camera["height"]
    rx, ry, rw, rh = export.render_region(scene)
    LAST["size"] = (w, h)
    LAST["region"] = (rx, ry, rw, rh)
    ex.settings.update(_settings(scene, view_layer))
    preview = LAST.get("preview", False)
    if preview:
        ex.settings.update(preview_settings(ex.settings))
    camera, materials, lights, settings = export.renderer_inputs(ex)
    settings["memory_limit"] = memory_limit  # the film counts too (scene + tree + film)
    LAST["stats"]["samples_target"] = settings["samples"]
    samples = settings["samples"]
    last_draw = [0.0]
    t_start = time.perf_counter()

    def crop(img):
        # renderer rows are top-down; Blender's rect is bottom-up
        return img[::-1][ry:ry + rh, rx:rx + rw]

    result = engine.begin_result(0, 0, rw, rh, layer=view_layer.name)

    def progress(fraction, partial=None):
        if _test_break(engine):
            return False
        engine.update_progress(0.2 + 0.8 * float(fraction))
        info = "Rendering %d%% of %d samples | %s | %s" % (
            int(100 * fraction), samples, bvh_info, summary)
        engine.update_stats("Rendering", info)
        now = time.perf_counter()
        if partial is not None and now - last_draw[0] > 0.5:
            last_draw[0] = now
            _write_passes(result, {"Combined": crop(np.asarray(partial, np.float32))})
            engine.update_result(result)
        return True

    cancelled = False
    try:
        stats("Rendering", "%s | %s" % (bvh_info, summary))
        out = stbvh.rendering.render_full(accel, camera, materials, lights, settings, progress=progress,
                                          normals=corner_normals(ex), uvs=corner_uvs(ex),
                                          attributes=corner_attributes(ex))
        cancelled = bool(out.get("stats", {}).get("cancelled", False)) or _test_break(engine)
        LAST["stats"]["render"] = dict(out.get("stats", {}))
        if (PREVIEW_DENOISE if preview else s.use_denoising) and not cancelled:
            out["combined"] = _denoised(engine, stbvh, out)
        images = _pass_images(out, crop)
        if not denoising_passes(view_layer):
            images.pop("Denoising Albedo", None)
            images.pop("Denoising Normal", None)
        LAST["passes"] = sorted(images)
        if rw * rh <= 4096:  # small renders keep their pass images for tests
            LAST["pass_images"] = {k: v.copy() for k, v in images.items()}
        if images["Combined"].shape != (rh, rw, 4):
            raise RenderError("renderer returned an image of shape %s, expected %s" %
                              (images["Combined"].shape, (rh, rw, 4)))
        _write_passes(result, images)
    except BaseException:
        engine.end_result(result, cancel=True)
        raise
    engine.end_result(result, cancel=False)
    LAST["stats"]["render_seconds"] = time.perf_counter() - t_start
    if cancelled:
        LAST["status"] = "cancelled"
    stats("Finished" if not cancelled else "Cancelled", "%s | %s" % (bvh_info, summary))
    if s.use_stats_steps:
        _report(engine, "INFO", summary)


def _denoised(engine, stbvh, out):
    """The combined image denoised with OIDN (Render > Denoise); where OIDN cannot load or fails, a
    warning and the noisy image."""
    _stats(engine, "Denoising")
    t0 = time.perf_counter()
    try:
        image = stbvh.denoise.denoise(out["combined"], out.get("denoising_albedo"), out.get("denoising_normal"))
    except (stbvh.denoise.DenoiserUnavailable, ValueError) as e:
        _report(engine, "WARNING", "Denoise is on, but the image was not denoised: %s" % e)
        LAST["stats"]["denoised"] = False
        return out["combined"]
    LAST["stats"]["denoised"] = True
    LAST["stats"]["denoise_seconds"] = time.perf_counter() - t0
    return image


def update_render_passes(engine, scene, view_layer):
    """Declare the passes this engine writes: Combined, Depth/Normal and Cycles' Denoising Data when the
    layer asks."""
    engine.register_pass(scene, view_layer, "Combined", 4, "RGBA", "COLOR")
    if view_layer.use_pass_z:
        engine.register_pass(scene, view_layer, "Depth", 1, "Z", "VALUE")
    if view_layer.use_pass_normal:
        engine.register_pass(scene, view_layer, "Normal", 3, "XYZ", "VECTOR")
    if denoising_passes(view_layer):
        engine.register_pass(scene, view_layer, "Denoising Normal", 3, "XYZ", "VECTOR")
        engine.register_pass(scene, view_layer, "Denoising Albedo", 3, "RGB", "COLOR")


# ---------------------------------------------------------------------------
# Scene dump (outside render(): the scene's own frame_set, frame restored)
# ---------------------------------------------------------------------------

def scene_frame_setter(scene):
    """frame_set for use outside render(): scene.frame_set (the frame is restored by the sampler)."""
    def frame_set(frame, subframe=0.0):
        scene.frame_set(int(frame), subframe=float(subframe))
    return frame_set


def dump_scene(scene, depsgraph, path, report=None):
    """Export the current frame and write it in the renderer's dump format; returns a summary."""
    ex = export_frame(depsgraph, scene_frame_setter(scene), report=report)
    stbvh = import_stbvh()
    try:
        render_dump = importlib.import_module(stbvh.__name__ + ".render_dump")
    except ImportError as e:
        raise RenderError("This build of stbvh has no scene dump support (%s)" % e) from e
    ex.settings.update(_settings(scene, depsgraph.view_layer))
    camera, materials, lights, settings = export.renderer_inputs(ex)
    geoms = []
    for g in ex.geometries:
        d = {"type": g["type"], "indices": g["triangles"], "materials": g["materials"],
             "time_range": g["time_range"], "name": g["name"], "radii": g["radii"],
             "visibility": g.get("visibility")}
        if "instance" in g:  # object space plus the transform samples, as the render builds it
            p = ex.prototypes[g["instance"]["prototype"]]
            d.update(positions=p["positions"], normals=p["normals"], uvs=p.get("uvs"),
                     transforms=g["instance"]["matrices"])
        else:
            d.update(positions=g["positions"], normals=g.get("normals"), uvs=g.get("uvs"))
        geoms.append(d)
    s = scene.stbvh
    render_dump.save_dump(path, geoms, camera, materials, lights, settings,
                          build={"method": s.bvh_method, "width": int(s.bvh_width)})
    return steps_summary(ex)
