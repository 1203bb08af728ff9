"""Portable kernels: the module is compiled for a baseline (x86-64-v2) and for AVX2 (x86-64-v3); the import picks
what the CPU runs, STBVH_KERNELS forces one, and both give bit-identical hits."""

import os
import subprocess
import sys

import numpy as np
import pytest

import stbvh
from stbvh import _cpu

BUILD_PY = os.path.dirname(os.path.dirname(os.path.abspath(stbvh.__file__)))
needs_avx2 = pytest.mark.skipif(_cpu.level() != "avx2", reason="this CPU cannot run the AVX2 variant")


def make_scene(native):
    """Moving and static triangles and moving curves, on the given native module."""
    rng = np.random.default_rng(7)
    s = native.Scene()
    for steps in (1, 2, 5, 17):
        n = 400
        base = rng.uniform(-3, 3, (n, 1, 3)) + rng.normal(0, 0.2, (n, 3, 3))
        pts = base.reshape(-1, 3)
        pos = []
        for k in range(steps):
            a = 3.0 * k / max(steps - 1, 1)
            c, si = np.cos(a), np.sin(a)
            pos.append(pts @ np.array([[c, -si, 0], [si, c, 0], [0, 0, 1]]).T + [0.1 * k, 0, 0])
        s.add_triangles(np.asarray(pos, np.float32), np.arange(3 * n, dtype=np.int32).reshape(-1, 3))
    v = rng.uniform(-3, 3, (2, 300, 3)).astype(np.float32)
    v[1] = v[0] + rng.normal(0, 0.3, (300, 3))
    seg = np.stack([np.arange(0, 300, 2), np.arange(1, 300, 2)], 1).astype(np.int32)
    s.add_curves(v, seg, np.full((2, 300), 0.03, np.float32))
    return s


def rays(n=12000, seed=3):
    rng = np.random.default_rng(seed)
    o = rng.uniform(-5, 5, (n, 3)).astype(np.float32)
    d = (rng.uniform(-2, 2, (n, 3)) - o).astype(np.float32)
    t = rng.uniform(0, 1, n).astype(np.float32)
    t[:1000] = 0.0
    t[1000:2000] = 1.0
    return o, d, t


@needs_avx2
@pytest.mark.parametrize("method,width", [("stbvh", 8), ("stbvh", 4), ("per_segment", 8), ("brute", 8)])
def test_baseline_and_avx2_hits_are_bit_identical(method, width):
    from stbvh import _native_avx2, _native_baseline
    o, d, t = rays()
    out = []
    for native in (_native_baseline, _native_avx2):
        accel = make_scene(native).build(method=method, width=width)
        out.append((accel.intersect(o, d, t), accel.occluded(o, d, t)))
    (a, occ_a), (b, occ_b) = out
    assert np.isfinite(a["t"]).sum() > 1200
    for key in ("t", "u", "v", "geom_id", "prim_id"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    np.testing.assert_array_equal(occ_a, occ_b)


def run_import(env_value):
    env = dict(os.environ, STBVH_KERNELS=env_value, PYTHONPATH=BUILD_PY)
    return subprocess.run([sys.executable, "-c", "import stbvh; print(stbvh.kernels, stbvh._native.__name__)"],
                          env=env, capture_output=True, text=True, timeout=120)


def test_env_var_forces_the_baseline():
    r = run_import("baseline")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["baseline", "stbvh._native_baseline"]


def test_auto_picks_the_best_the_cpu_runs():
    r = run_import("auto")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[0] == {"avx2": "avx2", "baseline": "baseline"}[_cpu.level()]


def test_bad_env_value_is_an_import_error():
    r = run_import("sse9")
    assert r.returncode != 0
    assert "STBVH_KERNELS must be" in r.stderr
