"""A/B timing of two builds of the module on bench_render's demo-like scene (ground, wall, a moving box, rolling
wheels; 160 x 90, one thread). Runs each build in its own process, alternately, PAIRS times, and prints the
seconds of each render, the pairwise ratios B / A with their median, and whether the images are identical.

    /usr/bin/python3 native/bench/ab_render.py BUILD_A/python BUILD_B/python [--samples 24] [--pairs 7]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))

CHILD = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
sys.path.insert(1, sys.argv[2])
import numpy as np
from stbvh import render_dump
import bench_render as br
d = br.demo_like(160, 90)
accel = render_dump.build_scene(d)
br.render(accel, d, 1, 1)  # warm up
t0 = time.perf_counter()
img = br.render(accel, d, int(sys.argv[3]), 1)
print(time.perf_counter() - t0)
np.save(sys.argv[4], img["combined"])
"""


def run(build, samples, out):
    r = subprocess.run([sys.executable, "-c", CHILD, build, HERE, str(samples), out], capture_output=True, text=True,
                       check=True)
    return float(r.stdout.split()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--samples", type=int, default=24)
    ap.add_argument("--pairs", type=int, default=7)
    args = ap.parse_args()
    import numpy as np
    with tempfile.TemporaryDirectory() as tmp:
        fa, fb = os.path.join(tmp, "a.npy"), os.path.join(tmp, "b.npy")
        ta, tb = [], []
        for _ in range(args.pairs):
            ta.append(run(args.a, args.samples, fa))
            tb.append(run(args.b, args.samples, fb))
        ia, ib = np.load(fa), np.load(fb)
    ratios = [b / a for a, b in zip(ta, tb)]
    print("A s:", " ".join(f"{t:.2f}" for t in ta))
    print("B s:", " ".join(f"{t:.2f}" for t in tb))
    print("B/A:", " ".join(f"{r:.3f}" for r in ratios), f"median {statistics.median(ratios):.3f}")
    diff = np.any(ia != ib, axis=-1)
    print(f"images: {int(diff.sum())} of {diff.size} pixels differ, max {float(np.abs(ia - ib).max()):.3g}; "
          f"mean A {float(ia[..., :3].mean()):.6f} B {float(ib[..., :3].mean()):.6f}")


if __name__ == "__main__":
    main()
