"""Esc in every phase before the image: motion sampling and the BVH build (inside blender -b).

"Esc" is the engine's test seam (engine.TEST_BREAK), asked wherever the engine asks test_break().
Asserted: the render ends cancelled without an error, Blender goes on (a later render finishes), the
scene's frame is restored, and the stop comes within a second of the Esc (or within three of the
phase's own progress intervals on a machine slow enough that one interval is longer). Whether a
cancelled frame is written is Blender's decision on a real Esc (the seam does not tell Blender).
"""

import time

import bpy
import numpy as np

import addon_testlib as lib
from test_addon_engine import needs_renderer, run_render


def _engine():
    from stbvh_render import engine
    return engine


def many_moving_objects(count=60, steps=9):
    sc = lib.fresh_scene((32, 24))
    lib.add_camera(sc, location=(0, -30, 0))
    for i in range(count):
        ob = lib.add_cube(sc, "Box%03d" % i, size=0.5, location=(i % 10 - 5, 0, i // 10 - 3))
        lib.key_linear(ob, "rotation_euler", [(0, 0.0), (2, 3.0)], index=2)
        lib.fixed(ob, steps)
    sc.frame_set(1)
    return sc


def big_scene(subdivisions=7):
    """One deforming icosphere of 20 * 4^subdivisions triangles at 17 steps: a build that takes a while."""
    import bmesh
    sc = lib.fresh_scene((32, 24))
    lib.add_camera(sc, location=(0, -10, 0))
    bm = bmesh.new()
    bmesh.ops.create_icosphere(bm, subdivisions=subdivisions, radius=2.0)
    me = bpy.data.meshes.new("Ball")
    bm.to_mesh(me)
    bm.free()
    ob = bpy.data.objects.new("Ball", me)
    sc.collection.objects.link(ob)
    ob.modifiers.new("wave", "WAVE")  # deforming: vertex steps, one big build (rigid motion would be an instance)
    lib.fixed(ob, 17)
    sc.stbvh.threads = 1
    sc.frame_set(1)
    return sc


def cancel_in(phase, tmp_path):
    engine = _engine()
    calls = []

    def esc():
        if engine.LAST["stats"].get("phase") == phase:
            calls.append(time.perf_counter())
        return len(calls) > 2
    engine.TEST_BREAK = esc
    try:
        err = run_render()
        t_end = time.perf_counter()
    finally:
        engine.TEST_BREAK = None
    assert err is None, err
    assert engine.LAST["status"] == "cancelled", engine.LAST
    assert engine.LAST["error"] is None
    assert len(calls) > 2, calls
    interval = max(b - a for a, b in zip(calls, calls[1:]))
    latency = t_end - calls[-1]
    print("Esc during %s: stopped %.3f s after it (progress interval %.3f s)" % (phase, latency, interval))
    assert latency < max(1.0, 3.0 * interval), (latency, interval)


def test_esc_while_sampling_motion(tmp_path):
    many_moving_objects()
    cancel_in("Sampling motion", tmp_path)
    assert "accel" not in _engine().LAST["stats"]   # never got to the build


@needs_renderer
def test_esc_while_building(tmp_path):
    big_scene()
    cancel_in("Building BVH", tmp_path)
    engine = _engine()
    assert "accel" not in engine.LAST["stats"]   # the build itself was stopped
    assert "render" not in engine.LAST["stats"]
    # Blender and the engine go on: the next render finishes
    bpy.context.scene.stbvh.samples = 1
    many_moving_objects(count=4, steps=3)
    assert run_render() is None
    assert engine.LAST["status"] == "finished", engine.LAST


def test_sampling_restores_the_frame_after_esc(tmp_path):
    sc = many_moving_objects(count=10)
    before = (sc.frame_current, sc.frame_subframe)
    m = np.array(bpy.data.objects["Box003"].matrix_world)
    cancel_in("Sampling motion", tmp_path)
    assert (sc.frame_current, sc.frame_subframe) == before
    np.testing.assert_allclose(np.array(bpy.data.objects["Box003"].matrix_world), m)
