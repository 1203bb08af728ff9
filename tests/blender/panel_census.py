"""Which Properties-editor panels Blender would draw, per tab, for a render engine (inside blender -b).

Panel polls are real; only the context is a stand-in: a plain object with the members the Properties
editor gives its panels (scene, object, material, light, camera, ...), since there is no window in -b.
Members a tab does not give are None.
"""

import bpy

#: Tabs of the default scene: (name, bl_context, object to make active, extra context members).
TABS = [
    ("render", "render", "Cube", ()),
    ("output", "output", "Cube", ()),
    ("view_layer", "view_layer", "Cube", ()),
    ("world", "world", "Cube", ("world",)),
    ("object", "object", "Cube", ()),
    ("material", "material", "Cube", ("material",)),
    ("mesh data", "data", "Cube", ("mesh",)),
    ("light data", "data", "Light", ("light",)),
    ("camera data", "data", "Camera", ("camera",)),
]


class _Space:
    context = "RENDER"
    pin_id = None
    use_pin_id = False


class StandInContext:
    """What poll() reads of bpy.context in the Properties editor; unknown members are None."""

    def __init__(self, scene, ob, members):
        self.scene = scene
        self.view_layer = bpy.context.view_layer
        self.engine = scene.render.engine
        self.object = ob
        self.active_object = ob
        self.collection = scene.collection
        self.space_data = _Space()
        self.mode = "OBJECT"
        if "world" in members:
            self.world = scene.world
        if "material" in members:
            self.material = ob.active_material
            self.material_slot = ob.material_slots[0] if ob.material_slots else None
        if "mesh" in members:
            self.mesh = ob.data
        if "light" in members:
            self.light = ob.data
        if "camera" in members:
            self.camera = ob.data

    def __getattr__(self, name):
        return None


def _panels(bl_context):
    out = []
    stack = list(bpy.types.Panel.__subclasses__())
    seen = set()
    while stack:
        p = stack.pop()
        if p in seen:
            continue
        seen.add(p)
        stack.extend(p.__subclasses__())
        if getattr(p, "bl_space_type", "") == "PROPERTIES" and getattr(p, "bl_context", "") == bl_context:
            out.append(p)
    return out


def _shown(panel, ctx):
    engines = getattr(panel, "COMPAT_ENGINES", None)
    if isinstance(engines, set) and ctx.engine not in engines:
        return False
    if not hasattr(panel, "poll"):
        return True
    try:
        return bool(panel.poll(ctx))
    except Exception:  # noqa: BLE001 - a poll that cannot run on the stand-in counts as hidden
        return False


def census(scene, engine):
    """{tab name: sorted panel names whose poll is true} with `engine` set on `scene`."""
    scene.render.engine = engine
    out = {}
    for name, bl_context, obname, members in TABS:
        ob = scene.objects[obname]
        ctx = StandInContext(scene, ob, members)
        shown = {p.__name__ for p in _panels(bl_context) if _shown(p, ctx)}
        # a child panel shows only under a shown parent
        by_name = {p.__name__: p for p in _panels(bl_context)}
        changed = True
        while changed:
            changed = False
            for n in list(shown):
                parent = getattr(by_name.get(n), "bl_parent_id", "")
                if parent and parent not in shown:
                    shown.discard(n)
                    changed = True
        out[name] = sorted(shown)
    return out
