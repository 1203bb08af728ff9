"""Runs inside a real Blender window (under Xvfb, started by test_viewport_edits.py or by hand), never in -b.

    blender --factory-startup start.blend --python viewport_edit_tour.py -- OUT_DIR ENGINE [slow]

Times the Rendered viewport of a 100k+ triangle scene of many objects (single-user copies of the shared glTF
models CesiumMan, CesiumMilkTruck and RobotExpressive on a grid, over a floor, a sun and a blue world), for
ENGINE STBVH or CYCLES, as an artist sees it: a watcher thread grabs probe patches of the screen
(ImageMagick ``import``) and records when one first shows the change.

- ``first_image``: seconds from switching to Rendered until the world's blue shows at a background probe;
- ``transform``: from moving one copy onto a background probe until the probe is no longer blue;
- ``material``: from turning the floor's material green until a floor probe is green;
- ``settled``: from the first image until a floor probe stops changing (:data:`SETTLE_GRABS` grabs alike), the
  engine's Viewport Samples (:data:`VIEW_SAMPLES`, both engines) done: samples per second in the viewport.

``slow`` (STBVH only) sets ``viewport.FAST_EDITS = False``: every edit syncs the whole scene (the "before").
Also records STBVH's own counts (full exports, edits, build seconds of the thread after each edit), the RSS
and screenshots. Writes OUT_DIR/edit_tour_ENGINE[_slow].json.
"""

import json
import os
import re
import subprocess
import sys
import threading
import time
import traceback

import bpy
import mathutils
import numpy as np

ARGS = sys.argv[sys.argv.index("--") + 1:]
OUT, ENGINE = ARGS[0], ARGS[1]
SLOW = "slow" in ARGS[2:]
TAG = ENGINE.lower() + ("_slow" if SLOW else "")
RESULT = {"engine": ENGINE, "slow": SLOW, "errors": [], "events": {}}
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "blend_scenes"))
import shared_scenes  # noqa: E402
sys.path.insert(0, HERE)
import tour_lib  # noqa: E402
from tour_lib import rss_mb, view3d  # noqa: E402

MODELS = ("CesiumMan.glb", "CesiumMilkTruck.glb", "RobotExpressive.glb")
COPIES = 12
PROBE = 6  # half size of the probe patch in pixels
#: Viewport samples of both engines (the ``settled`` event times them).
VIEW_SAMPLES = 64
RESULT["view_samples"] = VIEW_SAMPLES
#: Consecutive probe grabs alike that say the viewport has stopped refining.
SETTLE_GRABS = 4
#: Probes as fractions of the region: the background (sky above the grid) and the floor in front.
SKY, FLOOR = (0.5, 0.9), (0.5, 0.12)


def shot(name):
    tour_lib.screenshot(os.path.join(OUT, "%s_%s.png" % (TAG, name)))


def build_scene():
    for name in ("bool", "int", "float", "object"):
        if not hasattr(np, name):
            setattr(np, name, {"bool": bool, "int": int, "float": float, "object": object}[name])
    sc = bpy.context.scene
    for ob in list(bpy.data.objects):
        if ob.type != "CAMERA":
            bpy.data.objects.remove(ob)
    sources = []
    for model in MODELS:
        path = shared_scenes.model_path(model)
        if path is None:
            raise RuntimeError("model %s not found in %s" % (model, shared_scenes.scenes_dir()))
        before = set(bpy.data.objects)
        bpy.ops.import_scene.gltf(filepath=path)
        new = [o for o in bpy.data.objects if o not in before]
        for o in new:
            o.animation_data_clear()
            for m in [m for m in getattr(o, "modifiers", []) if m.type == "ARMATURE"]:
                o.modifiers.remove(m)
        meshes = [o for o in new if o.type == "MESH"]
        for o in meshes:  # unparent, keeping the world placement
            mw = o.matrix_world.copy()
            o.parent = None
            o.matrix_world = mw
        for o in new:
            if o.type != "MESH":
                bpy.data.objects.remove(o)
        sources.append(meshes)
    coll = sc.collection
    tris = 0
    k = 0
    for copy in range(COPIES):
        for j, meshes in enumerate(sources):
            x, y = (k % 6) * 3.0 - 7.5, (k // 6) * 3.0
            k += 1
            for o in meshes:
                c = o.copy()
                c.data = o.data.copy()  # single-user: a distinct mesh (prototype) per copy
                c.data.transform(mathutils.Matrix.Scale(1.0 + 1e-4 * (copy + 1), 4))  # (not deduplicated)
                c.location = (c.location[0] + x, c.location[1] + y, c.location[2])
                coll.objects.link(c)
                c.data.calc_loop_triangles()
                tris += len(c.data.loop_triangles)
    for meshes in sources:
        for o in meshes:
            bpy.data.objects.remove(o)
    bpy.ops.mesh.primitive_plane_add(size=60.0, location=(0, 8, 0))
    floor = bpy.context.object
    floor.name = "Floor"
    grey = bpy.data.materials.new("FloorMat")
    grey.use_nodes = True
    grey.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1.0)
    floor.data.materials.append(grey)
    bpy.ops.object.light_add(type="SUN", location=(0, 0, 10))
    bpy.context.object.data.energy = 3.0
    bpy.context.object.rotation_euler = (0.6, 0.2, 0.0)
    if sc.world is None:
        sc.world = bpy.data.worlds.new("World")
    sc.world.use_nodes = False
    sc.world.color = (0.02, 0.05, 0.8)
    cam = sc.camera
    cam.location = (0.0, -14.0, 6.0)
    cam.rotation_euler = (1.25, 0.0, 0.0)
    sc.render.resolution_x, sc.render.resolution_y = 960, 540
    sc.view_settings.view_transform = "Standard"  # the probes compare display colours
    sc.render.engine = ENGINE if ENGINE != "CYCLES" else "CYCLES"
    if ENGINE == "STBVH":
        sc.stbvh.viewport_samples = VIEW_SAMPLES
        from stbvh_render import viewport
        viewport.FAST_EDITS = not SLOW
    else:
        sc.cycles.device = "CPU"
        sc.cycles.preview_samples = VIEW_SAMPLES
    area, region, space = view3d()
    space.region_3d.view_perspective = "CAMERA"
    space.shading.type = "SOLID"
    space.overlay.show_overlays = False
    space.show_gizmo = False
    RESULT["triangles"] = tris
    RESULT["objects"] = len([o for o in sc.objects if o.type == "MESH"])
    RESULT["rss_solid_mb"] = rss_mb()


