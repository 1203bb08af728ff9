"""Build the crowd scene: blender -b --factory-startup --python blend_scenes/make_crowd.py -- out.blend [--res-x W --res-y H --samples N]"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scene_lib  # noqa: E402

DEFAULTS = dict(scene_lib.DEFAULTS["crowd"])
out, opts = scene_lib.parse_args(DEFAULTS)
scene_lib.register_addon()
scene_lib.build_crowd(res=(opts["res_x"], opts["res_y"]), samples=opts["samples"], frame=opts["frame"])
scene_lib.save(out)
