"""A/B render-only timing of two builds of the module on a scene dump (blend_scenes/dump_scene.py), e.g. the
parade's frame: each build renders the dump in its own fresh process, alternately, PAIRS times, at the dump's
settings with samples, bounces and adaptive sampling overridden. Prints the render's wall seconds and its process
CPU seconds (both render threads; steadier than the wall when other work shares the cores) per run, the pairwise
ratios B / A with their medians, the load average, and whether the two images are identical.

    /usr/bin/python3 native/bench/ab_render_dump.py DUMP.npz BUILD_A/python BUILD_B/python [--pairs 3]
        [--samples 16] [--bounces 8] [--threads 0]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

#: The child process: argv module_dir dump samples bounces threads out.npy [seed]; prints wall, CPU, rays.
CHILD = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
import numpy as np
import stbvh
from stbvh import render_dump
d = render_dump.load_dump(sys.argv[2])
accel = render_dump.build_scene(d)
s = dict(d["settings"])
s.update(samples=int(sys.argv[3]), max_bounces=int(sys.argv[4]), threads=int(sys.argv[5]), adaptive_threshold=0.0)
if len(sys.argv) > 7:  # a seed (noise_ab.py); else the dump's
    s["seed"] = int(sys.argv[7])
w0, c0 = time.perf_counter(), time.process_time()
out = stbvh.rendering.render_full(accel, d["camera"], d["materials"], d["lights"], s,
                                  normals=render_dump.dump_normals(d), uvs=render_dump.dump_uvs(d))
print(time.perf_counter() - w0, time.process_time() - c0, out["stats"]["rays"])
np.save(sys.argv[6], out["combined"])
"""


def load():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def run(build, args, out):
    r = subprocess.run([sys.executable, "-c", CHILD, build, args.dump, str(args.samples), str(args.bounces),
                        str(args.threads), out], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("render failed:\n" + r.stderr[-3000:])
    wall, cpu, rays = r.stdout.split()[-3:]
    return float(wall), float(cpu), int(rays)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dump")
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--bounces", type=int, default=8)
    ap.add_argument("--threads", type=int, default=0)
    args = ap.parse_args()
    import numpy as np
    print("load average at start:", load(), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        fa, fb = os.path.join(tmp, "a.npy"), os.path.join(tmp, "b.npy")
        ra, rb = [], []
        for i in range(args.pairs):
            ra.append(run(args.a, args, fa))
            rb.append(run(args.b, args, fb))
            print(f"pair {i}: A {ra[-1][0]:.2f} s wall {ra[-1][1]:.2f} s CPU, B {rb[-1][0]:.2f} s wall "
                  f"{rb[-1][1]:.2f} s CPU (load {load()})", flush=True)
        ia, ib = np.load(fa), np.load(fb)
    for k, name in ((0, "wall"), (1, "CPU")):
        ratios = [b[k] / a[k] for a, b in zip(ra, rb)]
        print(f"B/A {name}:", " ".join(f"{r:.3f}" for r in ratios), f"median {statistics.median(ratios):.3f}",
              f"(A median {statistics.median(a[k] for a in ra):.2f} s, B {statistics.median(b[k] for b in rb):.2f} s)")
    print("rays A", ra[-1][2], "B", rb[-1][2])
    diff = np.any(ia != ib, axis=-1)
    print(f"images: {int(diff.sum())} of {diff.size} pixels differ, max {float(np.abs(ia - ib).max()):.3g}")
    print("load average at end:", load())


if __name__ == "__main__":
    main()