# -- the probe ---------------------------------------------------------------------------------------------

WATCH = {}  # name -> (t0, screen point, predicate(rgb)): the first grab where it holds records time - t0


def _screen_point(where):
    """Screen coordinates (top-down rows) of a region fraction."""
    area, region, space = view3d()
    win_h = bpy.context.window.height
    x = region.x + int(where[0] * region.width)
    y = win_h - (region.y + int(where[1] * region.height))
    return x, y


def grab(point):
    """Mean RGB (0..1) of the probe patch on the screen (ImageMagick ``import``, a PPM on stdout)."""
    x, y = point
    crop = "%dx%d+%d+%d" % (2 * PROBE, 2 * PROBE, x - PROBE, y - PROBE)
    out = subprocess.run(["import", "-window", "root", "-crop", crop, "-depth", "8", "ppm:-"], capture_output=True,
                         timeout=30).stdout
    m = re.match(rb"P6\s+(\d+)\s+(\d+)\s+(\d+)\s", out)  # P6 W H MAX, one whitespace, the data
    w, h, mx = int(m.group(1)), int(m.group(2)), int(m.group(3))
    data = np.frombuffer(out[m.end():m.end() + w * h * 3], np.uint8).reshape(-1, 3)
    return data.mean(0) / float(mx)


def watcher():
    """A thread: grabs the probes of the WATCH entries (screen points fixed when the entry was made) and
    records the first time each predicate holds. Never touches Blender data."""
    while not DONE.is_set():
        for name, (t0, point, pred) in list(WATCH.items()):
            try:
                rgb = grab(point)
            except Exception:  # noqa: BLE001
                RESULT["errors"].append(traceback.format_exc())
                continue
            now = time.perf_counter()
            if pred(rgb):
                RESULT["events"][name] = {"seconds": now - t0, "rgb": [float(c) for c in rgb]}
                WATCH.pop(name, None)
        time.sleep(0.05)


def cleared(rgb):
    """The region's clear colour (the theme's 3D view background, about 0.161 grey): what a screenshot taken
    while llvmpipe is still drawing the region shows where the image is not drawn yet."""
    return max(abs(c - 0.1615) for c in rgb) < 0.012


def blue(rgb):
    return rgb[2] > 0.25 and rgb[2] > 2.0 * rgb[0] + 0.05 and rgb[2] > 1.5 * rgb[1] + 0.05


def stbvh_state():
    if ENGINE != "STBVH":
        return None
    from stbvh_render import viewport
    out = []
    for s in viewport._STATES:
        t = s.thread
        out.append({"syncs": s.syncs, "edits": dict(s.edits), "last_sync": s.last_sync, "error": s.error,
                    "started_at": s.started_at,
                    "build_seconds": None if t is None else t.build_seconds,
                    "thread_first_image": None if t is None else t.first_image_seconds,
                    "samples": None if t is None else t.samples,
                    "denoised": None if t is None else t.denoised,
                    "denoise_seconds": None if t is None else t.denoise_seconds})
    return out


