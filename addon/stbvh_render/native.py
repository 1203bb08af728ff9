"""The exported scene -> the native ``stbvh`` scene and the renderer's arguments.

The only module of the add-on that imports ``stbvh`` (:func:`import_stbvh`). :func:`renderer_inputs` is
the one function that knows the dict layout ``stbvh.render`` takes (native/python/stbvh/rendering.py);
:func:`build_accel` builds the STBVH of an :class:`sync.scene.ExportedScene`.
"""

import math
import os

import numpy as np

from . import errors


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
        raise errors.RenderError("The STBVH native module is not installed or does not load (stbvh on sys.path: %s; "
                          "bundled copy: %s). Build the project (make build) or install the add-on zip."
                          % (on_path, e)) from e


def write_exr(path, pixels):
    """Write float pixels [h, w, c] to an EXR file (the material sync's writer for packed and generated
    images)."""
    import_stbvh().write_image(path, pixels)


def memory_limit_bytes(percent):
    """Scene.build's memory_limit for a share of physical memory (0 % = no limit)."""
    if percent <= 0:
        return 0
    return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") * percent / 100)


def build_requests(stbvh, ex, prototype_accels=None, release=False):
    """The builds an exported scene needs, as a generator of two batches: it yields a list of (native
    ``stbvh.Scene``, primitives) and is sent the list of their built Accels, first for every prototype not
    built yet (skipped when there is none), then for the top level (a list of one); its return value is the
    top-level Accel.

    ``prototype_accels``: a list with one entry per ``ex.prototypes`` (None or the prototype's built Accel),
    reused and filled in place: only the prototypes not built yet are requested. A second run with the same
    list and new instance matrices requests only the top level of the two-level STBVH (the viewport's
    transform edits). :func:`build_accel` builds each request here; the viewport builds each batch on a
    native thread (``stbvh.build_batch_async``) and sends its result between redraws.

    ``release`` (a final render, which does not build ``ex`` again): the arrays of ``ex`` that the native scene
    holds its own copies of are dropped as soon as it has them, so they are not held twice (issue 21): the
    sampled tracks kept by instances for a world-space bake (before the first build), each prototype's
    positions, corner normals, UVs, attributes and radii, and the baked geometries' positions. What the
    render still reads stays: the baked geometries' corner normals, UVs and attributes (:func:`corner_normals`,
    :func:`corner_uvs`, :func:`corner_attributes`), triangles, materials and instance matrices."""
    prototypes = prototype_accels if prototype_accels is not None else [None] * len(ex.prototypes)
    if len(prototypes) != len(ex.prototypes):
        raise ValueError("prototype_accels has %d entries for %d prototypes" % (len(prototypes), len(ex.prototypes)))
    if release:
        for g in ex.geometries:
            if "instance" in g:
                g.release_track()
    geoms = ex.geometries
    needed = []  # the prototypes not built yet, in the order of their first instance (each built once)
    for g in geoms:
        pid = g["instance"]["prototype"] if "instance" in g else None
        if pid is not None and prototypes[pid] is None and pid not in needed:
            needed.append(pid)
    batch = []
    for pid in needed:
        p = ex.prototypes[pid]
        ps = stbvh.Scene()
        if p.get("type") == "curves":
            ps.add_curves(p["positions"], p["triangles"], p["radii"], materials=p["materials"],
                          visibility=p.get("visibility", stbvh.VISIBLE_ALL))
        else:
            ps.add_triangles(p["positions"], p["triangles"], materials=p["materials"],
                             normals=p["normals"], uvs=p.get("uvs"), attributes=p.get("attributes"),
                             visibility=p.get("visibility", stbvh.VISIBLE_ALL))
        batch.append((ps, len(p["triangles"])))
        if release:
            _release_prototype(p)
    if batch:
        for pid, accel in zip(needed, (yield batch)):
            prototypes[pid] = accel
    sc = stbvh.Scene()
    i = 0
    while i < len(geoms):
        g = geoms[i]
        i += 1
        inst = g.get("instance")
        if inst is not None:
            pid = inst["prototype"]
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
        if release and inst is None:
            g["positions"] = None
    (top,) = yield [(sc, len(geoms))]
    return top


