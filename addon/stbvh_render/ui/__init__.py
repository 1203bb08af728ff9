"""The STBVH engine's user interface: its own panels (``panels``) and Blender's built-in panels enabled for
it (``builtin_panels``), registered together."""

from . import builtin_panels, panels


def register():
    """Register the engine's panels, then add STBVH to the built-in panels' COMPAT_ENGINES."""
    panels.register()
    builtin_panels.register()


def unregister():
    """Undo :func:`register`."""
    builtin_panels.unregister()
    panels.unregister()
