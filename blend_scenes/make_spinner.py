"""Build the spinner scene (the rotor's blades skinned to a bone turning 3 times per frame: deformation blur):
blender -b --factory-startup --python blend_scenes/make_spinner.py -- out.blend [--res-x W --res-y H --samples N]"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scene_lib  # noqa: E402

DEFAULTS = dict(scene_lib.DEFAULTS["spinner"])
out, opts = scene_lib.parse_args(DEFAULTS)
scene_lib.register_addon()
scene_lib.build_spinner(res=(opts["res_x"], opts["res_y"]), samples=opts["samples"], frame=opts["frame"])
scene_lib.save(out)
