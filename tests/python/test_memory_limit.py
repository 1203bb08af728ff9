"""Memory limits: Scene.build refuses a scene whose own arrays plus estimated build bytes exceed memory_limit
(MemoryError giving estimate and limit), render refuses a film that with scene and tree exceeds
settings['memory_limit'], the build estimate stays above the measured peak, and a real std::bad_alloc during a
build (address space capped with RLIMIT_AS in a child process) is a MemoryError after which the process
lives and a smaller build works."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import stbvh


def _soup(n, steps=1, seed=0, curved=False):
    """n random triangles moving along a straight line (or, curved, along a parabola: the builder splits straight
    motion in time nowhere, since that cannot shrink its bounds, but curved motion as the estimate's worst case)."""
    rng = np.random.default_rng(seed)
    p = (rng.random((n * 3, 3)) * 10).astype(np.float32)
    v = (rng.random((1, 3)) * 0.5).astype(np.float32)
    w = np.float32(0.05) * v[:, ::-1] if curved else np.zeros_like(v)
    pos = np.stack([p + k * v + k * k * w for k in range(steps)]).astype(np.float32)
    return pos, np.arange(n * 3).reshape(-1, 3)


def test_over_the_limit_is_refused_with_estimate_and_limit():
    s = stbvh.Scene()
    s.add_triangles(*_soup(1000))
    with pytest.raises(MemoryError) as e:
        s.build(memory_limit=10_000)
    msg = str(e.value)
    assert "estimated" in msg and "memory limit" in msg and "10000 bytes" in msg, msg
    est = int(msg.split("(")[1].split(" bytes")[0])
    assert est > 10_000
    accel = s.build(memory_limit=est)  # exactly the estimate is allowed
    assert accel.stats["estimated_build_bytes"] + accel.stats["estimated_scene_bytes"] == est


def test_the_scene_arrays_alone_can_exceed_the_limit():
    # One triangle over a million (unused) vertices: the build itself needs ~64 KiB, the positions 12 MB.
    s = stbvh.Scene()
    pos = np.zeros((1, 1_000_000, 3), np.float32)
    pos[0, 1:3] = [[1, 0, 0], [0, 1, 0]]
    s.add_triangles(pos, [[0, 1, 2]])
    with pytest.raises(MemoryError, match=r"scene data 1\d{7} \+ build \d{5}\)"):
        s.build(memory_limit=4 << 20)
    st = s.build(memory_limit=0).stats
    assert st["estimated_build_bytes"] < 4 << 20 < 12_000_000 <= st["estimated_scene_bytes"], st


def test_the_film_alone_can_exceed_the_limit():
    s = stbvh.Scene()
    s.add_triangles(*_soup(20))
    accel = s.build()
    cam = {"type": "perspective", "transforms": np.eye(4), "width": 8, "height": 8}
    mats = {"base_color": [[0.8, 0.8, 0.8]], "emission": [[0, 0, 0]]}
    lights = [{"type": "world", "color": [1, 1, 1], "strength": 1.0}]
    limit = 4 << 20  # scene and tree are a few KiB; a 1024 x 1024 film is 48 MiB (4 floats x 3 copies)
    img = stbvh.render(accel, cam, mats, lights, {"samples": 1, "memory_limit": limit})
    assert img.shape == (8, 8, 4)
    big = dict(cam, width=1024, height=1024)
    with pytest.raises(MemoryError, match=r"render refused.*film 1024 x 1024 50331648 \+ scene data"):
        stbvh.render(accel, big, mats, lights, {"samples": 1, "memory_limit": limit})
    with pytest.raises(MemoryError, match=r"film 1024 x 1024 150994944"):  # AOVs: 12 floats per pixel
        stbvh.render(accel, big, mats, lights, {"samples": 1, "memory_limit": limit, "aovs": True})
    with pytest.raises(ValueError, match=r"settings\['memory_limit'\]"):
        stbvh.render(accel, cam, mats, lights, {"memory_limit": -1})
    # The default limit (half of physical memory) refuses the largest film the camera check allows.
    with pytest.raises(MemoryError, match="render refused"):
        stbvh.render(accel, dict(cam, width=65536, height=65536), mats, lights, {"samples": 1})


@pytest.mark.parametrize("bad", [-1, 1.5, "1GB", True])
def test_bad_memory_limit_values(bad):
    s = stbvh.Scene()
    s.add_triangles(*_soup(4))
    with pytest.raises(ValueError, match="memory_limit"):
        s.build(memory_limit=bad)


def test_default_limit_and_no_limit_build_normally():
    s = stbvh.Scene()
    s.add_triangles(*_soup(200))
    assert s.build().stats["primitives"] == 200
    assert s.build(memory_limit=0).stats["primitives"] == 200


SCENES = {
    "static": [(5000, 1)],
    "two_steps": [(5000, 2)],
    "nine_steps": [(3000, 9)],
    "65_steps": [(500, 65)],
    "mixed_10000_steps_and_static": [(20, 10000), (5000, 1)],
    "mixed_129_and_3": [(300, 129), (2000, 3)],
}


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("method,width", [("stbvh", 8), ("stbvh", 4), ("per_segment", 8)])
def test_estimate_is_above_the_measured_peak(name, method, width):
    if method == "per_segment" and name == "mixed_10000_steps_and_static":
        pytest.skip("9,999 trees of 5,020 primitives: minutes (the per-segment baseline's cost, not a test)")
    s = stbvh.Scene()
    for i, (n, steps) in enumerate(SCENES[name]):
        s.add_triangles(*_soup(n, steps, seed=i, curved=True))
    st = s.build(method=method, width=width).stats
    assert st["peak_build_bytes"] > 0
    assert st["estimated_build_bytes"] >= st["peak_build_bytes"], st
    # and not absurdly pessimistic for purely moving or static scenes (the limit must not refuse sane scenes)
    if len(SCENES[name]) == 1 and method == "stbvh":
        assert st["estimated_build_bytes"] <= 8 * st["peak_build_bytes"], st


@pytest.mark.parametrize("count,steps,turns", [(3000, 1, 0.0), (3000, 2, 0.0), (3000, 3, 0.0), (3000, 9, 1.0),
                                               (300, 33, 2.0), (3000, 33, 2.0)])
@pytest.mark.parametrize("width", [8, 4])
def test_estimate_is_above_the_peak_of_instances(count, steps, turns, width):
    # Instances take leaves of one primitive each: moving ones measured up to 425 bytes per instance segment (300
    # instances turning twice in 33 steps), above the 160 of triangles; before the estimate counted them apart it
    # was 0.85-0.98x the peak of such scenes at width 8.
    rng = np.random.default_rng(steps)
    p = stbvh.Scene()
    p.add_triangles(*_soup(20))
    proto = p.build()
    s = stbvh.Scene()
    for _ in range(count):
        m = np.tile(np.eye(4, dtype=np.float32), (steps, 1, 1))
        base, a0 = rng.uniform(-50, 50, 3), rng.uniform(0, 6)
        for k in range(steps):
            a = a0 + 2 * np.pi * turns * k / max(steps - 1, 1)
            m[k, :2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
            m[k, :3, 3] = base + (0.5 * k, 0, 0)
        s.add_instance(proto, m, time_range=(0.0, 1.0))
    st = s.build(width=width).stats
    assert st["estimated_build_bytes"] >= st["peak_build_bytes"], st
    assert st["estimated_build_bytes"] <= 8 * st["peak_build_bytes"], st


def test_estimate_is_above_the_peak_of_straight_motion():
    # Straight motion is not split in time for its own sake (BuildConfig count_linear_motion_once): the peak is far
    # below the estimate's worst case (every segment its own reference), which must still bound it, and below the
    # peak of the paper's count (every active segment counts, so leaves of straight motion look expensive).
    for steps in (9, 65):
        s = stbvh.Scene()
        s.add_triangles(*_soup(3000, steps))
        st = s.build().stats
        paper = s.build(count_linear_motion_once=False).stats
        assert 0 < st["peak_build_bytes"] <= st["estimated_build_bytes"], st
        assert st["peak_build_bytes"] * 2 < paper["peak_build_bytes"] <= paper["estimated_build_bytes"], (st, paper)


_CHILD = textwrap.dedent("""
    import resource, numpy as np, stbvh
    rng = np.random.default_rng(0)
    n = 1_500_000
    pos = (rng.random((n * 3, 3)) * 10).astype(np.float32)
    s = stbvh.Scene()
    s.add_triangles(pos, np.arange(n * 3).reshape(-1, 3))
    del pos
    with open("/proc/self/status") as f:
        vm = next(int(l.split()[1]) * 1024 for l in f if l.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (vm + 64 * 2**20, resource.RLIM_INFINITY))
    try:
        s.build(memory_limit=0, threads=1)
        print("BUILT")
    except MemoryError as e:
        print("MEMORYERROR", e)
    small = stbvh.Scene()
    small.add_triangles(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), [[0, 1, 2]])
    hit = small.build(threads=1).intersect([[0.2, 0.2, 1]], [[0, 0, -1]], [0.5])
    print("SMALL", float(hit["t"][0]))
""")


@pytest.mark.skipif("libasan" in os.environ.get("LD_PRELOAD", ""), reason="ASan reserves terabytes of address space")
def test_bad_alloc_during_build_is_memory_error_and_process_lives():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    r = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout
    assert "MEMORYERROR" in out and "Scene.build" in out, out + r.stderr[-2000:]
    assert "SMALL 1.0" in out, out
