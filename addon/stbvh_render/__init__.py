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
    for _m in ("properties", "engine", "viewport", "ui", "operators"):
        if _m in locals():
            importlib.reload(locals()[_m])

import bpy  # noqa: E402

from . import compat, operators, properties, ui  # noqa: E402


class STBVHRenderEngine(bpy.types.RenderEngine):
    """Final renders (F12 and -E STBVH), the Rendered viewport (``viewport.py``) and the material,
    world and light previews (``bl_use_preview``: ``is_preview`` renders of Blender's preview scene,
    few samples, no motion blur); Material Preview shading stays with EEVEE (``bl_use_eevee_viewport``).

    Blender's Shader Editor edits the material, world and light node trees
    (``bl_use_shading_nodes_custom`` off). Viewport, preview and final renders are separate
    instances: the viewport's state lives on its own instance.
    """

    bl_idname = "STBVH"
    bl_label = "STBVH"
    bl_use_preview = True
    bl_use_postprocess = True
    bl_use_eevee_viewport = True
    bl_use_shading_nodes_custom = False

    def __init__(self, *args, **kwargs):
        compat.init_render_engine(self, bpy.types.RenderEngine, args, kwargs)

    def __del__(self):
        from . import viewport
        viewport.free(self)

    def render(self, depsgraph):
        from . import engine
        engine.render(self, depsgraph)

    def update_render_passes(self, scene=None, renderlayer=None):
        from . import engine
        engine.update_render_passes(self, scene, renderlayer)

    def view_update(self, context, depsgraph):
        from . import viewport
        viewport.view_update(self, context, depsgraph)

    def view_draw(self, context, depsgraph):
        from . import viewport
        viewport.view_draw(self, context, depsgraph)


def register():
    properties.register()
    bpy.utils.register_class(STBVHRenderEngine)
    ui.register()
    operators.register()
    from . import viewport
    viewport.register()


def unregister():
    from . import viewport
    viewport.free_all()
    viewport.unregister()
    operators.unregister()
    ui.unregister()
    bpy.utils.unregister_class(STBVHRenderEngine)
    properties.unregister()
