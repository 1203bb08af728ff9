"""Property fuzzer of the scene-dump loader (``stbvh.render_dump``; a Python-level fuzzer: the loader is Python
and numpy, which libFuzzer cannot instrument). A valid dump is mutated at random (keys dropped, dtypes and shapes
changed, NaN/inf/huge/negative values, absurd geometry counts, corrupt or hostile JSON, flipped and truncated
bytes, a .npy header declaring a huge shape) and rendered with ``python3 -m stbvh.render_dump``'s ``main``.
Invariant: it renders, or returns 1 with "render_dump: error: ..." - no other exception, and no allocation
over 64 MiB (tracemalloc, which sees numpy's buffers). Runs STBVH_FUZZ_SECONDS (default 20) of mutations from
a fixed seed sequence; every input that once failed is kept in tests/fuzz/regressions/dump/ and replayed."""

import contextlib
import io
import json
import os
import pathlib
import random
import time
import tracemalloc
import warnings
import zipfile

import numpy as np
import pytest

from stbvh import render_dump

REGRESSIONS = pathlib.Path(__file__).resolve().parents[1] / "fuzz" / "regressions" / "dump"
SECONDS = float(os.environ.get("STBVH_FUZZ_SECONDS", "20"))
MAX_ALLOC = 64 << 20


def _base_arrays(tmp):
    P = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    cam = np.eye(4)
    cam[2, 3] = 5.0
    path = tmp / "base.npz"
    render_dump.save_dump(
        path,
        [{"positions": np.stack([P, P + 0.2]), "indices": [[0, 1, 2], [0, 2, 3]], "materials": [0, 1],
          "normals": np.tile(np.float32([0, 0, 1]), (2, 3, 1))},
         {"type": "curves", "positions": P, "indices": [[0, 1], [1, 2]], "radii": [0.05] * 4,
          "time_range": (0.2, 0.8)}],
        {"type": "perspective", "transforms": cam, "width": 8, "height": 6},
        {"base_color": [[0.8, 0.8, 0.8], [0.2, 0.5, 0.2]]},
        [{"type": "world", "color": [0.3, 0.3, 0.3]}, {"type": "point", "position": [0, 0, 3], "energy": 20.0}],
        {"samples": 1, "seed": 1}, {"method": "stbvh", "width": 8})
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


JUNK = [float("nan"), float("inf"), -float("inf"), -1, 0, 1e308, -1e308, 1e-45, 2**63, -2**63, 10**30, "x", None,
        [], [1, 2], {"a": 1}, True, 65537, 1.5]


def _mutate_json(text, rng):
    choice = rng.randrange(5)
    if choice == 0:
        return text[: rng.randrange(len(text) + 1)]  # truncated: invalid JSON
    if choice == 1:
        return json.dumps(rng.choice(JUNK + [[{"type": "sun"}], "str", 3]))
    try:
        obj = json.loads(text)
    except ValueError:
        return text
    targets = obj if isinstance(obj, list) else [obj]
    for d in targets:
        if isinstance(d, dict) and d:
            k = rng.choice(sorted(d))
            if choice == 2:
                del d[k]
            else:
                d[k] = rng.choice(JUNK)
    if choice == 4 and isinstance(obj, dict):
        obj["unknown_" + str(rng.randrange(9))] = 1
    return json.dumps(obj)


def _mutate_array(a, rng):
    choice = rng.randrange(8)
    if choice == 0:
        return a.astype(rng.choice([np.float64, np.int8, np.uint16, np.bool_, np.complex64, np.float16]))
    if choice == 1:
        return a.astype(str)
    if choice == 2:
        return a.reshape(a.shape + (1,))
    if choice == 3:
        return a.reshape(-1)[: max(0, a.size - rng.randrange(1, 4))]
    if choice == 4:
        return a.T.copy() if a.ndim > 1 else a.reshape(-1)[:0]
    if choice == 5 and a.dtype.kind in "fiu" and a.size:
        b = a.astype(np.float64)
        b.flat[rng.randrange(b.size)] = rng.choice([np.nan, np.inf, -1e30, -1, 1e30] if a.dtype.kind == "f"
                                                   else [-1, 2**31 - 1, 10**6, -2**31])
        return b.astype(a.dtype)
    if choice == 6:
        return np.zeros((0,) + a.shape[1:], a.dtype)
    return np.repeat(a, 2, axis=0) if a.ndim else a


