"""The blend_scenes builders: each scene builds and samples to the per-object steps it promises."""

import bpy
import pytest

import addon_testlib as lib


def export(scene):
    from stbvh_render import engine
    from stbvh_render import dump as addon_dump
    return engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(scene))


@pytest.fixture
def scene_lib():
    lib.fresh_scene()
    import scene_lib as sl
    return sl


def test_demo_wheels_few_transform_samples_body_two_set_one(scene_lib):
    sc = scene_lib.build_demo(res=(32, 18), samples=1)
    ex = export(sc)
    wheels = [g for g in ex.geometries if g["name"].startswith("Wheel")]
    assert len(wheels) == 4
    # Auto on spinning wheels: instances whose slerped samples follow the arc (chords needed 9 or more)
    assert all("instance" in g and 2 <= g["steps"] <= 3 and g["auto_error"] is not None for g in wheels), ex.steps
    assert ex.steps["Body"] == 2
    assert ex.steps["Ground"] == ex.steps["Rails"] == ex.steps["BackWall"] == 1
    assert sc.render.engine == "STBVH"


def test_rotor_wave_crowd(scene_lib):
    ex = export(scene_lib.build_rotor(res=(16, 12), samples=1))
    rotor = next(g for g in ex.geometries if g["name"] == "Rotor")
    assert "instance" in rotor and rotor["auto_error"] is not None and ex.steps["Mast"] == 1
    assert ex.steps["Rotor"] >= 2
    ex = export(scene_lib.build_wave(res=(16, 12), samples=1))
    assert ex.steps["Flag"] == 9
    ex = export(scene_lib.build_crowd(res=(16, 12), samples=1))
    assert ex.steps["Hero"] == 33
    walkers = sorted({v for k, v in ex.steps.items() if k.startswith("Walker")})
    assert walkers == [1, 2, 3, 5, 9]


@pytest.mark.parametrize("instanced", [False, True])
def test_parade_has_the_large_scene_scale(scene_lib, instanced):
    """make_parade.py, issue 21's large real scene: 150k+ triangles, 60+ meshes, 40+ moving at mixed step
    counts, textured; distinct meshes in one variant, shared (instanced) ones in the other."""
    import shared_scenes
    import make_parade
    missing = [f for f, *_ in make_parade.GROUPS if shared_scenes.model_path(f) is None]
    if missing:
        pytest.skip("models not available: %s" % missing)
    sc = make_parade.build_parade((64, 36), 1, 30, instanced=instanced)
    tris, meshes, moving, steps = make_parade.census(sc)
    assert tris >= 150_000 and meshes >= 60 and moving >= 40, (tris, meshes, moving)
    assert {3, 5, 9, "auto"} <= steps, steps
    ex = export(sc)
    chosen = {v for k, v in ex.steps.items() if v > 1}
    assert len(chosen) >= 3, ex.steps  # Auto adds its own counts to the fixed 3, 5 and 9
    textured = [m for m in bpy.data.materials if m.use_nodes and any(
        n.type == "TEX_IMAGE" and n.image is not None for n in m.node_tree.nodes)]
    assert len(textured) >= 4, [m.name for m in textured]  # ground, walker, truck, fox
    meshes_data = {ob.data.name for ob in sc.objects if ob.type == "MESH"}
    if instanced:
        assert len(meshes_data) < meshes / 2, len(meshes_data)
        assert len(ex.prototypes) < len(ex.geometries) / 2
    else:
        # every mesh its own datablock, but each truck's two wheels, which share their model's one wheel mesh
        assert len(meshes_data) == meshes - 3, len(meshes_data)
