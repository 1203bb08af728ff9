"""The Python contract of stbvh.Scene / Accel (DESIGN.md): shapes, results against brute force, stats,
and ValueErrors that name the bad argument and element."""

import math

import numpy as np
import pytest

import stbvh


def spinning_quads(steps, n=200, turns=0.5, seed=0):
    """n small triangles on a ring, turning `turns` times about z over the shutter, sampled at `steps`."""
    rng = np.random.default_rng(seed)
    ang = rng.uniform(0, 2 * np.pi, n)
    centers = np.stack([np.cos(ang), np.sin(ang), rng.uniform(-0.2, 0.2, n)], 1) * 2.0
    tri = centers[:, None, :] + rng.normal(0, 0.05, (n, 3, 3))
    pts = tri.reshape(-1, 3)
    pos = []
    for k in range(steps):
        a = 2 * np.pi * turns * (k / max(steps - 1, 1))
        c, s = math.cos(a), math.sin(a)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        pos.append(pts @ R.T)
    return np.asarray(pos, np.float32), np.arange(3 * n, dtype=np.int32).reshape(-1, 3)


def random_rays(n, seed=1):
    rng = np.random.default_rng(seed)
    org = rng.uniform(-4, 4, (n, 3)).astype(np.float32)
    target = rng.uniform(-2, 2, (n, 3)).astype(np.float32)
    times = rng.uniform(0, 1, n).astype(np.float32)
    times[: n // 10] = 0.0
    times[n // 10 : n // 5] = 1.0
    return org, (target - org).astype(np.float32), times


@pytest.fixture(scope="module")
def scene():
    s = stbvh.Scene()
    for steps in (1, 2, 3, 17, 33):
        p, t = spinning_quads(steps, seed=steps)
        s.add_triangles(p, t)
    p, t = spinning_quads(9, seed=99)
    s.add_triangles(p, t, time_range=(0.25, 0.75))
    return s


@pytest.mark.parametrize("method,width", [("stbvh", 8), ("stbvh", 4), ("per_segment", 8), ("per_segment", 4)])
def test_intersect_equals_brute_force(scene, method, width):
    accel = scene.build(method=method, width=width)
    brute = scene.build(method="brute")
    o, d, t = random_rays(20000)
    a, b = accel.intersect(o, d, t), brute.intersect(o, d, t)
    assert np.isfinite(a["t"]).sum() > 1000
    for key in ("t", "u", "v", "geom_id", "prim_id"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    np.testing.assert_array_equal(accel.occluded(o, d, t), np.isfinite(b["t"]))


def test_result_layout_and_misses(scene):
    accel = scene.build()
    o = np.array([[0, 0, 10], [0, 0, 10]], np.float32)
    d = np.array([[0, 0, 1], [0, 1, 0]], np.float32)  # both point away from everything
    h = accel.intersect(o, d, np.zeros(2, np.float32))
    assert h["t"].dtype == np.float32 and h["geom_id"].dtype == np.int32
    assert np.all(np.isinf(h["t"])) and np.all(h["geom_id"] == -1) and np.all(h["prim_id"] == -1)
    assert h["Ng"].shape == (2, 3)


def test_lifetime_is_half_open(scene):
    """Geometry 5 lives in [0.25, 0.75): hit at 0.25, gone at 0.75 and before 0.25."""
    s = stbvh.Scene()
    quad = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    s.add_triangles(np.stack([quad, quad]), np.array([[0, 1, 2], [0, 2, 3]]), time_range=(0.25, 0.75))
    for method in ("stbvh", "per_segment", "brute"):
        a = s.build(method=method)
        o = np.tile(np.float32([0.1, 0.2, 5]), (4, 1))
        d = np.tile(np.float32([0, 0, -1]), (4, 1))
        h = a.intersect(o, d, np.float32([0.0, 0.25, 0.7499, 0.75]))
        assert list(np.isfinite(h["t"])) == [False, True, True, False], method


def test_tnear_tfar_clip(scene):
    s = stbvh.Scene()
    quad = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    s.add_triangles(quad, np.array([[0, 1, 2], [0, 2, 3]]))
    a = s.build()
    o = np.float32([[0.1, 0.2, 5]] * 3)
    d = np.float32([[0, 0, -1]] * 3)
    h = a.intersect(o, d, np.zeros(3, np.float32), tnear=np.float32([0, 5.5, 0]), tfar=np.float32([10, 10, 4.9]))
    assert list(np.isfinite(h["t"])) == [True, False, False]
    assert h["t"][0] == pytest.approx(5.0)


def test_stats_figures(scene):
    st = scene.build(method="stbvh").stats
    ps = scene.build(method="per_segment").stats
    for key in ("bytes", "nodes", "spatial_nodes", "temporal_nodes", "leaves", "sah_cost", "build_seconds",
                "peak_build_bytes", "primitives", "segments"):
        assert key in st
    assert st["primitives"] == 6 * 200
    assert st["segments"] == 200 * (1 + 1 + 2 + 16 + 32 + 8)
    assert st["nodes"] == st["static_nodes"] + st["spatial_nodes"] + st["temporal_nodes"]
    assert st["temporal_nodes"] > 0, "curved motion with 33 steps should produce temporal splits"
    assert ps["temporal_nodes"] == 0 and ps["trees"] == 32
    assert st["bytes"] < ps["bytes"]
    assert st["peak_build_bytes"] >= st["bytes"]


def test_build_config_keywords(scene):
    a = scene.build(temporal_splits=False)
    assert a.stats["temporal_nodes"] == 0
    b = scene.build(**{"lambda": 1.0, "theta": 0.5, "max_leaf_size": 4, "sequential_temporal": True})
    assert b.stats["nodes"] > 0
    with pytest.raises(ValueError, match="unknown build setting 'bogus'"):
        scene.build(bogus=1)
    with pytest.raises(ValueError, match="width must be 4 or 8"):
        scene.build(width=6)
    with pytest.raises(ValueError, match="method must be"):
        scene.build(method="kd")


def test_threads_give_identical_results(scene):
    o, d, t = random_rays(5000, seed=5)
    one = scene.build(threads=1).intersect(o, d, t, threads=1)
    two = scene.build(threads=2).intersect(o, d, t)
    np.testing.assert_array_equal(one["t"], two["t"])
    np.testing.assert_array_equal(one["prim_id"], two["prim_id"])


def test_adding_after_build_keeps_built_accels_unchanged():
    s = stbvh.Scene()
    p, t = spinning_quads(2, n=10)
    s.add_triangles(p, t)
    a = s.build()
    s.add_triangles(p + np.float32(10), t)
    assert a.stats["primitives"] == 10
    assert s.build().stats["primitives"] == 20


def test_many_and_odd_step_counts():
    """1000 steps, 3 steps, 1 step: any integer works (no power-of-two rule, no cap at 129)."""
    s = stbvh.Scene()
    for steps in (1000, 3, 1):
        p, t = spinning_quads(steps, n=30, turns=2.0, seed=steps)
        s.add_triangles(p, t)
    o, d, tm = random_rays(5000, seed=9)
    a, b = s.build().intersect(o, d, tm), s.build(method="brute").intersect(o, d, tm)
    np.testing.assert_array_equal(a["prim_id"], b["prim_id"])
    np.testing.assert_array_equal(a["t"], b["t"])


def test_curves_equal_brute_force():
    rng = np.random.default_rng(3)
    s = stbvh.Scene()
    strands, seg = 50, 6
    base = rng.uniform(-1, 1, (strands, 1, 3))
    pts = base + np.linspace(0, 1, seg + 1)[None, :, None] * np.float64([0, 0, 1])
    steps = 5
    pos = np.stack([(pts + 0.3 * np.sin(k + pts[..., 2:3] * 3)).reshape(-1, 3) for k in range(steps)]).astype(np.float32)
    idx = np.array([[i * (seg + 1) + j, i * (seg + 1) + j + 1] for i in range(strands) for j in range(seg)])
    radii = np.full(pos.shape[1], 0.03, np.float32)
    s.add_curves(pos, idx, radii)
    o, d, t = random_rays(20000, seed=4)
    a, b = s.build().intersect(o, d, t), s.build(method="brute").intersect(o, d, t)
    assert np.isfinite(b["t"]).sum() > 100
    np.testing.assert_array_equal(a["t"], b["t"])
    np.testing.assert_array_equal(a["prim_id"], b["prim_id"])


# ---------------------------------------------------------------------------------------------- bad input


def quad():
    return np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0]], np.float32), np.array([[0, 1, 2]])


