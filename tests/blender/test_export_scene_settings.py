"""What the scene says reaches the renderer: portals, light nodes, linked-library materials, instancer
and emitter visibility, ray visibility, rolling shutter (inside blender -b, export only)."""

import bpy
import numpy as np
import pytest

import addon_testlib as lib


def export(scene, reports=None):
    from stbvh_render import engine
    from stbvh_render import dump as addon_dump
    out = [] if reports is None else reports
    return engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(scene),
                               report=lambda level, msg: out.append((level, msg)))


def scene_with_cube():
    sc = lib.fresh_scene()
    lib.add_camera(sc)
    lib.add_cube(sc)
    sc.frame_set(1)
    return sc


def add_light(scene, kind, name, energy=100.0):
    la = bpy.data.lights.new(name, kind)
    la.energy = energy
    ob = bpy.data.objects.new(name, la)
    scene.collection.objects.link(ob)
    return la


def test_portals_are_skipped_with_a_note():
    sc = scene_with_cube()
    add_light(sc, "AREA", "Portal").cycles.is_portal = True
    add_light(sc, "AREA", "Panel")
    reports = []
    ex = export(sc, reports)
    assert [la["name"] for la in ex.lights] == ["Panel"]
    assert any("Portal" in msg and "portal" in msg for _, msg in reports), reports


def test_light_node_emission_scales_the_light_and_links_are_reported():
    sc = scene_with_cube()
    la = add_light(sc, "POINT", "Lamp")
    la.color = (1.0, 0.5, 0.25)
    la.use_nodes = True
    emission = la.node_tree.nodes["Emission"]
    emission.inputs["Strength"].default_value = 2.0
    emission.inputs["Color"].default_value = (0.5, 1.0, 1.0, 1.0)
    ex = export(sc)
    np.testing.assert_allclose(ex.lights[0]["color"], (1.0, 1.0, 0.5), rtol=1e-6)
    noise = la.node_tree.nodes.new("ShaderNodeTexNoise")
    la.node_tree.links.new(noise.outputs["Color"], emission.inputs["Color"])
    reports = []
    export(sc, reports)
    assert any("linked" in msg and "Lamp" in msg for level, msg in reports if level == "WARNING"), reports


def test_material_from_a_linked_library_is_found(tmp_path):
    import scene_lib
    sc = scene_with_cube()
    lib_mat = scene_lib.material("LibRed", (0.9, 0.1, 0.05))
    path = str(tmp_path / "library.blend")
    bpy.data.libraries.write(path, {lib_mat})
    bpy.data.materials.remove(lib_mat)
    with bpy.data.libraries.load(path, link=True) as (src, dst):
        dst.materials = ["LibRed"]
    linked = dst.materials[0]
    assert linked.library is not None and linked.name_full != linked.name
    bpy.data.objects["Cube"].data.materials.append(linked)
    ex = export(sc)
    assert any(m["name"] == linked.name_full for m in ex.materials), [m["name"] for m in ex.materials]
    red = next(m for m in ex.materials if m["name"] == linked.name_full)
    np.testing.assert_allclose(red["base_color"], (0.9, 0.1, 0.05), rtol=1e-5)
    assert set(ex.geometries[0]["materials"]) == {ex.materials.index(red)}


def test_hidden_instancer_is_not_rendered():
    """show_instancer_for_render (the render depsgraph's show_self), through a real render."""
    from stbvh_render import engine
    from test_addon_engine import needs_renderer, run_render  # noqa: F401
    if not engine_ready():
        pytest.skip("renderer not built")
    sc = scene_with_cube()
    sc.stbvh.samples = 1
    cube = bpy.data.objects["Cube"]
    cube.instance_type = "VERTS"
    dot = lib.add_cube(sc, "Dot", size=0.1)
    dot.parent = cube
    cube.show_instancer_for_render = False
    assert run_render() is None
    assert list(engine.LAST["steps"]) == ["Cube/Dot"], engine.LAST["steps"]
    st = engine.LAST["stats"]["accel"]
    # eight dots, no cube: the dots share one 12-triangle prototype, the top level holds only the 8 instances
    assert (st["instances"], st["prototypes"], st["primitives"]) == (8, 1, 8), st
    assert st["prototype_bytes"] > 0
    cube.show_instancer_for_render = True
    assert run_render() is None
    assert "Cube" in engine.LAST["steps"]
    st = engine.LAST["stats"]["accel"]
    assert (st["primitives"], st["instances"]) == (12 + 8, 8), st  # the cube baked, the eight dots instanced


def engine_ready():
    from test_addon_engine import renderer_ready
    return renderer_ready()


def test_ray_visibility_becomes_the_geometry_mask():
    sc = scene_with_cube()
    cube = bpy.data.objects["Cube"]
    assert export(sc).geometries[0]["visibility"] == 7
    cube.visible_camera = False
    assert export(sc).geometries[0]["visibility"] == 2 | 4
    cube.visible_shadow = False
    assert export(sc).geometries[0]["visibility"] == 4
    cube.visible_diffuse = cube.visible_glossy = False
    assert export(sc).geometries[0]["visibility"] == 4   # transmission still sees it
    cube.visible_transmission = False
    assert export(sc).geometries == []                   # seen by no ray: not exported


def test_rolling_shutter_from_cycles_settings_reaches_the_renderer():
    from stbvh_render import engine
    from stbvh_render import native as addon_native
    from stbvh_render.motion import times as motion_times
    from stbvh_render.sync import scene as sync_scene
    sc = scene_with_cube()
    assert motion_times.rolling_shutter_owner(sc) == sc.cycles  # the Cycles add-on is enabled here
    sc.cycles.rolling_shutter_type = "TOP"
    sc.cycles.rolling_shutter_duration = 0.25
    ex = export(sc)
    ex.settings.update(sync_scene.render_settings(sc))
    _, _, _, settings = addon_native.renderer_inputs(ex)
    assert settings["rolling_shutter"] == "TOP" and settings["rolling_shutter_duration"] == 0.25
    sc.render.use_motion_blur = False  # no shutter, no rolling shutter
    ex = export(sc)
    assert "rolling_shutter" not in ex.settings
    sc.cycles.rolling_shutter_type = "NONE"


def test_rolling_shutter_without_cycles_uses_the_own_setting():
    from types import SimpleNamespace
    from stbvh_render.motion import times as motion_times
    own = SimpleNamespace(rolling_shutter_type="TOP", rolling_shutter_duration=0.4)
    assert motion_times.rolling_shutter(SimpleNamespace(stbvh=own)) == ("TOP", 0.4)
