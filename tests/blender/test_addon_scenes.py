"""The blend_scenes builders: each scene builds and samples to the per-object steps it promises."""

import bpy
import pytest

import addon_testlib as lib


def export(scene):
    from stbvh_render import engine
    return engine.export_frame(bpy.context.evaluated_depsgraph_get(), engine.scene_frame_setter(scene))


@pytest.fixture
def scene_lib():
    lib.fresh_scene()
    import scene_lib as sl
    return sl


def test_demo_wheels_many_steps_body_two_set_one(scene_lib):
    sc = scene_lib.build_demo(res=(32, 18), samples=1)
    ex = export(sc)
    wheels = [n for n in ex.steps if n.startswith("Wheel")]
    assert len(wheels) == 4
    assert all(ex.steps[n] >= 9 for n in wheels), ex.steps
    assert ex.steps["Body"] == 2
    assert ex.steps["Ground"] == ex.steps["Rails"] == ex.steps["BackWall"] == 1
    assert sc.render.engine == "STBVH"


def test_rotor_wave_crowd(scene_lib):
    ex = export(scene_lib.build_rotor(res=(16, 12), samples=1))
    assert ex.steps["Rotor"] > 2 and ex.steps["Mast"] == 1
    ex = export(scene_lib.build_wave(res=(16, 12), samples=1))
    assert ex.steps["Flag"] == 9
    ex = export(scene_lib.build_crowd(res=(16, 12), samples=1))
    assert ex.steps["Hero"] == 33
    walkers = sorted({v for k, v in ex.steps.items() if k.startswith("Walker")})
    assert walkers == [1, 2, 3, 5, 9]
