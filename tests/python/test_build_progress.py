"""Scene.build(progress=...): progress reports, cancel with stbvh.Cancelled, exceptions, same tree."""

import numpy as np
import pytest

import stbvh


def soup(n=60000, steps=5, seed=0):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-50, 50, (n, 1, 3))
    tris = centres + rng.normal(0, 0.5, (n, 3, 3))
    drift = rng.normal(0, 1, (n, 1, 3))
    pos = np.stack([(tris + drift * k).reshape(-1, 3) for k in range(steps)]).astype(np.float32)
    scene = stbvh.Scene()
    scene.add_triangles(pos, np.arange(3 * n, dtype=np.int32).reshape(n, 3))
    return scene


def rays(n=2000, seed=1):
    rng = np.random.default_rng(seed)
    org = rng.uniform(-60, 60, (n, 3)).astype(np.float32)
    d = rng.normal(size=(n, 3)).astype(np.float32)
    return org, d / np.linalg.norm(d, axis=1, keepdims=True), rng.uniform(0, 1, n).astype(np.float32)


def test_progress_reports_and_the_tree_is_the_same():
    scene = soup()
    seen = []
    accel = scene.build(threads=1, progress=lambda f: seen.append(f))
    plain = scene.build(threads=1)
    assert seen, "a build of this size takes several 50 ms intervals"
    assert all(0.0 <= f < 1.0 for f in seen) and seen == sorted(seen)
    a, b = accel.intersect(*rays()), plain.intersect(*rays())
    np.testing.assert_array_equal(a["prim_id"], b["prim_id"])
    np.testing.assert_array_equal(a["t"], b["t"])
    assert accel.stats["nodes"] == plain.stats["nodes"]


def test_false_cancels_and_a_later_build_works():
    scene = soup()
    calls = []
    with pytest.raises(stbvh.Cancelled):
        scene.build(threads=1, progress=lambda f: (calls.append(f), len(calls) < 2)[1])
    assert len(calls) >= 2  # the root's split search runs before the first check
    assert issubclass(stbvh.Cancelled, Exception)
    assert scene.build(method="brute").stats["primitives"] == 60000


def test_none_does_not_cancel():
    assert soup(n=2000).build(progress=lambda f: None).stats["primitives"] == 2000


def test_callback_exception_stops_the_build_and_propagates():
    def boom(f):
        raise KeyError("from the callback")
    with pytest.raises(KeyError, match="from the callback"):
        soup().build(threads=1, progress=boom)


def test_progress_must_be_callable():
    with pytest.raises(ValueError, match="progress must be callable"):
        soup(n=10).build(progress=3)
