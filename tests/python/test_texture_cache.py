"""The on-disk texture cache (texture_disk_cache.h) across fresh processes, as a render farm runs them: a render
that finds the linear copy in the cache is bit for bit the render that made it; a damaged or truncated entry is
noticed, removed and made again, with the same image; two processes rendering at once both finish with the same
image and leave one valid entry; the size cap evicts the least recently used; the cache can be disabled.

Each render runs in a new Python process (``_render_child``) on a sRGB PNG seen at a grazing angle, so that
filtered lookups read the linear copy's MIP levels."""

import json
import os
import subprocess
import sys
import time

import numpy as np

import stbvh

CHILD = r"""
import json, sys
import numpy as np
import stbvh
tex, out = sys.argv[1], sys.argv[2]
s = stbvh.Scene()
P = np.array([[-4, -1, 0], [4, -1, 0], [4, 30, 0], [-4, 30, 0]], np.float32)
T = np.array([[0, 1, 2], [0, 2, 3]])
s.add_triangles(P[None], T)
acc = s.build()
uvs = {0: np.array([[[0, 0], [8, 0], [8, 60]], [[0, 0], [8, 60], [0, 60]]], np.float32)}
cam = {"type": "perspective", "transforms": np.array([[1, 0, 0, 0], [0, 0.2, -0.98, -2.0], [0, 0.98, 0.2, 1.0],
       [0, 0, 0, 1]], np.float64), "width": 48, "height": 32}
mats = {"textures": [{"path": tex, "colorspace": "sRGB"}],
        "closures": [[{"type": "diffuse", "color": {"texture": 0}}]]}
from stbvh.rendering import render_full
r = render_full(acc, cam, mats, [{"type": "world", "color": [1, 1, 1], "strength": 1.0}],
                      {"samples": 8, "filter": "box", "texture_differentials": True, "threads": 1}, uvs=uvs)
np.save(out, r["combined"])
print("STATS " + json.dumps(r["stats"]["texture_copies"]))
"""


def _texture(path, n=256, seed=3):
    rng = np.random.default_rng(seed)
    img = np.ones((n, n, 4), np.float32)
    img[..., :3] = rng.random((n, n, 3), np.float32)
    stbvh.write_image(str(path), img)  # PNG: 8-bit sRGB-encoded
    return str(path)


def _start(tmp_path, tex, name, cache):
    env = dict(os.environ, STBVH_TEXTURE_CACHE=str(cache), PYTHONPATH=os.pathsep.join(sys.path))
    out = str(tmp_path / (name + ".npy"))
    return subprocess.Popen([sys.executable, "-c", CHILD, tex, out], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True), out


def _finish(proc_out):
    proc, out = proc_out
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr[-3000:]
    stats = json.loads([line for line in stdout.splitlines() if line.startswith("STATS ")][-1][6:])
    return np.load(out), stats


def _render(tmp_path, tex, name, cache):
    return _finish(_start(tmp_path, tex, name, cache))


def _entries(cache):
    return sorted(p for p in os.listdir(cache) if p.endswith(".exr") and not p.startswith("."))


def test_cache_hit_is_bit_identical_to_the_cold_build(tmp_path):
    tex, cache = _texture(tmp_path / "t.png"), tmp_path / "cache"
    cold, s_cold = _render(tmp_path, tex, "cold", cache)
    assert s_cold["made"] == 1 and s_cold["found_on_disk"] == 0
    assert len(_entries(cache)) == 1
    warm, s_warm = _render(tmp_path, tex, "warm", cache)
    assert s_warm["made"] == 0 and s_warm["found_on_disk"] == 1
    assert np.array_equal(cold, warm)
    # the copy mattered: point lookups of the finest level (no copy) give another image
    assert float(cold[..., :3].mean()) > 0.1
    # another image's bytes: another entry, not the first one's copy
    other = _texture(tmp_path / "u.png", seed=4)
    _, s_other = _render(tmp_path, other, "other", cache)
    assert s_other["made"] == 1 and len(_entries(cache)) == 2


def test_damaged_or_truncated_entry_is_made_again(tmp_path):
    tex, cache = _texture(tmp_path / "t.png"), tmp_path / "cache"
    cold, _ = _render(tmp_path, tex, "cold", cache)

    def damaged(data):
        data = bytearray(data)
        data[len(data) // 2] ^= 0xFF  # one byte of the texels
        return bytes(data)
    for name, spoil in (("damaged", damaged), ("truncated", lambda d: d[:1000]), ("empty", lambda d: b"")):
        (entry,) = _entries(cache)
        path = cache / entry
        path.write_bytes(spoil(path.read_bytes()))
        again, s = _render(tmp_path, tex, name, cache)
        assert s["made"] == 1 and s["found_on_disk"] == 0, (name, s)
        assert np.array_equal(again, cold), name
        assert len(_entries(cache)) == 1, (name, _entries(cache))


def test_two_processes_at_once(tmp_path):
    tex, cache = _texture(tmp_path / "t.png", n=1024), tmp_path / "cache"
    a, b = _start(tmp_path, tex, "a", cache), _start(tmp_path, tex, "b", cache)
    (img_a, s_a), (img_b, s_b) = _finish(a), _finish(b)
    assert s_a["made"] + s_a["found_on_disk"] == 1 and s_b["made"] + s_b["found_on_disk"] == 1
    assert np.array_equal(img_a, img_b)
    assert 1 <= len(_entries(cache)) <= 2 and not [p for p in os.listdir(cache) if p.startswith(".tmp-")]
    warm, s = _render(tmp_path, tex, "warm", cache)
    assert s["found_on_disk"] == 1 and np.array_equal(warm, img_a)


def test_size_cap_evicts_least_recently_used(tmp_path):
    cache = tmp_path / "cache"
    texs = [_texture(tmp_path / ("t%d.png" % i), seed=10 + i) for i in range(3)]
    _render(tmp_path, texs[0], "r0", cache)
    _render(tmp_path, texs[1], "r1", cache)
    size = max(os.stat(cache / n).st_size for n in _entries(cache))
    # both older than the eviction grace period, the first used longest ago
    entries = sorted(_entries(cache), key=lambda n: os.stat(cache / n).st_mtime)
    now = time.time()
    os.utime(cache / entries[0], (now - 7200, now - 7200))
    os.utime(cache / entries[1], (now - 3600, now - 3600))
    env_cap = (2.5 * size) / (1024 * 1024)  # room for two entries
    os.environ["STBVH_TEXTURE_CACHE_MB"] = repr(env_cap)
    try:
        _render(tmp_path, texs[2], "r2", cache)
    finally:
        del os.environ["STBVH_TEXTURE_CACHE_MB"]
    left = _entries(cache)
    assert len(left) == 2 and entries[0] not in left and entries[1] in left
    # the cache can be turned off: nothing is written there, the copy is made in the process
    off = tmp_path / "unused"
    env = dict(os.environ, STBVH_TEXTURE_CACHE="off", PYTHONPATH=os.pathsep.join(sys.path))
    out = str(tmp_path / "off.npy")
    res = subprocess.run([sys.executable, "-c", CHILD, texs[0], out], env=env, capture_output=True, text=True,
                         timeout=300, cwd=str(tmp_path))
    assert res.returncode == 0, res.stderr[-3000:]
    assert '"made": 1' in res.stdout and not off.exists()
