"""Operators: write the exported arrays of the current frame as a scene dump (.npz)."""

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ExportHelper


class STBVH_OT_dump_scene(bpy.types.Operator, ExportHelper):
    """Write the current frame's geometry (all motion steps), materials, lights and camera
    to an .npz that `python3 -m stbvh.render_dump` renders outside Blender"""

    bl_idname = "stbvh.dump_scene"
    bl_label = "Dump STBVH Scene"
    filename_ext = ".npz"
    filter_glob: StringProperty(default="*.npz", options={"HIDDEN"})

    def execute(self, context):
        from . import dump, errors
        try:
            info = dump.dump_scene(context.scene, context.evaluated_depsgraph_get(), self.filepath,
                                     report=lambda lv, m: self.report({lv}, m))
        except errors.RenderError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        except Exception as e:  # noqa: BLE001 - never crash Blender
            self.report({"ERROR"}, "Scene dump failed: %s: %s" % (type(e).__name__, e))
            return {"CANCELLED"}
        self.report({"INFO"}, "Wrote %s (%s)" % (self.filepath, info))
        return {"FINISHED"}


classes = (STBVH_OT_dump_scene,)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