@pytest.mark.parametrize(
    "positions,triangles,kwargs,message",
    [
        (np.zeros((0, 3, 3), np.float32), [[0, 1, 2]], {}, r"steps must be >= 1"),
        (np.zeros((2, 3, 2), np.float32), [[0, 1, 2]], {}, r"positions must have shape"),
        (np.array([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]], np.float32), [[0, 1, 2]], {}, r"positions\[0, 1\]"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]], np.float32), [[0, 1, 2]], {}, r"finite"),
        (quad()[0], [[0, 1, 3]], {}, r"triangles\[0, 2\] = 3"),
        (quad()[0], [[0, -1, 2]], {}, r"triangles\[0, 1\] = -1"),
        (quad()[0], [[0, 1]], {}, r"triangles must have shape \[count, 3\]"),
        (quad()[0], np.array([[0.0, 1.0, 2.0]]), {}, r"integer dtype"),
        (quad()[0], [[0, 1, 2]], {"time_range": (0.5, 0.2)}, r"time_range must satisfy"),
        (quad()[0], [[0, 1, 2]], {"time_range": (-0.1, 1.0)}, r"time_range must satisfy"),
        (quad()[0], [[0, 1, 2]], {"time_range": (0.0, 1.5)}, r"time_range must satisfy"),
        (quad()[0], [[0, 1, 2]], {"time_range": (0.3, 0.3)}, r"time_range must satisfy"),
        (quad()[0], [[0, 1, 2]], {"materials": [0, 1]}, r"materials must have shape \[1\]"),
        (quad()[0], [[0, 1, 2]], {"materials": [-2]}, r"materials must be >= 0"),
    ],
)
def test_bad_triangles_raise_value_error(positions, triangles, kwargs, message):
    s = stbvh.Scene()
    with pytest.raises(ValueError, match=message):
        s.add_triangles(positions, np.asarray(triangles), **kwargs)
    assert s.num_geometries == 0, "a rejected geometry must not be added"


