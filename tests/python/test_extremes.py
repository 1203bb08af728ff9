"""Scale and extremes (issue 10): empty scene, one degenerate triangle, axis-parallel rays along box faces,
times 0 and 1 and every step time with its float neighbours, tnear == tfar at the exact hit distance, rays
of length 0 (rejected), one geometry with 10,000 steps, 100,000 one-triangle geometries. Every case is
checked against brute force hit for hit (t, u, v, ids bit for bit); the scale cases print their figures."""

import time

import numpy as np
import pytest

import stbvh

METHODS = [("stbvh", 8), ("stbvh", 4), ("per_segment", 8)]


def _same(a, b):
    for k in ("geom_id", "prim_id"):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    hit = a["geom_id"] >= 0
    for k in ("t", "u", "v"):
        np.testing.assert_array_equal(a[k][hit], b[k][hit], err_msg=k)


def _check_all(scene, o, d, t, tnear=0.0, tfar=np.inf):
    brute = scene.build(method="brute")
    ref = brute.intersect(o, d, t, tnear, tfar)
    occ = brute.occluded(o, d, t, tnear, tfar)
    np.testing.assert_array_equal(occ, ref["geom_id"] >= 0)
    for method, width in METHODS:
        a = scene.build(method=method, width=width)
        _same(a.intersect(o, d, t, tnear, tfar), ref)
        np.testing.assert_array_equal(a.occluded(o, d, t, tnear, tfar), occ)
    return ref


def _rays(n, seed, lo=-2.0, hi=2.0):
    rng = np.random.default_rng(seed)
    o = rng.uniform(lo, hi, (n, 3)).astype(np.float32) + np.float32([0, 0, 5])
    d = (rng.uniform(-0.3, 0.3, (n, 3)) + [0, 0, -1]).astype(np.float32)
    return o, d, rng.random(n).astype(np.float32)


@pytest.mark.parametrize("method,width", METHODS + [("brute", 8)])
def test_empty_scene(method, width):
    a = stbvh.Scene().build(method=method, width=width)
    o, d, t = _rays(16, 0)
    r = a.intersect(o, d, t)
    assert (r["geom_id"] == -1).all() and np.isinf(r["t"]).all()
    assert not a.occluded(o, d, t).any()
    assert a.stats["primitives"] == 0


@pytest.mark.parametrize("verts", [
    [[0, 0, 0], [0, 0, 0], [0, 0, 0]],          # a point
    [[0, 0, 0], [1, 1, 0], [2, 2, 0]],          # collinear
    [[0, 0, 0], [1, 0, 0], [1, 0, 0]],          # repeated vertex
])
def test_one_degenerate_triangle(verts):
    s = stbvh.Scene()
    s.add_triangles(np.array(verts, np.float32), [[0, 1, 2]])
    o, d, t = _rays(200, 1)
    # plus rays aimed exactly at the vertices
    v = np.array(verts, np.float32)
    o = np.vstack([o, v + [0, 0, 5]]).astype(np.float32)
    d = np.vstack([d, np.tile([0, 0, -1], (3, 1))]).astype(np.float32)
    t = np.concatenate([t, np.zeros(3, np.float32)])
    ref = _check_all(s, o, d, t)
    assert (ref["geom_id"] == -1).all(), "a degenerate triangle has no area to hit"


def _grid(m=6, steps=3, lifetime=(0.0, 1.0)):
    xs = np.linspace(-2, 2, m + 1, dtype=np.float32)
    X, Y = np.meshgrid(xs, xs)
    base = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size, np.float32)], 1)
    tris = []
    for j in range(m):
        for i in range(m):
            a = j * (m + 1) + i
            tris += [[a, a + 1, a + m + 2], [a, a + m + 2, a + m + 1]]
    pos = np.stack([base + np.float32([0.1 * k, 0.05 * k, 0.2 * np.sin(k)]) for k in range(steps)])
    return pos, np.array(tris), lifetime


def test_axis_parallel_rays_on_vertices_and_box_faces():
    s = stbvh.Scene()
    pos, tris, _ = _grid(steps=1)
    s.add_triangles(pos, tris)
    tilted = pos[0] @ np.array([[1, 0, 0], [0, 0.8, 0.6], [0, -0.6, 0.8]], np.float32).T
    s.add_triangles(tilted + np.float32([0, 0, 3]), tris)
    v = np.vstack([pos[0], tilted + [0, 0, 3]]).astype(np.float32)
    o, d = [], []
    for axis in range(3):
        for sign in (1, -1):
            dirv = np.zeros(3, np.float32)
            dirv[axis] = sign
            o.append(v - 10 * dirv)  # through every vertex (on every box face)
            d.append(np.tile(dirv, (len(v), 1)))
    o, d = np.vstack(o).astype(np.float32), np.vstack(d).astype(np.float32)
    t = np.zeros(len(o), np.float32)
    ref = _check_all(s, o, d, t)
    assert (ref["geom_id"] >= 0).sum() > len(o) // 4