def _hostile_npy(shape):
    """A .npy whose header declares `shape` (float32) with only 16 bytes of data."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f4", "fortran_order": False, "shape": shape})
    return buf.getvalue() + b"\0" * 16


def make_case(seed, base, path):
    rng = random.Random(seed)
    arrays = dict(base)
    for _ in range(rng.randint(1, 3)):
        key = rng.choice(sorted(arrays))
        kind = rng.randrange(5)
        if kind == 0:
            del arrays[key]
        elif kind == 1 and key.endswith("_json"):
            arrays[key] = np.array(_mutate_json(str(arrays[key]), rng))
        elif kind == 2:
            arrays["geometry_count"] = np.array(rng.choice([-5, 0, 1, 3, 2**40, 10**12]), np.int64)
        elif arrays[key].dtype.kind != "U":
            arrays[key] = _mutate_array(arrays[key], rng)
        else:
            arrays[key] = np.array(rng.choice(["", "curves", "triangles", "stbvh-dump/0", "\0" * 3]))
        if not arrays:
            break
    np.savez_compressed(path, **arrays)
    raw = rng.randrange(6)
    if raw == 0:  # flip bytes
        data = bytearray(path.read_bytes())
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        path.write_bytes(bytes(data))
    elif raw == 1:  # truncate
        data = path.read_bytes()
        path.write_bytes(data[: rng.randrange(len(data))])
    elif raw == 2:  # a member whose header declares a huge array
        with zipfile.ZipFile(path, "a") as z:
            name = rng.choice(["geom0_positions.npy", "camera_transforms.npy", "materials_base_color.npy"])
            shape = rng.choice([(10**10, 3), (2**31, 4, 4), (10**6, 10**6, 3)])
            with warnings.catch_warnings():  # a duplicate name: zipfile reads the last one
                warnings.simplefilter("ignore")
                z.writestr(name, _hostile_npy(shape))


def run_case(path, out):
    """main() on the dump: (return code, stderr text, peak traced bytes). Other exceptions propagate."""
    err = io.StringIO()
    tracemalloc.start()
    try:
        with contextlib.redirect_stderr(err):
            rc = render_dump.main([str(path), str(out), "--quiet", "--samples", "1", "--threads", "1"])
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return rc, err.getvalue(), peak


def check(path, out, label):
    try:
        rc, err, peak = run_case(path, out)
    except BaseException as e:  # noqa: BLE001 - any escape is a finding
        raise AssertionError(f"{label}: {type(e).__name__}: {e}") from e
    assert rc in (0, 1), label
    if rc == 1:
        assert err.startswith("render_dump: error: ") and len(err) > 25, f"{label}: unclear error {err!r}"
    else:
        assert out.exists(), label
    assert peak < MAX_ALLOC, f"{label}: allocated {peak} bytes"
    return rc


@pytest.mark.parametrize("path", sorted(REGRESSIONS.glob("*.npz")), ids=lambda p: p.name)
def test_regressions(path, tmp_path):
    check(path, tmp_path / "out.exr", path.name)


def test_fuzz_dump_loader(tmp_path):
    base = _base_arrays(tmp_path)
    ok = check(tmp_path / "base.npz", tmp_path / "base.exr", "unmutated")
    assert ok == 0, "the unmutated dump must render"
    counts = {0: 0, 1: 0}
    end = time.monotonic() + SECONDS
    seed = 0
    while time.monotonic() < end:
        path, out = tmp_path / f"case{seed}.npz", tmp_path / f"case{seed}.exr"
        make_case(seed, base, path)
        try:
            counts[check(path, out, f"seed {seed}")] += 1
        except AssertionError:
            REGRESSIONS.mkdir(parents=True, exist_ok=True)
            (REGRESSIONS / f"seed{seed}.npz").write_bytes(path.read_bytes())
            raise
        path.unlink()
        out.unlink(missing_ok=True)
        seed += 1
    print(f"\ndump fuzzer: {seed} cases in {SECONDS:.0f} s: {counts[0]} rendered, {counts[1]} refused")
    assert seed > 0 and (counts[1] > 0 or seed < 5)
