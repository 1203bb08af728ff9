"""Runs inside a real Blender window (under Xvfb, started by test_previews_window.py), never in -b.

    blender --factory-startup start.blend --python preview_tour.py -- OUT_DIR

With STBVH chosen on the default scene and the cube's material red, it:

1. opens the Material tab with its Preview panel open (the test opens it: Cycles' and ours start
   closed) and lets Blender's preview job render it; screenshot ``material_red.png``;
2. renders the icon previews of every material, world and light synchronously
   (``wm.previews_ensure``) and keeps their pixels;
3. makes the material green, renders the icons again and takes ``material_green.png`` (the Material
   tab's preview is not re-rendered by a colour set from Python: the test checks the icons for the
   change), then renders the icons with Cycles for reference (``*_cycles.npy``);
4. records every STBVH render (``is_preview``, samples, size, status, seconds) by wrapping
   ``stbvh_render.engine.render``, and how long window redraws take while a preview job runs
   (the UI must not block);

then writes OUT_DIR/previews.json and quits.
"""

import json
import os
import subprocess
import sys
import time
import traceback

import bpy
import numpy as np

OUT = sys.argv[sys.argv.index("--") + 1]
T0 = time.perf_counter()
RESULT = {"errors": [], "renders": [], "icons": {}, "tab": {}, "redraw_ms": []}


def shot(name):
    path = os.path.join(OUT, name + ".png")
    subprocess.run(["import", "-window", "root", path], check=False)
    return path


def props_area():
    return max((a for a in bpy.context.screen.areas if a.type == "PROPERTIES"), key=lambda a: a.height)


def redraw():
    t0 = time.perf_counter()
    bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
    return 1000.0 * (time.perf_counter() - t0)


def guarded(f):
    def run():
        try:
            return f()
        except Exception:  # noqa: BLE001 - recorded, the test fails on it
            RESULT["errors"].append(traceback.format_exc())
        return None
    return run


def wrap_engine():
    from stbvh_render import engine
    inner = engine.render

    def render(eng, depsgraph):
        t0 = time.perf_counter()
        start = t0 - T0
        inner(eng, depsgraph)
        last = engine.LAST_PREVIEW if eng.is_preview else engine.LAST
        RESULT["renders"].append({
            "preview": bool(last.get("preview")), "status": last.get("status"), "error": last.get("error"),
            "size": last.get("size"), "samples": last.get("stats", {}).get("samples_target"),
            "denoised": last.get("stats", {}).get("denoised"), "seconds": time.perf_counter() - t0, "start": start,
            "scene": depsgraph.scene.name, "motion_blur": depsgraph.scene.render.use_motion_blur,
            "reports": [m for lv, m in last.get("reports", []) if lv in ("WARNING", "ERROR")][:5]})
    engine.render = render


def set_colour(rgb):
    mat = bpy.data.materials["Material"]
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*rgb, 1.0)
    mat.node_tree.update_tag()  # as an edit in the UI: the depsgraph re-evaluates, the previews are tagged
    mat.update_tag()
    for area in bpy.context.screen.areas:
        area.tag_redraw()


def cycles_icons():
    """The same icons rendered by Cycles (the reference for the light preview's exposure)."""
    bpy.context.scene.render.engine = "CYCLES"
    bpy.ops.wm.previews_clear(id_type={"ALL"})
    icon_pixels("cycles")
    bpy.context.scene.render.engine = "STBVH"


def open_preview_panel():
    """STBVH_MATERIAL_PT_preview re-registered open (a test-side change of its default-closed state), and the
    Surface panel after it, so the preview stays at the top of the tab."""
    from stbvh_render.ui import panels as ui
    for cls in (ui.STBVH_MATERIAL_PT_surface, ui.STBVH_MATERIAL_PT_preview):
        bpy.utils.unregister_class(cls)
    ui.STBVH_MATERIAL_PT_preview.bl_options = set()
    for cls in (ui.STBVH_MATERIAL_PT_preview, ui.STBVH_MATERIAL_PT_surface):
        bpy.utils.register_class(cls)


def material_tab():
    ob = bpy.data.objects["Cube"]
    bpy.context.view_layer.objects.active = ob
    area = props_area()
    area.spaces[0].context = "MATERIAL"
    redraw()
    RESULT["tab"]["area"] = [area.x, area.y, area.width, area.height]
    RESULT["tab"]["window"] = [bpy.context.window.width, bpy.context.window.height]


def measure_redraws():
    """Window redraws while Blender's preview job renders (the job runs beside the UI)."""
    running = preview_job_running()
    RESULT["redraw_ms"].append(round(redraw(), 1))
    RESULT.setdefault("job_running", []).append(running)


def measure_idle_redraws():
    """Window redraws with no preview rendering (the baseline of measure_redraws: Xvfb draws in software)."""
    RESULT.setdefault("idle_redraw_ms", []).append(round(redraw(), 1))


def icon_pixels(tag):
    t0 = time.perf_counter()
    bpy.ops.wm.previews_ensure()
    RESULT.setdefault("ensure_seconds", {})[tag] = time.perf_counter() - t0
    for coll, name in ((bpy.data.materials, "Material"), (bpy.data.worlds, "World"), (bpy.data.lights, "Light")):
        idb = coll[name]
        prv = idb.preview
        w, h = prv.image_size
        px = np.array(prv.image_pixels_float[:], np.float32).reshape(h, w, 4) if w * h else np.zeros((0, 0, 4))
        np.save(os.path.join(OUT, "%s_%s.npy" % (type(idb).__name__.lower(), tag)), px)
        RESULT["icons"]["%s/%s" % (name, tag)] = {"size": [w, h], "mean": px[..., :3].mean(axis=(0, 1)).tolist()
                                                  if px.size else None,
                                                  "std": float(px[..., :3].std()) if px.size else None}


def finish():
    with open(os.path.join(OUT, "previews.json"), "w") as f:
        json.dump(RESULT, f, indent=1)
    bpy.ops.wm.quit_blender()


bpy.ops.preferences.addon_enable(module="stbvh_render")
bpy.context.scene.render.engine = "STBVH"
guarded(wrap_engine)()
guarded(open_preview_panel)()
guarded(lambda: set_colour((0.8, 0.05, 0.05)))()
def preview_job_running():
    return bool(bpy.app.is_job_running("RENDER_PREVIEW"))


def wait_for_previews():
    """A step that repeats (0.5 s apart, at most 60 s) until Blender's preview job has finished."""
    wait_for_previews.waited = getattr(wait_for_previews, "waited", 0) + 1
    if preview_job_running() and wait_for_previews.waited < 120:
        return "again"
    wait_for_previews.waited = 0
    return None


# Fixed start times, far apart (the machine is slow and shared; the previous steps' renders must be done)
steps = [
    (1.5, material_tab),
    (2.0, measure_redraws), (2.3, measure_redraws), (2.6, measure_redraws), (2.9, measure_redraws),
    (12.0, lambda: shot("material_red")),
    (12.5, lambda: icon_pixels("red")),
    (16.0, lambda: set_colour((0.05, 0.7, 0.1))),
    (16.5, lambda: icon_pixels("green")),
    (20.0, lambda: shot("material_green")),
    (20.5, measure_idle_redraws), (20.8, measure_idle_redraws), (21.1, measure_idle_redraws),
    (21.5, cycles_icons),
    (25.0, finish),
]
for t, f in steps:
    bpy.app.timers.register(guarded(lambda f=f: (f(), None)[1]), first_interval=t)