def build_accel(stbvh, ex, method="stbvh", width=8, threads=0, progress=None, memory_limit=None,
                prototype_accels=None, release=False):
    """The native scene of an ExportedScene, built here (:func:`build_requests`, each request in turn);
    ``progress(fraction)`` returning False cancels (raises ``stbvh.Cancelled``); ``memory_limit`` as
    Scene.build's (None = its default); ``prototype_accels`` and ``release`` as :func:`build_requests`'."""
    kw = {} if memory_limit is None else {"memory_limit": memory_limit}
    prototypes = prototype_accels if prototype_accels is not None else [None] * len(ex.prototypes)
    # Progress over all builds, weighted by primitives: the prototypes first, then the top level.
    total = max(1, sum(len(p["triangles"]) for p, a in zip(ex.prototypes, prototypes) if a is None)
                + len(ex.geometries))
    done = 0
    steps = build_requests(stbvh, ex, prototypes, release=release)
    accels = None
    try:
        while True:
            batch = steps.send(accels)
            accels = []
            for scene, size in batch:
                part = None
                if progress is not None:
                    def part(f, base=done, size=size):
                        return progress(min(1.0, (base + float(f) * size) / total))
                accels.append(scene.build(method=method, width=width, threads=threads, progress=part, **kw))
                done += size
    except StopIteration as stop:
        return stop.value


#: What the native scene copies of a prototype (Scene.add_triangles / add_curves of its own scene).
_PROTOTYPE_COPIED = ("positions", "normals", "uvs", "attributes", "radii")


def _release_prototype(p):
    """Drop a prototype's arrays that its native scene copied (_PROTOTYPE_COPIED; build_requests' release)."""
    for key in _PROTOTYPE_COPIED:
        if key in p:
            p[key] = None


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
        for key in ("convention", "normalize", "sphere"):  # Cycles' light model (3.4 or 4.x)
            if key in la:
                d[key] = la[key]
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
        "adaptive_threshold": float(s.get("adaptive_threshold", 0.0)),
        "adaptive_min_samples": int(s.get("adaptive_min_samples", 0)),
        "adaptive_bright_linear": bool(s.get("adaptive_bright_linear", False)),
        "time_limit": float(s.get("time_limit", 0.0)),
        "threads": int(s.get("threads", 0)), "max_bounces": int(s.get("max_bounces", 4)),
        **{k: int(s[k]) for k in ("diffuse_bounces", "glossy_bounces", "transmission_bounces",
                                  "transparent_bounces") if k in s},
        # Cycles' Light Paths regularisation (sync.scene.LIGHT_PATHS)
        **{k: float(s[k]) for k in ("filter_glossy", "light_threshold", "clamp_direct", "clamp_indirect") if k in s},
        **{k: bool(s[k]) for k in ("caustics_reflective", "caustics_refractive") if k in s},
        "filter": s.get("filter", "blackman_harris"), "filter_width": float(s.get("filter_width", 1.5)),
        "shutter_curve": s.get("shutter_curve"),
        "film_transparent": bool(s.get("film_transparent", False)),
        "tilt_diffuse_normals": bool(s.get("tilt_diffuse_normals", True)),
        "microfacet_bump_shadowing": bool(s.get("microfacet_bump_shadowing", False)),
        "shadow_terminator_geometry_offset": float(s.get("shadow_terminator_geometry_offset", 0.0)),
        "aovs": bool(s.get("aovs", False)),
        "denoising_features": bool(s.get("denoising_features", False)),
        "texture_differentials": bool(s.get("texture_differentials", True)),
        "pass_seconds": float(s.get("pass_seconds", 0.25)),
        "rolling_shutter": s.get("rolling_shutter", "NONE"),
        "rolling_shutter_duration": float(s.get("rolling_shutter_duration", 0.1)),
    }
    return camera, materials, lights, settings
