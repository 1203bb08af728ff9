"""Runs inside a real Blender window (under Xvfb, started by test_viewport_window.py), never in -b.

    blender --factory-startup start.blend --python viewport_tour.py -- OUT_DIR

A floor lit only by a red emissive plane (no lamps, black world), the 3D view in camera view with
shading Rendered and STBVH chosen. Steps, one timer each, with a screenshot (ImageMagick ``import``):
solid shading first (grey), Rendered (must turn red), a camera-view zoom (navigation: the render restarts
with the new view), the emitter's material turned green (re-translated alone), Viewport Motion Blur on with
the emitter moving, the emitter deleted while it renders, a new object added, the engine switched to
EEVEE while it renders (the viewport engine freed: its thread joined), then quit. Writes OUT_DIR/tour.json
with the 3D view's mean screenshot colour per step, the renders and Python threads still running, the samples reached and
every exception.
"""

import json
import os
import subprocess
import sys
import threading
import time
import traceback

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import tour_lib  # noqa: E402
from tour_lib import redraw, states, view3d  # noqa: E402

OUT = sys.argv[sys.argv.index("--") + 1]
RESULT = {"errors": [], "steps": {}}


def shot(name):
    return tour_lib.screenshot(os.path.join(OUT, name + ".png"))


def region_mean(path, region):
    """Mean RGB (0..255) of the 3D view's window region in a root-window screenshot (via ImageMagick)."""
    win_h = bpy.context.window.height
    x, y = region.x, win_h - (region.y + region.height)  # screenshot rows are top-down
    crop = "%dx%d+%d+%d" % (region.width - 40, region.height - 80, x + 20, y + 40)  # off the headers/gizmos
    out = subprocess.run(["convert", path, "-crop", crop, "+repage", "-resize", "1x1!", "-depth", "8",
                          "txt:-"], capture_output=True, text=True).stdout
    for line in out.splitlines():
        if line.startswith("0,0:"):
            rgb = line.split("(")[1].split(")")[0].split(",")[:3]
            return [float(c) for c in rgb]
    return None


def render_threads():
    """What is left running: viewport renders not ended, and any Python thread besides the main one (the
    viewport runs none: no Python may run beside Blender's main thread)."""
    from stbvh_render import viewport_render
    return ["render %d" % id(r) for r in viewport_render.RUNNING] + \
        [t.name for t in threading.enumerate() if t is not threading.main_thread()]


def record(name):
    area, region, space = view3d()
    redraw()
    path = shot(name)
    st = states()
    samples = []
    for s in st:
        if s.thread is not None:
            version, image, fraction = s.thread.latest()
            samples.append({"version": version, "fraction": fraction, "error": s.thread.error or s.error,
                            "image_mean": None if image is None else [float(v) for v in image[..., :3].mean((0, 1))]})
        else:
            samples.append({"version": None, "error": s.error})
    from stbvh_render import viewport
    RESULT["steps"][name] = {"counts": dict(viewport.COUNTS), "mean": region_mean(path, region),
                             "shading": space.shading.type,
                             "engine": bpy.context.scene.render.engine, "threads": render_threads(),
                             "states": samples, "time": time.time()}


def guarded(f):
    def run():
        try:
            f()
            redraw()
        except Exception:  # noqa: BLE001 - recorded, the test fails on it
            RESULT["errors"].append(traceback.format_exc())
        return None
    return run


def build_scene():
    sc = bpy.context.scene
    for ob in list(bpy.data.objects):
        if ob.type != "CAMERA":
            bpy.data.objects.remove(ob)
    cam = sc.camera
    cam.location = (0.0, -6.0, 3.0)
    cam.rotation_euler = (1.1, 0.0, 0.0)
    bpy.ops.mesh.primitive_plane_add(size=20.0, location=(0, 0, 0))
    floor = bpy.context.object
    floor.name = "Floor"
    white = bpy.data.materials.new("White")
    white.use_nodes = True
    white.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.8, 0.8, 0.8, 1.0)
    floor.data.materials.append(white)
    bpy.ops.mesh.primitive_plane_add(size=4.0, location=(0, 0, 2.5))
    emitter = bpy.context.object
    emitter.name = "RedLight"
    emitter.rotation_euler = (3.14159, 0.0, 0.0)  # facing down
    red = bpy.data.materials.new("RedEmission")
    red.use_nodes = True
    nt = red.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (1.0, 0.0, 0.0, 1.0)
    em.inputs["Strength"].default_value = 8.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    emitter.data.materials.append(red)
    if sc.world is None:
        sc.world = bpy.data.worlds.new("World")
    sc.world.use_nodes = False
    sc.world.color = (0.0, 0.0, 0.0)
    sc.stbvh.viewport_samples = 64
    # Viewport Denoise (off by default) has its own tests (test_viewport_denoise.py); on here, it would spend the
    # shared cores on OIDN while the steps below time redraws and screenshots.
    sc.stbvh.use_preview_denoising = False
    sc.render.engine = "STBVH"
    area, region, space = view3d()
    space.region_3d.view_perspective = "CAMERA"
    space.shading.type = "SOLID"
    space.overlay.show_overlays = False


