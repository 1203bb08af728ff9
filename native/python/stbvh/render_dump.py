"""Scene dumps: the arrays the Blender add-on hands to stbvh, saved as one ``.npz``, and a tool
that renders such a dump without Blender.

    python3 -m stbvh.render_dump scene.npz out.exr [--samples N] [--threads T] [--seed S]
                                 [--method stbvh|per_segment|brute] [--width 4|8] [--aovs]

The output format follows the extension (.exr linear float, .png sRGB 8-bit). With ``--aovs`` the
depth/normal/albedo passes are written next to it as ``<out>.depth.exr`` etc.

Dump layout (``numpy.savez_compressed``; every key a plain array, no pickles)
--------------------------------------------------------------------------
``format``                 str ``"stbvh-dump/1"``
``geometry_count``         int G
for each geometry i in 0..G-1:
``geom{i}_type``           str ``"triangles"`` | ``"curves"``
``geom{i}_positions``      float32 [steps, V, 3] world-space positions, steps equidistant over the time range
``geom{i}_indices``        int32 [P, 3] triangles | [P, 2] curve segments
``geom{i}_time_range``     float32 [2] (t_begin, t_end) within [0, 1]
``geom{i}_materials``      int32 [P] material index per primitive (optional; default 0)
``geom{i}_radii``          float32 [V] or [steps, V] (curves only)
``geom{i}_normals``        float32 [P, 3, 3] or [steps, P, 3, 3] corner shading normals (optional, triangles)
``geom{i}_visibility``     int: ray kinds that see it, stbvh.VISIBLE_* bits (optional; default all)
``geom{i}_uvs``            float32 [P, 3, 2] corner UVs (optional, triangles)
``geom{i}_name``           str (optional, informational)
``geom{i}_transforms``     float32 [M, 4, 4] (optional): the geometry is an instance (``Scene.add_instance``) of
                           its own triangles, whose ``positions`` [steps, V, 3], ``normals`` and ``uvs`` are then object space
``camera_json``            str: JSON of the camera dict of ``stbvh.rendering`` without "transforms"
``camera_transforms``      float32 [steps, 4, 4] camera-to-world
``materials_base_color``   float32 [M, 3]
``materials_closures_json`` (optional) JSON of ``materials["closures"]``
``materials_textures_json`` (optional) JSON of ``materials["textures"]`` (image paths: the dump refers to the
                           files, it does not hold them; packed images live in temporary files of the render)
``materials_emission``     float32 [M, 3]
``lights_json``            str: JSON list of light dicts (``stbvh.rendering`` formats; arrays as lists)
``settings_json``          str: JSON of the settings dict (``shutter_curve`` as a list or null)
``build_json``             str: JSON of ``Scene.build`` keywords, e.g. {"method": "stbvh", "width": 8} (optional)

``save_dump`` / ``load_dump`` below are the one definition both sides use.
"""

import argparse
import json
import os
import sys
import time

import numpy as np

