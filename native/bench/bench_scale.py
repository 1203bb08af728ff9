#!/usr/bin/env python3
"""Scale benchmark (issue 10; not part of ./dev test): build time and bytes of 5 million static triangles,
with the memory estimate next to the measured peak. Prints one line per build.

    PYTHONPATH=build/python python3 native/bench/bench_scale.py [--triangles N] [--threads T]
"""

import argparse
import time

import numpy as np

import stbvh


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--triangles", type=int, default=5_000_000)
    ap.add_argument("--threads", type=int, default=0)
    a = ap.parse_args()
    n = a.triangles
    rng = np.random.default_rng(1)
    centres = rng.uniform(-100, 100, (n, 1, 3)).astype(np.float32)
    pos = (centres + rng.uniform(-0.2, 0.2, (n, 3, 3)).astype(np.float32)).reshape(-1, 3)
    s = stbvh.Scene()
    s.add_triangles(pos, np.arange(3 * n, dtype=np.int64).reshape(-1, 3))
    del pos, centres
    for width in (8, 4):
        t0 = time.perf_counter()
        acc = s.build(width=width, threads=a.threads)
        wall = time.perf_counter() - t0
        st = acc.stats
        print(f"{n:,} static triangles, width {width}: build {st['build_seconds']:.2f} s (wall {wall:.2f} s), "
              f"BVH {st['bytes'] / 2**20:.1f} MiB ({st['bytes'] / n:.1f} B/triangle), geometry "
              f"{st['geometry_bytes'] / 2**20:.1f} MiB, peak build {st['peak_build_bytes'] / 2**20:.1f} MiB, "
              f"estimate {st['estimated_build_bytes'] / 2**20:.1f} MiB", flush=True)
        o = rng.uniform(-100, 100, (100_000, 3)).astype(np.float32)
        d = rng.normal(size=(100_000, 3)).astype(np.float32)
        t0 = time.perf_counter()
        hits = acc.intersect(o, d, np.zeros(len(o), np.float32), threads=a.threads)
        dt = time.perf_counter() - t0
        print(f"  100,000 random rays: {dt:.3f} s, {100_000 / dt / 1e6:.2f} Mrays/s, "
              f"{(hits['geom_id'] >= 0).mean():.1%} hit", flush=True)
        del acc


if __name__ == "__main__":
    main()
