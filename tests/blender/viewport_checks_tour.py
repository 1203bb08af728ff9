"""Runs inside a real Blender window (under Xvfb, started by test_viewport_window.py), never in -b.

    blender --factory-startup start.blend --python viewport_checks_tour.py -- OUT_DIR

The Rendered viewport's edits, render border and an edit storm, on a floor, a cube and a sphere under a sun and
a grey world, in camera view with STBVH (Viewport Denoise off: the border check compares pixels):

1. **transform**: the cube moved; after one redraw the render thread is a new one, no full export happened
   (``syncs`` unchanged, ``edits["transform"]`` + 1) and the thread rebuilt only the top level;
2. **border**: a render border in the camera frame; the viewport image over the border's rectangle and an
   F12 render with the same border (saved with ``save_render``) are written as PNGs for the test to compare;
3. **storm**: the file closed and the scene built again (the home file's first load paid), now with Viewport
   Denoise on (OIDN on the render sessions' native threads, each restart stopping the last one, often while
   OIDN runs), then 200 random edits while it renders (move, add, delete objects, material values, undo),
   then the file closed (``wm.read_homefile``); the RSS before the storm (rendering, once the first denoised
   image is there) and after the close, and the denoised images made before the storm.

Writes OUT_DIR/checks.json and screenshots.
"""

import json
import os
import random
import sys
import threading
import time
import traceback

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import tour_lib  # noqa: E402
from tour_lib import redraw, rss_mb, states, view3d  # noqa: E402

OUT = sys.argv[sys.argv.index("--") + 1]
RESULT = {"errors": [], "storm": {"kinds": {}}}
BORDER = (0.3, 0.2, 0.75, 0.7)  # min x, min y, max x, max y of the camera frame


def shot(name):
    return tour_lib.screenshot(os.path.join(OUT, name + ".png"))


def material(name, color):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    m.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = color + (1.0,)
    return m


def build_scene():
    sc = bpy.context.scene
    for ob in list(bpy.data.objects):
        if ob.type != "CAMERA":
            bpy.data.objects.remove(ob)
    cam = sc.camera
    cam.location = (0.0, -7.0, 3.5)
    cam.rotation_euler = (1.15, 0.0, 0.0)
    bpy.ops.mesh.primitive_plane_add(size=20.0)
    bpy.context.object.name = "Floor"
    bpy.context.object.data.materials.append(material("Grey", (0.6, 0.6, 0.6)))
    bpy.ops.mesh.primitive_cube_add(size=1.5, location=(-1.2, 0.0, 0.75))
    bpy.context.object.name = "Cube"
    bpy.context.object.data.materials.append(material("Red", (0.8, 0.1, 0.05)))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8, location=(1.3, 0.5, 0.8))
    bpy.context.object.name = "Sphere"
    bpy.context.object.data.materials.append(material("Blue", (0.1, 0.2, 0.8)))
    bpy.ops.object.light_add(type="SUN", rotation=(0.5, 0.3, 0.0))
    bpy.context.object.data.energy = 3.0
    if sc.world is None:
        sc.world = bpy.data.worlds.new("World")
    sc.world.use_nodes = False
    sc.world.color = (0.15, 0.15, 0.15)
    sc.render.resolution_x, sc.render.resolution_y = 320, 180
    sc.render.engine = "STBVH"
    sc.stbvh.viewport_samples = 64
    sc.stbvh.samples = 64
    sc.stbvh.use_denoising = False
    sc.stbvh.use_preview_denoising = False
    sc.view_settings.view_transform = "Standard"
    area, region, space = view3d()
    space.region_3d.view_perspective = "CAMERA"
    space.overlay.show_overlays = False
    space.show_gizmo = False
    space.shading.type = "RENDERED"


def before_move():
    st = states()
    RESULT["before_move"] = [{"syncs": s.syncs, "edits": dict(s.edits), "thread": id(s.thread)} for s in st]


def move():
    bpy.data.objects["Cube"].location.x += 0.5
    redraw()  # one redraw: view_update, then view_draw
    RESULT["after_move"] = [{"syncs": s.syncs, "edits": dict(s.edits), "thread": id(s.thread),
                             "last_sync": s.last_sync} for s in states()]


def after_move():
    RESULT["after_move_build"] = [{"build_seconds": s.thread.build_seconds if s.thread else None,
                                   "prototypes": None if s.prototypes is None else len(s.prototypes),
                                   "built": None if s.prototypes is None else sum(p is not None for p in s.prototypes),
                                   "error": s.error} for s in states()]


def border():
    r = bpy.context.scene.render
    r.use_border = True
    r.border_min_x, r.border_min_y, r.border_max_x, r.border_max_y = BORDER


def border_shot():
    area, region, space = view3d()
    st = states()
    RESULT["border_rect"] = [list(s.rect) if s.rect else None for s in st]
    RESULT["border_samples"] = [s.thread.samples if s.thread else None for s in st]
    RESULT["region"] = {"x": region.x, "y": region.y, "w": region.width, "h": region.height,
                        "win_h": bpy.context.window.height}
    RESULT["border_screenshot"] = shot("border")


def f12():
    bpy.ops.render.render()
    path = os.path.join(OUT, "border_f12.png")
    bpy.data.images["Render Result"].save_render(filepath=path)
    RESULT["border_f12"] = path
    r = bpy.context.scene.render
    r.use_border = False


# -- the storm --------------------------------------------------------------------------------------------

def window_override():
    win = bpy.context.window_manager.windows[0]
    area, region, space = view3d()
    return {"window": win, "screen": win.screen, "area": area, "region": region}