FORMAT = "stbvh-dump/1"


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def save_dump(path, geometries, camera, materials, lights, settings, build=None):
    """Write a dump.

    geometries: list of dicts {"type": "triangles"|"curves", "positions": [steps, V, 3] (or [V, 3]),
    "indices": [P, 3|2], "time_range": (t0, t1) (default (0, 1)), "materials": [P] (optional),
    "radii": [V] | [steps, V] (curves), "normals": [P, 3, 3] | [steps, P, 3, 3] (optional), "visibility": int
    (optional), "uvs": [P, 3, 2]
    (optional), "name": str (optional)}.
    camera, materials, lights, settings: the dicts of ``stbvh.render``. build: Scene.build kwargs.
    """
    data = {"format": np.array(FORMAT), "geometry_count": np.array(len(geometries), np.int64)}
    for i, g in enumerate(geometries):
        typ = g.get("type", "triangles")
        if typ not in ("triangles", "curves"):
            raise ValueError(f"geometries[{i}]['type'] must be 'triangles' or 'curves', got {typ!r}")
        pos = np.asarray(g["positions"], np.float32)
        if pos.ndim == 2:
            pos = pos[None]
        data[f"geom{i}_type"] = np.array(typ)
        data[f"geom{i}_positions"] = pos
        data[f"geom{i}_indices"] = np.asarray(g["indices"], np.int32)
        data[f"geom{i}_time_range"] = np.asarray(g.get("time_range", (0.0, 1.0)), np.float32)
        if g.get("materials") is not None:
            data[f"geom{i}_materials"] = np.asarray(g["materials"], np.int32)
        if typ == "curves":
            data[f"geom{i}_radii"] = np.asarray(g["radii"], np.float32)
        if g.get("normals") is not None:
            data[f"geom{i}_normals"] = np.asarray(g["normals"], np.float32)
        if g.get("visibility") is not None:
            data[f"geom{i}_visibility"] = np.array(int(g["visibility"]), np.int64)
        if g.get("uvs") is not None:
            data[f"geom{i}_uvs"] = np.asarray(g["uvs"], np.float32)
        if g.get("name") is not None:
            data[f"geom{i}_name"] = np.array(str(g["name"]))
        if g.get("transforms") is not None:
            data[f"geom{i}_transforms"] = np.asarray(g["transforms"], np.float32)
    cam = {k: v for k, v in camera.items() if k != "transforms"}
    data["camera_json"] = np.array(json.dumps(_jsonable(cam)))
    t = np.asarray(camera["transforms"], np.float32)
    data["camera_transforms"] = t[None] if t.ndim == 2 else t
    materials = materials or {}
    base = np.asarray(materials.get("base_color", [[0.8, 0.8, 0.8]]), np.float32).reshape(-1, 3)
    em = materials.get("emission")
    data["materials_base_color"] = base
    data["materials_emission"] = (np.zeros_like(base) if em is None else np.asarray(em, np.float32).reshape(-1, 3))
    if materials.get("closures") is not None:
        data["materials_closures_json"] = np.array(json.dumps(_jsonable(list(materials["closures"]))))
    if materials.get("textures"):
        data["materials_textures_json"] = np.array(json.dumps(_jsonable(list(materials["textures"]))))
    data["lights_json"] = np.array(json.dumps(_jsonable(list(lights or []))))
    data["settings_json"] = np.array(json.dumps(_jsonable(dict(settings or {}))))
    data["build_json"] = np.array(json.dumps(_jsonable(dict(build or {}))))
    np.savez_compressed(path, **data)


def load_dump(path):
    """Read a dump; returns dict {"geometries": [...], "camera", "materials", "lights", "settings", "build"}
    in the same formats ``save_dump`` takes. A malformed file raises ValueError (``dump_check``)."""
    from .dump_check import check_archive, load_json

    check_archive(path)
    with np.load(path, allow_pickle=False) as z:
        fmt = str(z["format"]) if "format" in z else None
        if fmt != FORMAT:
            raise ValueError(f"{path}: not an stbvh dump (format {fmt!r}, expected {FORMAT!r})")
        geoms = []
        for i in range(int(z["geometry_count"])):
            g = {
                "type": str(z[f"geom{i}_type"]),
                "positions": z[f"geom{i}_positions"],
                "indices": z[f"geom{i}_indices"],
                "time_range": tuple(float(x) for x in z[f"geom{i}_time_range"]),
                "materials": z[f"geom{i}_materials"] if f"geom{i}_materials" in z else None,
            }
            if g["type"] == "curves":
                g["radii"] = z[f"geom{i}_radii"]
            if f"geom{i}_normals" in z:
                g["normals"] = z[f"geom{i}_normals"]
            if f"geom{i}_visibility" in z:
                g["visibility"] = int(z[f"geom{i}_visibility"])
            if f"geom{i}_uvs" in z:
                g["uvs"] = z[f"geom{i}_uvs"]
            if f"geom{i}_name" in z:
                g["name"] = str(z[f"geom{i}_name"])
            if f"geom{i}_transforms" in z:
                g["transforms"] = z[f"geom{i}_transforms"]
            geoms.append(g)
        camera = load_json(z, "camera_json", dict)
        camera["transforms"] = z["camera_transforms"]
        materials = {"base_color": z["materials_base_color"], "emission": z["materials_emission"]}
        if "materials_closures_json" in z:
            materials["closures"] = load_json(z, "materials_closures_json", list)
        if "materials_textures_json" in z:
            materials["textures"] = load_json(z, "materials_textures_json", list)
        lights = load_json(z, "lights_json", list)
        settings = load_json(z, "settings_json", dict)
        build = load_json(z, "build_json", dict) if "build_json" in z else {}
    return {"geometries": geoms, "camera": camera, "materials": materials, "lights": lights,
            "settings": settings, "build": build}


