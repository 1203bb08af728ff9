"""Runs inside a real Blender window (under Xvfb, started by test_ui_window.py), never in -b.

    blender --factory-startup start.blend --python window_tour.py -- OUT_DIR

With STBVH chosen on the default scene it opens the Output, Light and Material tabs, asks each key
panel's poll() in that Properties area's real context, takes a screenshot of each (ImageMagick
`import`), switches the 3D view to the Shader Editor, presses F12 (render.render INVOKE_DEFAULT),
waits for the render, takes a screenshot of the render window, writes OUT_DIR/tour.json and quits.
"""

import json
import os
import subprocess
import sys
import traceback

import bpy

OUT = sys.argv[sys.argv.index("--") + 1]
RESULT = {"tabs": {}, "errors": []}
#: Tab -> (object made active, panels whose poll must be true there).
TABS = {
    "OUTPUT": ("Cube", ["RENDER_PT_format", "RENDER_PT_frame_range", "RENDER_PT_output"]),
    "DATA": ("Light", ["STBVH_LIGHT_PT_light", "STBVH_LIGHT_PT_nodes"]),
    "MATERIAL": ("Cube", ["STBVH_MATERIAL_PT_context", "STBVH_MATERIAL_PT_surface"]),
}


def shot(name):
    subprocess.run(["import", "-window", "root", os.path.join(OUT, name + ".png")], check=False)


def props_area():
    return max((a for a in bpy.context.screen.areas if a.type == "PROPERTIES"), key=lambda a: a.height)


def redraw():
    bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)


def guarded(f):
    def run():
        try:
            f()
        except Exception:  # noqa: BLE001 - recorded, the test fails on it
            RESULT["errors"].append(traceback.format_exc())
        return None
    return run


def select(obname):
    ob = bpy.data.objects[obname]
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    ob.select_set(True)
    bpy.context.view_layer.objects.active = ob
    redraw()  # the editor's tab list follows the active object after a redraw


def open_tab(tab):
    panels = TABS[tab][1]
    area = props_area()
    area.spaces[0].context = tab
    redraw()
    region = next(r for r in area.regions if r.type == "WINDOW")
    polls = {}
    with bpy.context.temp_override(area=area, region=region, space_data=area.spaces[0]):
        for name in panels:
            polls[name] = bool(getattr(bpy.types, name).poll(bpy.context))
    RESULT["tabs"][tab] = {"context": area.spaces[0].context, "polls": polls}


def tab_step(tab):
    return guarded(lambda: open_tab(tab))


def shader_editor():
    for a in bpy.context.screen.areas:
        if a.type == "VIEW_3D":
            a.type = "NODE_EDITOR"
            try:
                a.ui_type = "ShaderNodeTree"
                RESULT["shader_editor"] = a.ui_type
            except TypeError as e:
                RESULT["shader_editor"] = "unavailable: %s" % e
            break
    redraw()


def render():
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 160, 120
    scene.stbvh.samples = 4
    RESULT["render_invoke"] = sorted(bpy.ops.render.render("INVOKE_DEFAULT"))


def finish():
    from stbvh_render import engine
    if engine.LAST.get("status") is None and finish.waited < 60:
        finish.waited += 1
        return 1.0  # still rendering: look again in a second
    shot("render_window")
    RESULT["render_status"] = engine.LAST.get("status")
    RESULT["render_error"] = engine.LAST.get("error")
    img = bpy.data.images.get("Render Result")
    RESULT["render_result_size"] = None
    if img is not None:
        path = os.path.join(OUT, "render_result.png")
        img.save_render(path)
        RESULT["render_result_size"] = list(bpy.data.images.load(path).size)
    with open(os.path.join(OUT, "tour.json"), "w") as f:
        json.dump(RESULT, f, indent=1)
    bpy.ops.wm.quit_blender()
    return None


finish.waited = 0

bpy.ops.preferences.addon_enable(module="stbvh_render")
bpy.context.scene.render.engine = "STBVH"
t = 2.0
for tab in TABS:
    bpy.app.timers.register(guarded(lambda n=TABS[tab][0]: select(n)), first_interval=t - 0.5)
    bpy.app.timers.register(tab_step(tab), first_interval=t)
    bpy.app.timers.register(lambda n=tab.lower(): shot(n), first_interval=t + 1.0)
    t += 2.0
bpy.app.timers.register(guarded(shader_editor), first_interval=t)
bpy.app.timers.register(lambda: shot("shader_editor"), first_interval=t + 1.0)
bpy.app.timers.register(guarded(render), first_interval=t + 2.0)
bpy.app.timers.register(finish, first_interval=t + 4.0)
