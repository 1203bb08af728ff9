"""Build the deforming-character scene: CesiumMan's skinned walk (../shared/scenes/CesiumMan.glb).

    blender -b --factory-startup --python blend_scenes/make_walker.py -- out.blend [--res-x W --res-y H
        --samples N --frame F --model PATH]

The model ($STBVH_SCENES, else ../shared/scenes next to the checkout) is imported with Blender's glTF importer (after the numpy alias shim its README asks for),
stands on a ground box, lit by a sun and the world; every mesh is set to Auto steps. The shutter is a
whole frame (1.0) so that the limbs sweep a visible arc. CesiumMan is (c) 2017 Cesium, CC-BY 4.0.
"""
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scene_lib  # noqa: E402
import shared_scenes  # noqa: E402
import bpy  # noqa: E402

DEFAULTS = {"res_x": 160, "res_y": 120, "samples": 8, "frame": 20,
            "model": os.path.join(shared_scenes.scenes_dir(), "CesiumMan.glb")}


def import_gltf(path):
    """Blender's glTF importer on Debian's numpy 1.24 (which removed the aliases it uses)."""
    for alias, typ in (("bool", bool), ("int", int), ("float", float), ("object", object)):
        if alias not in np.__dict__:
            setattr(np, alias, typ)
    if not os.path.exists(path):
        raise SystemExit("model not found: %s" % path)
    assert bpy.ops.import_scene.gltf(filepath=path) == {"FINISHED"}


def build_walker(model, res, samples, frame):
    scene = scene_lib.empty_scene("Walker")
    import_gltf(model)
    for ob in scene.objects:
        if ob.type == "MESH":
            scene_lib.set_steps(ob, "AUTO", tolerance=0.002, dense=49)
    scene_lib.mesh_object("Ground", scene_lib.bm_box((10, 10, 0.2), (0, 0, -0.1)),
                          [scene_lib.material("Ground", (0.45, 0.45, 0.42))])
    scene_lib.camera((2.2, -2.6, 1.2), (0, 0, 0.75), lens=40)
    scene_lib.light("SUN", (0, 0, 10), 3.0, rotation=(math.radians(35), 0, math.radians(25)), name="Sun")
    scene_lib.world((0.4, 0.5, 0.7), 0.5)
    scene_lib.render_settings(scene, res=res, samples=samples, shutter=1.0, frames=(1, 48), frame=frame)
    return scene


if __name__ == "__main__":
    out, opts = scene_lib.parse_args(DEFAULTS)
    scene_lib.register_addon()
    build_walker(opts["model"], (opts["res_x"], opts["res_y"]), opts["samples"], opts["frame"])
    scene_lib.save(out)
