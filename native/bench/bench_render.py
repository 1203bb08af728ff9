"""Renderer benchmark: Mrays/s and samples/s at 1 and 2 threads, and time to reach an RMSE target
against a high-sample reference.

    PYTHONPATH=build/python /usr/bin/python3 native/bench/bench_render.py [--dump demo.npz ...]
        [--samples 32] [--ref-samples 1024] [--target 0.02] [--write-results native/bench/RESULTS.md]

It always times a built-in demo-like scene (ground, back wall, a box body moving 2 steps, four wheels
rolling with 13 steps, world + sun + area light, 320x180; the composition of blend_scenes' demo) and
measures its convergence; each `--dump` (a scene dump written by the add-on through
blend_scenes/dump_scene.py, e.g. the real demo) is timed too.
Figures are printed; --write-results replaces the "## Renderer" section of RESULTS.md.
"""

import argparse
import math
import os
import platform
import subprocess
import sys
import time

import numpy as np

import stbvh
from stbvh import render_dump, rendering


def _box(c, s):
    v = np.array([[c[0] + x * s[0] / 2, c[1] + y * s[1] / 2, c[2] + z * s[2] / 2]
                  for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float32)
    q = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    t = np.array([tr for f in q for tr in ((f[0], f[1], f[2]), (f[0], f[2], f[3]))])
    return v, t


def _wheel(radius=0.4, width=0.12, n=16):
    """Cylinder about the local Y axis with alternating tread colours (materials 2/3)."""
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    ring = np.stack([np.cos(a) * radius, np.zeros(n), np.sin(a) * radius], 1)
    v = np.concatenate([ring + [0, -width / 2, 0], ring + [0, width / 2, 0], [[0, -width / 2, 0], [0, width / 2, 0]]])
    tris, mats = [], []
    for i in range(n):
        j = (i + 1) % n
        m = 2 + (i % 2)
        tris += [(i, j, n + j), (i, n + j, n + i), (2 * n, j, i), (2 * n + 1, n + i, n + j)]
        mats += [m, m, m, m]
    return v.astype(np.float32), np.array(tris), np.array(mats)


def demo_like(width=320, height=180, samples=32):
    geoms = []
    v, t = _box((0, 0, -0.05), (14, 14, 0.1))
    geoms.append({"type": "triangles", "positions": v, "indices": t, "materials": np.zeros(len(t), np.int32)})
    v, t = _box((0, 3, 2), (14, 0.2, 4))
    geoms.append({"type": "triangles", "positions": v, "indices": t, "materials": np.zeros(len(t), np.int32)})
    v, t = _box((0, 0, 0.9), (2.4, 1.0, 0.8))
    travel = np.array([1.2, 0, 0], np.float32)  # moves 1.2 during the shutter
    geoms.append({"type": "triangles", "positions": np.stack([v - travel / 2, v + travel / 2]), "indices": t,
                  "materials": np.ones(len(t), np.int32)})
    wv, wt, wm = _wheel()
    steps = 13
    for cx in (-0.8, 0.8):
        for cy in (-0.56, 0.56):
            pos = []
            for k in range(steps):
                s = k / (steps - 1)
                ang = -(1.2 / 0.4) * s  # rolling without slipping
                c, si = math.cos(ang), math.sin(ang)
                R = np.array([[c, 0, si], [0, 1, 0], [-si, 0, c]], np.float32)
                pos.append(wv @ R.T + np.array([cx - 0.6 + 1.2 * s, cy, 0.4], np.float32))
            geoms.append({"type": "triangles", "positions": np.array(pos), "indices": wt, "materials": wm})
    cam = np.eye(4)
    cam[:3, :3] = [[0.988, 0.021, -0.151], [-0.152, 0.139, -0.978], [0.0, 0.990, 0.141]]
    cam[:3, 3] = (-0.6, -5.2, 1.5)
    camera = {"type": "perspective", "transforms": cam, "lens_mm": 40.0, "width": width, "height": height}
    materials = {"base_color": [[0.7, 0.7, 0.7], [0.85, 0.15, 0.1], [0.1, 0.1, 0.1], [0.9, 0.8, 0.1]],
                 "emission": np.zeros((4, 3))}
    area = np.eye(4)
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    area[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    area[:3, 3] = (0, -3, 5)
    lights = [{"type": "world", "color": [0.21, 0.27, 0.36], "strength": 1.0},
              {"type": "sun", "energy": 3.0, "direction": (-0.32, 0.56, -0.77), "angle": 0.00918},
              {"type": "area", "energy": 300.0, "size": 3.0, "matrix": area}]
    settings = {"samples": samples, "max_bounces": 2}
    return {"geometries": geoms, "camera": camera, "materials": materials, "lights": lights, "settings": settings,
            "build": {"method": "stbvh", "width": 8}}


def render(accel, d, samples, threads, seed=0):
    s = dict(d["settings"])
    s.update(samples=samples, threads=threads, seed=seed, aovs=False)
    return rendering.render_full(accel, d["camera"], d["materials"], d["lights"], s,
                                 normals=render_dump.dump_normals(d))


def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--dump", action="append", default=[],
                    help="also time a scene dump (.npz, e.g. the add-on's demo); repeatable")
    ap.add_argument("--samples", type=int, default=32, help="samples per pixel of the speed runs")
    ap.add_argument("--ref-samples", type=int, default=1024, help="samples of the reference image")
    ap.add_argument("--target", type=float, default=0.02, help="RMSE target relative to the reference mean")
    ap.add_argument("--write-results", help="RESULTS.md to update (its '## Renderer' section)")
    a = ap.parse_args(argv)
    lines = []

    def out(s=""):
        print(s, flush=True)
        lines.append(s)

    scenes = [("built-in demo-like scene", demo_like(), True)]
    scenes += [(f"dump {os.path.basename(p)}", render_dump.load_dump(p), False) for p in a.dump]
    for name, d, converge in scenes:
        accel = render_dump.build_scene(d)
        w, h = d["camera"]["width"], d["camera"]["height"]
        prims = accel.stats.get("primitives", "?")
        out(f"Scene: {name}, {w}x{h}, {prims} primitives, max_bounces {d['settings'].get('max_bounces', 4)}, "
            f"{len(d['lights'])} lights")
        out()
        out("| threads | spp | seconds | Mrays/s | Msamples/s | rays/sample | cores busy (CPU s / wall s) |")
        out("|---|---|---|---|---|---|---|")
        render(accel, d, 1, 0)  # warm up
        for threads in (1, 2):
            c0 = os.times()
            r = render(accel, d, a.samples, threads)["stats"]
            c1 = os.times()
            cpu = (c1.user - c0.user) + (c1.system - c0.system)
            ms = w * h * r["samples"] / r["seconds"] / 1e6
            out(f"| {threads} | {r['samples']} | {r['seconds']:.2f} | {r['mrays_per_second']:.2f} | {ms:.3f} | "
                f"{r['rays'] / (w * h * r['samples']):.2f} | {cpu / r['seconds']:.2f} |")
        out()
        if not converge:
            continue
        out("\"Cores busy\" is this process's CPU seconds / wall seconds: 2.00 would be two cores fully used; "
            "below that, other jobs shared the machine and the 2-thread row cannot show the speed-up.")
        out()
        t0 = time.perf_counter()
        ref = render(accel, d, a.ref_samples, 0, seed=12345)
        ref_img = ref["combined"][..., :3].astype(np.float64)
        ref_mean = ref_img.mean()
        out(f"Reference: {a.ref_samples} spp (seed 12345, 2 threads) in {time.perf_counter() - t0:.1f} s; "
            f"RMSE relative to the reference mean {ref_mean:.4f} (the reference's own noise included):")
        out()
        out("| spp | seconds (2 threads) | relative RMSE |")
        out("|---|---|---|")
        reached = None
        spp = 1
        while spp <= a.ref_samples // 4:
            r = render(accel, d, spp, 0)
            rmse = math.sqrt(((r["combined"][..., :3] - ref_img) ** 2).mean()) / ref_mean
            out(f"| {spp} | {r['stats']['seconds']:.2f} | {rmse:.4f} |")
            if reached is None and rmse <= a.target:
                reached = (spp, r["stats"]["seconds"])
            spp *= 2
        out()
        if reached:
            out(f"Time to relative RMSE <= {a.target}: {reached[1]:.2f} s ({reached[0]} spp, 2 threads).")
        else:
            out(f"Relative RMSE {a.target} not reached up to {a.ref_samples // 4} spp.")
        out()

    if a.write_results:
        args = list(sys.argv[1:] if argv is None else argv)
        if "--write-results" in args:
            k = args.index("--write-results")
            del args[k:k + 2]
        cmd = " ".join(["PYTHONPATH=build/python /usr/bin/python3 native/bench/bench_render.py"] + args)
        try:
            commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                    cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip()
        except OSError:
            commit = "?"
        section = ["## Renderer", "",
                   f"Command: `{cmd}` (base commit {commit}, working tree as of {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}).",
                   f"Machine: {cpu_name()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
                   f"Python {platform.python_version()}; load average at the end of the run "
                   f"{os.getloadavg()[0]:.1f} (other jobs share the cores: figures are indicative).", ""] + lines + [""]
        path = a.write_results
        text = open(path).read() if os.path.exists(path) else "# Benchmark results\n"
        parts = text.split("\n## ")
        head, rest = parts[0], ["## " + p for p in parts[1:]]
        rest = [p for p in rest if not p.startswith("## Renderer")]
        new = head.rstrip("\n") + "\n\n" + "".join(p.rstrip("\n") + "\n\n" for p in rest) + "\n".join(section)
        open(path, "w").write(new.rstrip("\n") + "\n")
        print(f"updated {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