def build_scene(dump, **build_overrides):
    """Make an stbvh.Scene from a loaded dump and build it; returns the Accel."""
    import stbvh

    scene = stbvh.Scene()
    kw = dict(dump.get("build") or {})
    kw.update({k: v for k, v in build_overrides.items() if v is not None})
    for i, g in enumerate(dump["geometries"]):
        tr = tuple(g.get("time_range", (0.0, 1.0)))
        vis = g.get("visibility", stbvh.VISIBLE_ALL)
        if g.get("transforms") is not None:  # an instance: its object-space mesh as its own prototype
            proto = stbvh.Scene()
            if g.get("type", "triangles") == "curves":  # e.g. particle hair on a moving emitter
                proto.add_curves(g["positions"], g["indices"], g["radii"], materials=g.get("materials"),
                                 visibility=vis)
            else:
                proto.add_triangles(g["positions"], g["indices"], materials=g.get("materials"),
                                    normals=g.get("normals"), visibility=vis, uvs=g.get("uvs"))
            scene.add_instance(_build(proto, kw), g["transforms"], time_range=tr)
        elif g.get("type", "triangles") == "triangles":
            scene.add_triangles(g["positions"], g["indices"], time_range=tr, materials=g.get("materials"), visibility=vis)
        else:
            scene.add_curves(g["positions"], g["indices"], g["radii"], time_range=tr, materials=g.get("materials"),
                             visibility=vis)
    return _build(scene, kw)


def _build(scene, kw):
    try:
        return scene.build(**kw)
    except TypeError as e:  # a wrong type in build_json (pybind11's argument check)
        raise ValueError(f"build settings {kw!r} do not fit Scene.build: {str(e).splitlines()[0]}") from None


def dump_uvs(dump):
    """The `uvs` argument of stbvh.render for a loaded dump (None if no geometry has UVs)."""
    u = {i: g["uvs"] for i, g in enumerate(dump["geometries"])
         if g.get("uvs") is not None and g.get("transforms") is None}  # instances carry their own
    return u or None


def dump_normals(dump):
    """The `normals` argument of stbvh.render for a loaded dump (None if no geometry has normals)."""
    n = {i: g["normals"] for i, g in enumerate(dump["geometries"])
         if g.get("normals") is not None and g.get("transforms") is None}  # instances carry their own
    return n or None


def main(argv=None):
    import stbvh

    ap = argparse.ArgumentParser(prog="python3 -m stbvh.render_dump", description="Render an stbvh scene dump.")
    ap.add_argument("dump", help="scene .npz written by stbvh.render_dump.save_dump")
    ap.add_argument("out", help="output image (.exr linear float, .png sRGB)")
    ap.add_argument("--samples", type=int, help="override settings['samples']")
    ap.add_argument("--threads", type=int, help="override settings['threads']")
    ap.add_argument("--seed", type=int, help="override settings['seed']")
    ap.add_argument("--method", help="BVH method override: stbvh | per_segment | brute")
    ap.add_argument("--width", type=int, help="BVH width override: 4 | 8")
    ap.add_argument("--aovs", action="store_true", help="also write depth/normal/albedo EXRs")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    try:
        dump = load_dump(a.dump)
        t0 = time.perf_counter()
        accel = build_scene(dump, method=a.method, width=a.width)
        t_build = time.perf_counter() - t0
        settings = dict(dump["settings"])
        for key in ("samples", "threads", "seed"):
            if getattr(a, key) is not None:
                settings[key] = getattr(a, key)
        if a.aovs:
            settings["aovs"] = True
        last = [time.perf_counter()]

        def progress(fraction, _image):
            now = time.perf_counter()
            if not a.quiet and now - last[0] > 1.0:
                print(f"  {100 * fraction:5.1f}%", file=sys.stderr, flush=True)
                last[0] = now
            return True

        out = stbvh.rendering.render_full(accel, dump["camera"], dump["materials"], dump["lights"], settings,
                                          progress=progress, normals=dump_normals(dump),
                                          uvs=dump_uvs(dump))
        stbvh.write_image(a.out, out["combined"])
        if settings.get("aovs"):
            base, _ = os.path.splitext(a.out)
            for k in ("depth", "normal", "albedo"):
                stbvh.write_image(f"{base}.{k}.exr", out[k])
        st = out["stats"]
        if not a.quiet:
            h, w = out["combined"].shape[:2]
            print(f"{a.out}: {w}x{h}, {st['samples']} spp, build {t_build:.3f} s, render {st['seconds']:.3f} s, "
                  f"{st['mrays_per_second']:.2f} Mrays/s, {w * h * st['samples'] / max(st['seconds'], 1e-9) / 1e6:.3f} "
                  f"Msamples/s")
    except (ValueError, OSError, RuntimeError, KeyError) as e:
        print(f"render_dump: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