def rendered():
    area, region, space = view3d()
    RESULT["rendered_at"] = time.perf_counter()
    WATCH["first_image"] = (RESULT["rendered_at"], _screen_point(SKY), blue)
    space.shading.type = "RENDERED"


def settled_watch():
    """Arms ``settled``: the floor probe alike over SETTLE_GRABS grabs (the viewport's samples done), timed
    from the first image's switch to Rendered."""
    seen = []

    def alike(rgb):
        seen.append(tuple(float(c) for c in rgb))
        return len(seen) >= SETTLE_GRABS and len(set(seen[-SETTLE_GRABS:])) == 1
    WATCH["settled"] = (RESULT["rendered_at"], _screen_point(FLOOR), alike)


def before_transform():
    RESULT["state_before_transform"] = stbvh_state()
    RESULT["rss_rendered_mb"] = rss_mb()
    shot("before_edit")


def move():
    """Move the largest copy (a truck body), scaled up, so that its bounding box centre lands on the sky probe."""
    import mathutils
    sc = bpy.context.scene
    ob = max((o for o in sc.objects if o.type == "MESH" and o.name != "Floor"),
             key=lambda o: o.dimensions[0] * o.dimensions[1] * o.dimensions[2])
    RESULT["moved"] = ob.name
    area, region, space = view3d()
    from bpy_extras import view3d_utils
    target = view3d_utils.region_2d_to_location_3d(region, space.region_3d,
                                                   (SKY[0] * region.width, SKY[1] * region.height),
                                                   (0.0, 40.0, 4.0))
    centre = sum((mathutils.Vector(c) for c in ob.bound_box), mathutils.Vector()) / 8.0
    m3 = ob.matrix_world.to_3x3() * 4.0  # (unparented: matrix_world is its own) after the scale below
    RESULT["transform_at"] = time.perf_counter()
    WATCH["transform"] = (RESULT["transform_at"], _screen_point(SKY), lambda rgb: not blue(rgb) and not cleared(rgb))
    ob.scale = ob.scale * 4.0
    ob.location = target - m3 @ centre


def after_transform():
    RESULT["state_after_transform"] = stbvh_state()
    shot("after_transform")


def recolour():
    def green(rgb):
        return rgb[1] > 0.2 and rgb[1] > 2.0 * rgb[0] + 0.05 and rgb[1] > 2.0 * rgb[2] + 0.05
    RESULT["material_at"] = time.perf_counter()
    WATCH["material"] = (RESULT["material_at"], _screen_point(FLOOR), green)
    bpy.data.materials["FloorMat"].node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = \
        (0.0, 0.8, 0.0, 1.0)


def after_material():
    RESULT["state_after_material"] = stbvh_state()
    RESULT["rss_end_mb"] = rss_mb()
    shot("after_material")


def finish():
    DONE.set()
    RESULT["pending"] = sorted(WATCH)
    with open(os.path.join(OUT, "edit_tour_%s.json" % TAG), "w") as f:
        json.dump(RESULT, f, indent=1)
    bpy.ops.wm.quit_blender()
    return None


def guarded(f):
    def run():
        try:
            f()
        except Exception:  # noqa: BLE001 - recorded, the test fails on it
            RESULT["errors"].append(traceback.format_exc())
    return run


if ENGINE == "STBVH":
    bpy.ops.preferences.addon_enable(module="stbvh_render")
DONE = threading.Event()
threading.Thread(target=watcher, daemon=True).start()
# (step, then wait until this WATCH entry fired (None: a fixed delay), at most seconds)
plan = [(guarded(build_scene), None, 3.0), (guarded(rendered), "first_image", 120.0),
        (guarded(settled_watch), "settled", 300.0), (guarded(before_transform), None, 0.5),
        (guarded(move), "transform", 120.0), (guarded(after_transform), None, 4.0),
        (guarded(recolour), "material", 120.0), (guarded(after_material), None, 1.0), (finish, None, 0.0)]
_wait = {"name": None, "until": 0.0}


def runner():
    if _wait["name"] is not None and _wait["name"] in WATCH and time.perf_counter() < _wait["until"]:
        return 0.1
    if time.perf_counter() < _wait.get("delay_until", 0.0):
        return 0.1
    if not plan:
        return None
    step, name, limit = plan.pop(0)
    step()
    for a in bpy.context.screen.areas:
        a.tag_redraw()
    _wait["name"] = name
    _wait["until"] = time.perf_counter() + limit
    _wait["delay_until"] = time.perf_counter() + (limit if name is None else 0.0)
    return 0.1


bpy.app.timers.register(runner, first_interval=2.0)
