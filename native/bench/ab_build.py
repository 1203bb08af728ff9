"""A/B of two bench_build binaries (two builds of the builder): runs them alternately, one run each per pair, on
each scene and thread count, so background load falls on both alike. Each run builds Embree 3.13 and STBVH w8 in
the same process; the table gives, per binary, the median build seconds, the median of the per-run ratios to that
run's Embree build with their range, the ratio of the binaries' seconds (B / A, median of the pairs, range), peak
build MB against Embree's, and the tree's nodes and MBSAH (equal figures: the same tree).

    /usr/bin/python3 native/bench/ab_build.py A/bench_build B/bench_build [--pairs 5] [--threads 1 --threads 2]
        [--scene mixed230k ...]
"""

import argparse
import statistics
import subprocess


def run(binary, scene, threads):
    """One bench_build run (--runs 1): the Embree row and the default row as dicts."""
    out = subprocess.run(["nice", "-n", "10", binary, "--runs", "1", "--threads", str(threads), "--scene", scene],
                         check=True, capture_output=True, text=True).stdout
    rows = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 13 and cells[0] == scene and cells[2] in ("embree3", "default"):
            rows[cells[2]] = cells
    e, d = rows["embree3"], rows["default"]
    return {"embree_s": float(e[3]), "s": float(d[3]), "ratio": float(d[4]), "peak_mb": float(d[6]),
            "peak_ratio": float(d[7]), "mb": float(d[9]), "nodes": d[10], "mbsah": d[12]}


def load():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--threads", type=int, action="append")
    ap.add_argument("--scene", action="append")
    args = ap.parse_args()
    threads = args.threads or [1, 2]
    scenes = args.scene or ["static_tori", "static_soup", "mixed230k", "mixed300k", "crowd", "sphere3turn_outside"]
    print(f"ab_build: A={args.a} B={args.b}, {args.pairs} pairs, load at start {load()}")
    print("| scene | threads | A s | A / Embree (range) | B s | B / Embree (range) | B / A (range) | peak MB A, B | peak / Embree's A, B "
          "| nodes A, B | MBSAH A, B | load |")
    print("|---|---:|---:|---|---:|---|---|---|---|---|---|---|")
    for scene in scenes:
        for t in threads:
            ra, rb = [], []
            for _ in range(args.pairs):
                ra.append(run(args.a, scene, t))
                rb.append(run(args.b, scene, t))
            med = lambda rs, k: statistics.median(r[k] for r in rs)
            rng = lambda xs: f"{min(xs):.2f}-{max(xs):.2f}"
            ba = [b["s"] / a["s"] for a, b in zip(ra, rb)]
            print(f"| {scene} | {t} | {med(ra, 's'):.3f} | {med(ra, 'ratio'):.2f} ({rng([r['ratio'] for r in ra])}) "
                  f"| {med(rb, 's'):.3f} | {med(rb, 'ratio'):.2f} ({rng([r['ratio'] for r in rb])}) "
                  f"| {statistics.median(ba):.3f} ({rng(ba)}) | {ra[-1]['peak_mb']:.1f}, {rb[-1]['peak_mb']:.1f} "
                  f"| {ra[-1]['peak_ratio']:.3f}, {rb[-1]['peak_ratio']:.3f} | {ra[-1]['nodes']}, {rb[-1]['nodes']} "
                  f"| {ra[-1]['mbsah']}, {rb[-1]['mbsah']} | {load()} |", flush=True)
    print(f"load at end {load()}")


if __name__ == "__main__":
    main()
