"""Blender's built-in panels for the STBVH engine, the way Cycles' ``get_panels()`` does it.

Blender's own panels (Output, View Layer, Light, Camera, World, Object, mesh data, particles,
colour management, ...) poll on ``COMPAT_ENGINES``. Every built-in panel that lists
``BLENDER_RENDER`` there gets ``STBVH`` added on register and removed on unregister, except the
panels of :data:`EXCLUDED`, whose settings mean nothing here or which STBVH draws itself.
Cycles' own panels are never touched: they all share one ``COMPAT_ENGINES`` set object.
"""

import bpy

ENGINE = "STBVH"

#: Built-in panels STBVH does not show, with the reason (the closing note and the tests list them). A name
#: missing from a Blender version is simply absent there.
EXCLUDED = {
    "DATA_PT_light": "draws only the light type for BLENDER_RENDER; STBVH_LIGHT_PT_light draws type and settings",
    "DATA_PT_area": "area shape and size are in STBVH_LIGHT_PT_light, as Cycles does",
    "DATA_PT_spot": "its parent is EEVEE's light panel; the spot shape is in STBVH_LIGHT_PT_beam_shape",
    "DATA_PT_falloff_curve": "custom light falloff curves are not rendered (inverse-square only, as Cycles)",
    "DATA_PT_preview": "STBVH_LIGHT_PT_preview draws the light preview (closed by default, as Cycles')",
    "NODE_DATA_PT_light": "node-editor copy of DATA_PT_light",
    "OBJECT_PT_shading": "4.x: the parent of the Light Linking, Shadow Linking and Shadow Terminator panels; "
                         "STBVH renders none of them (every light lights and shadows every object)",
    "OBJECT_PT_visibility": "offers Holdout, which STBVH does not render; STBVH_OBJECT_PT_visibility has the "
                            "ray visibility STBVH honours",
}


def builtin_panels():
    """The built-in Panel classes that take STBVH: COMPAT_ENGINES holds BLENDER_RENDER, not excluded."""
    out = []
    for panel in bpy.types.Panel.__subclasses__():
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if isinstance(engines, set) and "BLENDER_RENDER" in engines and panel.__name__ not in EXCLUDED:
            out.append(panel)
    return out


def register():
    for panel in builtin_panels():
        panel.COMPAT_ENGINES.add(ENGINE)


def unregister():
    for panel in builtin_panels():
        panel.COMPAT_ENGINES.discard(ENGINE)