def test_bad_curves_raise_value_error():
    s = stbvh.Scene()
    p = np.zeros((2, 3), np.float32)
    with pytest.raises(ValueError, match=r"radii must have shape"):
        s.add_curves(p, np.array([[0, 1]]), np.ones(3, np.float32))
    with pytest.raises(ValueError, match=r"radii must be finite and >= 0: radii\[1\]"):
        s.add_curves(p, np.array([[0, 1]]), np.float32([0.1, -1]))
    with pytest.raises(ValueError, match=r"segments\[0, 1\] = 2"):
        s.add_curves(p, np.array([[0, 2]]), np.float32([0.1, 0.1]))


def test_bad_rays_raise_value_error(scene):
    a = scene.build()
    o, d, t = random_rays(10)
    with pytest.raises(ValueError, match=r"times must lie in \[0, 1\]: times\[3\]"):
        tt = t.copy()
        tt[3] = 1.5
        a.intersect(o, d, tt)
    with pytest.raises(ValueError, match=r"times must lie in \[0, 1\]: times\[0\]"):
        tt = t.copy()
        tt[0] = np.nan
        a.intersect(o, d, tt)
    with pytest.raises(ValueError, match=r"origins must have shape \[N, 3\]"):
        a.intersect(o[:, :2], d, t)
    with pytest.raises(ValueError, match=r"directions must have shape \[10, 3\]"):
        a.occluded(o, d[:5], t)
    with pytest.raises(ValueError, match=r"directions must be finite and non-zero: directions\[2\]"):
        dd = d.copy()
        dd[2] = 0
        a.intersect(o, dd, t)
    with pytest.raises(ValueError, match=r"times must be a scalar or have shape \[10\]"):
        a.intersect(o, d, t[:3])


