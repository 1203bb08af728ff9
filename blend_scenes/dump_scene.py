"""Write a frame's exported arrays as a scene dump (.npz) for `python3 -m stbvh.render_dump`.

    blender -b scene.blend --python addon/register.py --python blend_scenes/dump_scene.py -- out.npz [--frame N]

The .blend is not modified (nothing is saved); the frame is restored after sampling.
"""
import os
import sys

import bpy

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if not argv:
    raise SystemExit("usage: ... --python blend_scenes/dump_scene.py -- out.npz [--frame N]")
out = os.path.abspath(argv[0])
scene = bpy.context.scene
if "--frame" in argv:
    scene.frame_set(int(argv[argv.index("--frame") + 1]))
if not hasattr(bpy.types.Scene, "stbvh"):
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "addon"))
    import stbvh_render
    stbvh_render.register()
from stbvh_render import engine  # noqa: E402
from stbvh_render import dump as addon_dump  # noqa: E402

try:
    info = addon_dump.dump_scene(scene, bpy.context.evaluated_depsgraph_get(), out)
except engine.RenderError as e:
    print("STBVH dump failed:", e)
    sys.exit(1)
print("wrote", out, "|", info)
