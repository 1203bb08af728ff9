"""A/B render-only timing of two builds of the module on a scene dump (blend_scenes/dump_scene.py), e.g. the
parade's frame: each build renders the dump in its own fresh process, alternately, PAIRS times, at the dump's
settings with samples, bounces and adaptive sampling overridden. Prints the render's wall seconds and its process
CPU seconds (both render threads; steadier than the wall when other work shares the cores) per run, the pairwise
ratios B / A with their medians, the load average, and whether the two images are identical.

    /usr/bin/python3 native/bench/ab_render_dump.py DUMP.npz BUILD_A/python BUILD_B/python [--pairs 3]
        [--samples 16] [--bounces 8] [--threads 0] [--instructions]

``--instructions`` counts instead of timing, for a machine whose run-to-run spread hides the difference: each
build renders once under valgrind's callgrind (one thread; use few samples, it runs ~50x slower), which counts the
instructions executed inside ``Renderer::render_pass`` (the render, not the build or Python); printed per side
with B / A. Instructions are not time (a division is one instruction, a cache miss none), so a change of latency
shows only in the timed mode.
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


def run(build, args, out, threads=None, wrapper=()):
    r = subprocess.run([*wrapper, sys.executable, "-c", CHILD, build, args.dump, str(args.samples), str(args.bounces),
                        str(args.threads if threads is None else threads), out], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("render failed:\n" + r.stderr[-3000:])
    wall, cpu, rays = r.stdout.split()[-3:]
    return float(wall), float(cpu), int(rays), r.stderr


def instructions(build, args, out):
    """Instructions executed in the render of `build` (callgrind, one thread) and the ray count."""
    with tempfile.TemporaryDirectory() as tmp:
        wrapper = ("valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out", "--collect-atstart=no",
                   "--toggle-collect=*Renderer::render_pass*")
        _, _, rays, err = run(build, args, out, threads=1, wrapper=wrapper)
    collected = [line.split(":")[-1] for line in err.splitlines() if "Collected :" in line]
    if not collected:
        sys.exit("callgrind printed no instruction count:\n" + err[-3000:])
    return int(collected[-1].replace(",", "").strip()), rays


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dump")
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--bounces", type=int, default=8)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--instructions", action="store_true", help="count instructions under callgrind instead")
    args = ap.parse_args()
    import numpy as np
    print("load average at start:", load(), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        fa, fb = os.path.join(tmp, "a.npy"), os.path.join(tmp, "b.npy")
        if args.instructions:
            (ia, rays_a), (ib, rays_b) = instructions(args.a, args, fa), instructions(args.b, args, fb)
            print(f"instructions in the render: A {ia:,} B {ib:,}, B/A {ib / ia:.4f}; rays A {rays_a} B {rays_b}")
            diff = np.any(np.load(fa) != np.load(fb), axis=-1)
            print(f"images: {int(diff.sum())} of {diff.size} pixels differ")
            return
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