def test_temporal_splits_only_where_motion_needs_them():
    """Linear (2-step) and static geometry never gets temporal splits; a spinning 33-step ring does."""
    s = stbvh.Scene()
    p, t = spinning_quads(2, n=300, turns=0.02, seed=1)
    s.add_triangles(p, t)
    p, t = spinning_quads(1, n=300, seed=2)
    s.add_triangles(p + np.float32(5), t)
    assert s.build().stats["temporal_nodes"] == 0
    p, t = spinning_quads(33, n=300, turns=1.0, seed=3)
    s.add_triangles(p + np.float32(-5), t)
    assert s.build().stats["temporal_nodes"] > 0


def test_static_geometry_gets_static_nodes():
    """Subtrees that do not move are stored as static nodes (boxes only, no deltas)."""
    s = stbvh.Scene()
    p, t = spinning_quads(1, n=4000, seed=7)
    s.add_triangles(p, t)
    p, t = spinning_quads(9, n=500, turns=0.5, seed=8)
    s.add_triangles(p + np.float32(6), t)
    st = s.build().stats
    assert st["static_nodes"] > 0 and st["spatial_nodes"] > 0


def test_spatial_split_keywords():
    """Spatial splits (on by default) reference long thin static triangles more than once, within spatial_budget;
    off, every triangle is referenced once; hits equal brute force either way; bad values raise ValueError."""
    rng = np.random.default_rng(5)
    n = 3000
    centre = rng.uniform(-1, 1, (n, 1, 3))
    along = rng.normal(size=(n, 1, 3))
    along *= rng.uniform(0.25, 1.0, (n, 1, 1)) / np.linalg.norm(along, axis=2, keepdims=True)
    side = np.cross(along, rng.normal(size=(n, 1, 3)))
    side *= 0.01 / np.linalg.norm(side, axis=2, keepdims=True)
    p = np.concatenate([centre - along, centre + along, centre + side], axis=1).reshape(-1, 3).astype(np.float32)
    s = stbvh.Scene()
    s.add_triangles(p, np.arange(3 * n, dtype=np.int32).reshape(-1, 3))
    on = s.build(spatial_min_refs=16, spatial_budget=1.5)
    off = s.build(spatial_splits=False)
    assert off.stats["leaf_refs"] == n
    assert n < on.stats["leaf_refs"] <= 1.5 * n
    org = rng.uniform(-1, 1, (2000, 3)).astype(np.float32)
    d = rng.normal(size=(2000, 3)).astype(np.float32)
    t = rng.uniform(0, 1, 2000).astype(np.float32)
    brute = s.build(method="brute").intersect(org, d, t)
    assert (brute["prim_id"] >= 0).sum() > 500
    for accel in (on, off):
        hits = accel.intersect(org, d, t)
        for key in ("t", "prim_id", "u", "v"):
            np.testing.assert_array_equal(hits[key], brute[key])
    for bad, message in (({"spatial_budget": 0.5}, "spatial_budget"), ({"spatial_node_overlap": 2.0}, "spatial_node_overlap"),
                         ({"spatial_min_refs": 1}, "spatial_min_refs")):
        with pytest.raises(ValueError, match=message):
            s.build(**bad)