def first_image_poller(key, t0):
    """Record in RESULT[key] the seconds from t0 until the viewport's render thread has its first image."""
    def poll():
        for s in states():
            if s.thread is not None and s.thread.latest()[0] > 0:
                RESULT[key] = time.time() - t0
                return None
        if time.time() - t0 > 60:
            RESULT[key] = None
            return None
        return 0.05
    bpy.app.timers.register(poll, first_interval=0.05)


def rendered():
    area, region, space = view3d()
    space.shading.type = "RENDERED"
    RESULT["rendered_at"] = time.time()
    first_image_poller("first_image_seconds", time.time())


def recolour():
    """A material edit: the emitter turns green (the viewport re-translates that material alone)."""
    RESULT["syncs_before_recolour"] = [s.syncs for s in states()]
    nt = bpy.data.materials["RedEmission"].node_tree
    nt.nodes["Emission"].inputs["Color"].default_value = (0.0, 1.0, 0.0, 1.0)


def after_recolour():
    RESULT["after_recolour"] = [{"last_sync": s.last_sync, "syncs": s.syncs} for s in states()]


def blue_world():
    """A world edit: a dim blue world (the lights and world are read again, the BVH stays)."""
    RESULT["syncs_before_world"] = [s.syncs for s in states()]
    bpy.context.scene.world.color = (0.0, 0.0, 0.3)


def after_world():
    RESULT["after_world"] = [{"last_sync": s.last_sync, "syncs": s.syncs} for s in states()]


def motion_blur():
    """Viewport Motion Blur on, the emitter moving over the shutter."""
    sc = bpy.context.scene
    em = bpy.data.objects["RedLight"]
    em.location.x = -2.0
    em.keyframe_insert("location", index=0, frame=1)
    em.location.x = 2.0
    em.keyframe_insert("location", index=0, frame=2)
    sc.frame_set(1)
    sc.render.use_motion_blur = True
    sc.render.motion_blur_shutter = 1.0
    sc.stbvh.viewport_motion_blur = True
    RESULT["frame_before_motion"] = sc.frame_current


def after_motion_blur():
    sc = bpy.context.scene
    RESULT["after_motion"] = [{"last_sync": s.last_sync, "syncs": s.syncs, "error": s.error,
                               "times": None if s.ex is None else len(s.ex.sample_times),
                               "steps": None if s.ex is None else dict(s.ex.steps)} for s in states()]
    RESULT["frame_after_motion"] = sc.frame_current


def zoom():
    area, region, space = view3d()
    RESULT["keys_before_zoom"] = [repr(s.view_key) for s in states()]
    space.region_3d.view_camera_zoom = 20.0
    area.tag_redraw()


def after_zoom():
    RESULT["keys_after_zoom"] = [repr(s.view_key) for s in states()]


def delete_emitter():
    bpy.data.objects.remove(bpy.data.objects["RedLight"])


def add_object():
    bpy.ops.mesh.primitive_uv_sphere_add(location=(0, 0, 1))


def switch_engine():
    bpy.context.scene.render.engine = "BLENDER_EEVEE"


def finish():
    with open(os.path.join(OUT, "tour.json"), "w") as f:
        json.dump(RESULT, f, indent=1)
    bpy.ops.wm.quit_blender()
    return None


bpy.ops.preferences.addon_enable(module="stbvh_render")
# (seconds after the previous step, step): one chained timer, so that a slow window start does not bunch them
plan = [(2.0, guarded(build_scene)), (1.5, guarded(lambda: record("solid"))),
        (0.5, guarded(rendered)), (8.0, guarded(lambda: record("rendered"))),
        (0.5, guarded(zoom)), (1.0, guarded(after_zoom)), (4.0, guarded(lambda: record("zoomed"))),
        (0.5, guarded(recolour)), (4.0, guarded(after_recolour)), (0.5, guarded(lambda: record("green"))),
        (0.5, guarded(blue_world)), (3.0, guarded(after_world)), (0.5, guarded(lambda: record("blue"))),
        (0.5, guarded(motion_blur)), (6.0, guarded(after_motion_blur)), (0.5, guarded(lambda: record("motion"))),
        (0.5, guarded(delete_emitter)), (5.0, guarded(lambda: record("deleted"))),
        (0.5, guarded(add_object)), (0.5, guarded(switch_engine)), (3.0, guarded(lambda: record("eevee"))),
        (1.0, finish)]


def runner():
    delay, step = plan.pop(0)
    step()
    return plan[0][0] if plan else None


bpy.app.timers.register(runner, first_interval=plan[0][0])
