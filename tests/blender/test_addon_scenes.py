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
