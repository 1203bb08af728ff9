"""STBVH: a Blender render engine with multi-segment motion blur.

Every object's motion is sampled at its own number of steps (transform and
deformation, the camera too), handed to a native spatial-temporal BVH
(Woop, Áfra, Benthin, HPG 2017) and path traced. This module holds only the
add-on info, registration and a thin RenderEngine that forwards to engine.py.
"""

bl_info = {
    "name": "STBVH Render",
    "author": "STBVH project",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Render Properties > Render Engine > STBVH",
    "description": "Path tracer with multi-segment motion blur on a spatial-temporal BVH",
    "category": "Render",
}

if "bpy" in locals():
    import importlib
    for _m in ("properties", "export", "motion", "engine", "ui", "builtin_panels", "operators"):
        if _m in locals():
            importlib.reload(locals()[_m])

import bpy  # noqa: E402

from . import builtin_panels, operators, properties, ui  # noqa: E402


class STBVHRenderEngine(bpy.types.RenderEngine):
    """Final renders (F12 and -E STBVH) and the material, world and light previews
    (``bl_use_preview``: ``is_preview`` renders of Blender's preview scene, few samples, no motion
    blur); the viewport stays with EEVEE. Blender's Shader Editor edits the material, world and
    light node trees (``bl_use_shading_nodes_custom`` off).
    """

    bl_idname = "STBVH"
    bl_label = "STBVH"
    bl_use_preview = True
    bl_use_postprocess = True
    bl_use_eevee_viewport = True
    bl_use_shading_nodes_custom = False

    def render(self, depsgraph):
        from . import engine
        engine.render(self, depsgraph)

    def update_render_passes(self, scene=None, renderlayer=None):
        from . import engine
        engine.update_render_passes(self, scene, renderlayer)


def register():
    properties.register()
    bpy.utils.register_class(STBVHRenderEngine)
    ui.register()
    builtin_panels.register()
    operators.register()


def unregister():
    operators.unregister()
    builtin_panels.unregister()
    ui.unregister()
    bpy.utils.unregister_class(STBVHRenderEngine)
    properties.unregister()
