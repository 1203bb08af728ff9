"""Registration, settings and panels of the add-on (inside blender -b)."""

import bpy
import pytest

import addon_testlib as lib


def test_register_unregister_cycle():
    mod = lib.ensure_addon()
    mod.unregister()
    try:
        assert not hasattr(bpy.types.Scene, "stbvh")
        assert not hasattr(bpy.types, "STBVH_PT_render")
        with pytest.raises(TypeError):
            bpy.context.scene.render.engine = "STBVH"
    finally:
        mod.register()
    sc = lib.fresh_scene()
    sc.render.engine = "STBVH"
    assert sc.render.engine == "STBVH"
    assert sc.stbvh.samples >= 1 and sc.stbvh.bvh_method == "stbvh" and sc.stbvh.bvh_width == "8"


def test_own_panels_and_cycles_sets_untouched():
    lib.ensure_addon()
    for name in ("STBVH_PT_render", "STBVH_PT_motion_blur", "STBVH_PT_object_motion"):
        assert hasattr(bpy.types, name), name
    for name in dir(bpy.types):
        cls = getattr(bpy.types, name)
        engines = getattr(cls, "COMPAT_ENGINES", None)
        if name.startswith("CYCLES_") and isinstance(engines, set):
            assert "STBVH" not in engines, name


def test_object_settings_defaults():
    sc = lib.fresh_scene()
    ob = lib.add_cube(sc)
    s = ob.stbvh
    assert s.steps_mode == "DEFAULT" and s.use_motion_blur and s.use_deform_blur
    s.steps = 1000                     # any integer step count
    assert s.steps == 1000


class _Layout:
    """Records layout.prop calls and checks that every property exists (a UI typo fails here)."""

    def __init__(self, calls):
        self.calls = calls
        self.use_property_split = False
        self.active = True

    def column(self, **_kw):
        return self

    row = box = column

    def prop(self, data, name, **_kw):
        assert name in data.bl_rna.properties, (type(data).__name__, name)
        self.calls.append(name)

    def label(self, **_kw):
        pass

    def separator(self, **_kw):
        pass

    def operator(self, idname, **_kw):
        mod, op = idname.split(".")
        assert hasattr(getattr(bpy.ops, mod), op), idname
        self.calls.append(idname)


class _Context:
    def __init__(self, scene, ob):
        self.scene = scene
        self.object = ob
        self.engine = scene.render.engine


def test_panels_draw_existing_properties():
    sc = lib.fresh_scene()
    cube = lib.add_cube(sc)
    ctx = _Context(sc, cube)
    for mode in ("DEFAULT", "FIXED", "AUTO"):
        cube.stbvh.steps_mode = mode
        for name in ("STBVH_PT_render", "STBVH_PT_motion_blur", "STBVH_PT_object_motion", "STBVH_PT_dump"):
            cls = getattr(bpy.types, name)
            assert cls.poll(ctx)
            calls = []
            draw_self = type("P", (), {"layout": _Layout(calls)})()   # stands in for the panel
            cls.draw(draw_self, ctx)
            if hasattr(cls, "draw_header"):
                cls.draw_header(draw_self, ctx)
            assert calls, name
    sc.render.engine = "CYCLES"
    assert not bpy.types.STBVH_PT_render.poll(_Context(sc, cube))
