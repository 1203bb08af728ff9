"""Register the STBVH add-on from this checkout: blender -b f.blend --python addon/register.py -E STBVH -f 1

Puts addon/ on sys.path (and the build's python dir, if built, so that a
fresh build wins over the copy bundled in the add-on), then registers.
Must come before -E on the command line. With STBVH_ALSO_PNG=path.png the
finished render is also saved as a PNG (view transform applied) next to
whatever -F writes.
"""
import os
import sys

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for p in (os.environ.get("STBVH_PYTHON_DIR"), os.path.join(ROOT, "build", "python")):
    if p and os.path.isdir(os.path.join(p, "stbvh")) and p not in sys.path:
        sys.path.insert(0, p)
        break
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import stbvh_render  # noqa: E402

if not hasattr(bpy.types.Scene, "stbvh"):
    stbvh_render.register()

_png = os.environ.get("STBVH_ALSO_PNG")
if _png:
    def _save_png(scene, *_args):
        img = bpy.data.images.get("Render Result")
        if img is None:
            return
        fmt = scene.render.image_settings
        old = fmt.file_format, fmt.color_depth
        fmt.file_format, fmt.color_depth = "PNG", "8"
        try:
            img.save_render(os.path.abspath(_png), scene=scene)
            print("STBVH: wrote", _png)
        finally:
            fmt.file_format = old[0]
            fmt.color_depth = old[1] if old[0] != "PNG" else fmt.color_depth
    bpy.app.handlers.render_write.append(_save_png)
