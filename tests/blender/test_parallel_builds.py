"""Prototypes built side by side (``native.build_in_parallel``, issue 21's sync phase): the same trees as one build
after another, progress and Esc while they run, and Render > Threads 1 keeping one build at a time."""

import math

import bpy
import numpy as np
import pytest

import addon_testlib as lib
from test_addon_engine import needs_renderer
from test_instancing import export


def deforming_balls(sizes=(4, 3, 3, 2, 1)):
    """Icospheres of 20 * 4^s triangles under a Wave modifier, rising (deforming and moving: each an instance of
    a prototype of its own with vertex steps), 3 steps, and a rigid spinning cube (an instance of a prototype of its own)."""
    import bmesh
    sc = lib.fresh_scene((32, 24))
    lib.add_camera(sc, location=(0, -14, 0))
    for k, s in enumerate(sizes):
        bm = bmesh.new()
        bmesh.ops.create_icosphere(bm, subdivisions=s, radius=0.8)
        me = bpy.data.meshes.new("Ball%d" % k)
        bm.to_mesh(me)
        bm.free()
        ob = bpy.data.objects.new("Ball%d" % k, me)
        ob.location = (2.0 * k - 4.0, 0.0, 0.0)
        sc.collection.objects.link(ob)
        ob.modifiers.new("wave", "WAVE")
        lib.key_linear(ob, "location", [(1, 0.0), (2, 0.5)], index=2)  # moving too: split, so an instance
        lib.fixed(ob, 3)
    cube = lib.add_cube(sc, "Spinner", location=(0, 0, 2.5))
    lib.key_linear(cube, "rotation_euler", [(1, 0.0), (2, math.radians(90))], index=2)
    lib.fixed(cube, 3)
    sc.frame_set(1)
    return sc


def rays(n=4000, seed=3):
    rng = np.random.default_rng(seed)
    origins = np.zeros((n, 3), np.float32)
    origins[:, 1] = -14.0
    targets = np.stack([rng.uniform(-6, 6, n), np.zeros(n), rng.uniform(-2, 4, n)], 1).astype(np.float32)
    return origins, targets - origins, rng.uniform(0, 1, n).astype(np.float32)


def figures(accel):
    return {k: v for k, v in dict(accel.stats).items() if "seconds" not in k}


@needs_renderer
def test_builds_side_by_side_give_the_trees_of_one_after_another(monkeypatch):
    from stbvh_render import native
    stbvh = native.import_stbvh()
    sc = deforming_balls()
    ex = export(sc)
    assert len(ex.prototypes) >= 6
    assert native.build_workers(1, len(ex.prototypes)) == 1
    assert native.build_workers(2, len(ex.prototypes)) == 2
    assert native.build_workers(0, 1) == 1  # one build: Scene.build itself
    calls = []
    real = native.build_in_parallel
    monkeypatch.setattr(native, "build_in_parallel", lambda *a, **kw: calls.append(a[2]) or real(*a, **kw))
    one = native.build_accel(stbvh, ex, threads=1)
    assert calls == []  # Render > Threads 1: one build at a time
    fractions = []
    two = native.build_accel(stbvh, ex, threads=2, progress=lambda f: fractions.append(f) or True)
    assert calls == [2]
    assert all(0.0 <= f <= 1.0 for f in fractions)  # (small builds may end before the first poll)
    assert fractions == sorted(fractions)
    assert figures(one) == figures(two)
    o, d, t = rays()
    a, b = one.intersect(o, d, t), two.intersect(o, d, t)
    assert (a["geom_id"] >= 0).sum() > 300  # the rays see the scene
    for key in ("t", "u", "v", "geom_id", "prim_id", "inst_id"):
        assert np.array_equal(a[key], b[key]), key


@needs_renderer
def test_esc_during_builds_side_by_side_stops_them_all():
    from stbvh_render import native
    stbvh = native.import_stbvh()
    sc = deforming_balls(sizes=(6, 6, 5, 5))
    ex = export(sc)
    seen = []
    with pytest.raises(stbvh.Cancelled):
        native.build_accel(stbvh, ex, threads=2, progress=lambda f: seen.append(f) or len(seen) < 2)
    assert len(seen) == 2
    # nothing is left running: the same export builds again, to the end, as one build after another does
    assert figures(native.build_accel(stbvh, ex, threads=2)) == figures(native.build_accel(stbvh, ex, threads=1))


@needs_renderer
def test_a_failed_build_side_by_side_raises_as_scene_build_does():
    from stbvh_render import native
    stbvh = native.import_stbvh()
    scenes = []
    for k in range(3):
        s = stbvh.Scene()
        pos = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], np.float32) + k
        s.add_triangles(pos, np.array([[0, 1, 2]], np.int32))
        scenes.append((s, 1))
    with pytest.raises(MemoryError):
        native.build_in_parallel(stbvh, scenes, 2, lambda f: True, method="stbvh", width=8, threads=0,
                                 memory_limit=1)
    accels = native.build_in_parallel(stbvh, scenes, 2, lambda f: True, method="stbvh", width=8, threads=0)
    # each Accel in the order of its Scene: the ray over triangle k hits it in Accel k alone
    for k in range(3):
        for j, accel in enumerate(accels):
            hit = accel.intersect(np.array([[k + 0.2, k + 0.2, k + 1.0]], np.float32),
                                  np.array([[0, 0, -1]], np.float32), np.zeros(1, np.float32))
            assert (hit["geom_id"][0] == 0) == (j == k), (k, j)


@needs_renderer
def test_large_prototypes_are_built_alone(monkeypatch):
    """Prototypes above PARALLEL_MAX_PRIMITIVES are built one at a time with all threads (two large builds never
    hold their build memory at once); the others side by side; the trees are the same either way."""
    from stbvh_render import native
    stbvh = native.import_stbvh()
    sc = deforming_balls()
    ex = export(sc)
    sizes = sorted(len(p["triangles"]) for p in ex.prototypes)
    monkeypatch.setattr(native, "PARALLEL_MAX_PRIMITIVES", sizes[-2])  # the largest ball alone
    batches = []
    real = native.build_in_parallel
    monkeypatch.setattr(native, "build_in_parallel",
                        lambda stb, batch, *a, **kw: batches.append([n for _, n in batch]) or real(stb, batch, *a, **kw))
    mixed = native.build_accel(stbvh, ex, threads=2)
    assert len(batches) == 1 and sorted(batches[0]) == sizes[:-1]
    assert figures(mixed) == figures(native.build_accel(stbvh, ex, threads=1))