def build_storm_scene():
    """The scene again, with Viewport Denoise on (Cycles' Start Sample 1)."""
    build_scene()
    bpy.context.scene.stbvh.use_preview_denoising = True
    RESULT["storm"]["built_at"] = time.time()


def wait_denoised():
    """Wait (up to 120 s: on a loaded machine the first full-resolution sample and OIDN take seconds each) for
    the storm scene's first denoised image, so that the storm restarts renders that denoise."""
    waited = time.time() - RESULT["storm"]["built_at"]
    if not any(s.thread is not None and s.thread.denoised for s in states()) and waited < 120:
        plan.insert(0, (1.0, wait_denoised))
    else:
        RESULT["storm"]["denoise_wait_seconds"] = waited


def storm_start():
    import gc
    gc.collect()
    RESULT["storm"]["denoised_before"] = [{"denoise": s.denoise, "syncs": s.syncs, "edits": dict(s.edits),
                                           "samples": s.thread.samples if s.thread else None,
                                           "denoised": s.thread.denoised if s.thread else None,
                                           "denoise_seconds": s.thread.denoise_seconds if s.thread else None,
                                           "denoise_error": s.thread.denoise_error if s.thread else None}
                                          for s in states()]
    RESULT["storm"]["rss_before_mb"] = rss_mb()
    RESULT["storm"]["threads_before"] = threading.active_count()
    shot("storm_before")


def storm_edit(i):
    rng = random.Random(i)
    sc = bpy.context.scene
    meshes = [o for o in sc.objects if o.type == "MESH" and o.name != "Floor"]
    kind = rng.choice(["move", "move", "add", "delete", "material", "undo"])
    if kind == "move" and meshes:
        ob = rng.choice(meshes)
        ob.location = (rng.uniform(-3, 3), rng.uniform(-1, 3), rng.uniform(0.3, 2.0))
        ob.rotation_euler.z = rng.uniform(0, 6.28)
    elif kind == "add" or not meshes:
        kind = "add"
        with bpy.context.temp_override(**window_override()):
            if rng.random() < 0.5:
                bpy.ops.mesh.primitive_cube_add(size=rng.uniform(0.3, 1.2),
                                                location=(rng.uniform(-3, 3), rng.uniform(-1, 3), 0.6))
            else:
                bpy.ops.mesh.primitive_uv_sphere_add(radius=rng.uniform(0.2, 0.7),
                                                     location=(rng.uniform(-3, 3), rng.uniform(-1, 3), 0.6))
            if bpy.data.materials:
                bpy.context.object.data.materials.append(rng.choice(list(bpy.data.materials)))
    elif kind == "delete":
        bpy.data.objects.remove(rng.choice(meshes))
    elif kind == "material":
        m = rng.choice([m for m in bpy.data.materials if m.use_nodes])
        bsdf = m.node_tree.nodes.get("Principled BSDF")
        if bsdf is not None:
            bsdf.inputs["Base Color"].default_value = (rng.random(), rng.random(), rng.random(), 1.0)
            bsdf.inputs["Roughness"].default_value = rng.random()
    elif kind == "undo":
        with bpy.context.temp_override(**window_override()):
            bpy.ops.ed.undo_push(message="storm")
            bpy.ops.ed.undo()
    if kind != "undo":
        with bpy.context.temp_override(**window_override()):
            bpy.ops.ed.undo_push(message="storm %d" % i)
    RESULT["storm"]["kinds"][kind] = RESULT["storm"]["kinds"].get(kind, 0) + 1


def storm_end():
    RESULT["storm"]["states_at_end"] = [{"syncs": s.syncs, "edits": dict(s.edits), "error": s.error,
                                         "kept_meshes": [s.kept.hits, s.kept.misses]} for s in states()]
    RESULT["storm"]["rss_peak_mb"] = rss_mb()
    shot("storm_end")
    bpy.ops.wm.read_homefile()  # closes the file: the viewport engine is freed


def storm_after():
    import gc
    gc.collect()
    from stbvh_render import viewport
    RESULT["storm"]["rss_after_mb"] = rss_mb()
    from stbvh_render import viewport_render
    RESULT["storm"]["render_threads"] = ["render %d" % id(r) for r in viewport_render.RUNNING] + \
        [t.name for t in threading.enumerate() if t is not threading.main_thread()]  # the viewport runs no Python thread
    RESULT["storm"]["counts"] = dict(viewport.COUNTS)
    RESULT["storm"]["states_left"] = len(viewport._STATES)


def finish():
    with open(os.path.join(OUT, "checks.json"), "w") as f:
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


bpy.ops.preferences.addon_enable(module="stbvh_render")
def close_file():
    """Close the file once before the storm, so that the storm's own close is measured against a session
    that has paid the first load of the home file (its UI and startup data) already."""
    bpy.ops.wm.read_homefile()


plan = [(2.0, build_scene), (10.0, before_move), (0.5, move), (3.0, after_move), (0.5, border),
        (20.0, border_shot), (0.5, f12), (3.0, close_file), (3.0, build_storm_scene),
        (10.0, wait_denoised), (1.0, storm_start)]
plan += [(0.15, (lambda i=i: storm_edit(i))) for i in range(200)]
plan += [(3.0, storm_end), (3.0, storm_after), (1.0, finish)]


def runner():
    delay, step = plan.pop(0)
    print("TOUR step %s at %.1f" % (getattr(step, "__name__", step), time.time()), flush=True)
    if step is finish:
        return finish()
    guarded(step)()
    return plan[0][0] if plan else None


bpy.app.timers.register(runner, first_interval=plan[0][0], persistent=True)  # survives read_homefile
