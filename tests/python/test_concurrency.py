"""Concurrency from Python (issue 10): two renders on two Accels from two threads, intersect on one Accel from
several threads at once, and a build while a render runs. Every result equals the same call made alone
(renders are deterministic for a seed, whatever the thread count)."""

import threading

import numpy as np

import stbvh

from test_render_api import LIGHTS, MATS, camera, small_scene


def _run_threads(fns):
    out, errors = [None] * len(fns), []

    def run(i):
        try:
            out[i] = fns[i]()
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(len(fns))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    return out


def _other_scene():
    s = small_scene()
    s.add_triangles(np.array([[-1, -1, 2], [1, -1, 2], [0, 1, 2.5]], np.float32), [[0, 1, 2]])
    return s


SETTINGS = {"samples": 4, "seed": 3, "threads": 2, "pass_seconds": 1e-3}


def test_two_renders_on_two_accels_from_two_threads():
    a, b = small_scene().build(), _other_scene().build()
    alone = [stbvh.render(a, camera(), MATS, LIGHTS, SETTINGS), stbvh.render(b, camera(), MATS, LIGHTS, SETTINGS)]
    together = _run_threads([lambda: stbvh.render(a, camera(), MATS, LIGHTS, SETTINGS),
                             lambda: stbvh.render(b, camera(), MATS, LIGHTS, SETTINGS)])
    for x, y in zip(alone, together):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(alone[0], alone[1])


def test_intersect_on_one_accel_from_four_threads():
    s = stbvh.Scene()
    rng = np.random.default_rng(2)
    p = rng.uniform(-5, 5, (3000, 3)).astype(np.float32)
    s.add_triangles(np.stack([p, p + 0.3]), np.arange(3000).reshape(-1, 3))
    a = s.build()
    o = rng.uniform(-6, 6, (4000, 3)).astype(np.float32)
    d = rng.normal(size=(4000, 3)).astype(np.float32)
    t = rng.random(4000).astype(np.float32)
    alone = a.intersect(o, d, t)
    results = _run_threads([lambda: a.intersect(o, d, t, threads=2) for _ in range(4)] +
                           [lambda: a.occluded(o, d, t) for _ in range(2)])
    for r in results[:4]:
        for k in ("t", "geom_id", "prim_id", "u", "v"):
            np.testing.assert_array_equal(r[k], alone[k])
    for m in results[4:]:
        np.testing.assert_array_equal(m, alone["geom_id"] >= 0)


def test_build_while_a_render_runs():
    a = small_scene().build()
    alone_img = stbvh.render(a, camera(), MATS, LIGHTS, SETTINGS)
    other = _other_scene()
    alone_stats = other.build(threads=2).stats
    img, built = _run_threads([lambda: stbvh.render(a, camera(), MATS, LIGHTS, dict(SETTINGS, samples=8)),
                               lambda: [other.build(threads=2) for _ in range(5)]])
    ref8 = stbvh.render(a, camera(), MATS, LIGHTS, dict(SETTINGS, samples=8))
    np.testing.assert_array_equal(img, ref8)
    for acc in built:
        assert acc.stats["nodes"] == alone_stats["nodes"] and acc.stats["bytes"] == alone_stats["bytes"]
    assert alone_img.shape == img.shape