def _step_times(steps, lifetime):
    t0, t1 = lifetime
    segs = max(steps - 1, 1)
    ts = [t0 + k * (t1 - t0) / segs for k in range(segs + 1)] + [0.0, 1.0, 0.5, 0.25, 0.75]
    out = set()
    for x in np.float32(ts):
        out |= {x, np.nextafter(x, np.float32(0)), np.nextafter(x, np.float32(1))}
    return np.array(sorted(v for v in out if 0 <= v <= 1), np.float32)


def test_times_at_every_step_split_and_lifetime_end_and_neighbours():
    s = stbvh.Scene()
    for steps, life in ((7, (0.2, 0.9)), (2, (0.0, 1.0)), (130, (0.0, 0.5)), (1, (0.5, 1.0))):
        pos, tris, _ = _grid(m=4, steps=steps)
        s.add_triangles(pos + np.float32([0, 0, 0.3 * steps % 1]), tris, time_range=life)
    times = np.concatenate([_step_times(st, lf) for st, lf in ((7, (0.2, 0.9)), (2, (0, 1)), (130, (0, 0.5)),
                                                                 (1, (0.5, 1.0)))])
    rng = np.random.default_rng(3)
    n = len(times) * 4
    o = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), np.full(n, 5.0)]).astype(np.float32)
    d = np.tile(np.float32([0, 0, -1]), (n, 1))
    ref = _check_all(s, o, d, np.repeat(times, 4))
    assert (ref["geom_id"] >= 0).mean() > 0.3


def test_tnear_equal_tfar_at_the_exact_hit_distance():
    s = stbvh.Scene()
    pos, tris, _ = _grid(m=5, steps=4)
    s.add_triangles(pos, tris)
    o, d, t = _rays(400, 4)
    first = s.build(method="brute").intersect(o, d, t)
    hit = first["geom_id"] >= 0
    o, d, t, dist = o[hit], d[hit], t[hit], first["t"][hit]
    ref = _check_all(s, o, d, t, dist, dist)  # the hit lies exactly at tnear == tfar
    np.testing.assert_array_equal(ref["t"], dist)
    nxt = np.nextafter(dist, np.float32(np.inf))
    _check_all(s, o, d, t, nxt, nxt)  # one ulp further: whatever brute force says, every BVH agrees


@pytest.mark.parametrize("direction", [[0, 0, 0], [0.0, -0.0, 0.0]])
def test_zero_length_direction_is_rejected(direction):
    a = stbvh.Scene().build()
    with pytest.raises(ValueError, match=r"directions\[1\]"):
        a.intersect([[0, 0, 0], [0, 0, 0]], [[0, 0, 1], direction], [0.5, 0.5])


def test_one_geometry_with_10000_steps():
    steps = 10_000
    pos, tris, _ = _grid(m=3, steps=1)
    k = np.arange(steps, dtype=np.float32)[:, None, None]
    moving = pos[0][None] + np.concatenate([np.sin(k * 0.01), np.cos(k * 0.013), 0.1 * np.sin(k * 0.1)], 2)
    s = stbvh.Scene()
    s.add_triangles(moving.astype(np.float32), tris)
    t0 = time.perf_counter()
    a = s.build()
    st = a.stats
    print(f"\n10,000 steps x {len(tris)} triangles: build {time.perf_counter() - t0:.2f} s, {st['bytes']} bytes, "
          f"{st['temporal_nodes']} temporal nodes, estimate {st['estimated_build_bytes']} >= peak "
          f"{st['peak_build_bytes']}")
    assert st["segments"] == len(tris) * (steps - 1)
    assert st["estimated_build_bytes"] >= st["peak_build_bytes"]
    o, d, t = _rays(500, 5)
    times = np.concatenate([t, np.arange(0, steps, 997, dtype=np.float32) / np.float32(steps - 1)])
    o, d = np.resize(o, (len(times), 3)), np.resize(d, (len(times), 3))
    brute = s.build(method="brute")
    _same(a.intersect(o, d, times), brute.intersect(o, d, times))


def test_100000_one_triangle_geometries():
    n = 100_000
    rng = np.random.default_rng(6)
    centres = rng.uniform(-50, 50, (n, 3)).astype(np.float32)
    tri = np.array([[0, 0, 0], [0.3, 0, 0], [0, 0.3, 0]], np.float32)
    s = stbvh.Scene()
    t0 = time.perf_counter()
    idx = np.array([[0, 1, 2]])
    for c in centres:
        s.add_triangles(tri + c, idx)
    t_add = time.perf_counter() - t0
    t0 = time.perf_counter()
    a = s.build()
    t_build = time.perf_counter() - t0
    print(f"\n100,000 one-triangle geometries: add {t_add:.2f} s, build {t_build:.2f} s, {a.stats['bytes']} bytes")
    assert s.num_geometries == n and a.stats["primitives"] == n
    o = centres[:300] + np.float32([0.05, 0.05, 5])
    d = np.tile(np.float32([0, 0, -1]), (300, 1))
    t = np.zeros(300, np.float32)
    r = a.intersect(o, d, t)
    _same(r, s.build(method="brute").intersect(o, d, t))
    assert (r["geom_id"] >= 0).all()
