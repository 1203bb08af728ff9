"""Whole parade frames in fresh processes, two checkouts of the add-on side by side (A/B), and Cycles: wall and
CPU seconds (user + system, less sensitive to other load than wall time) and peak RSS of each process.

    python3 native/bench/bench_fresh_ab.py --a /work/main --b . [--reps 3] [--variants distinct,instanced]
        [--blend-dir DIR] [--spp 16] [--bounces 8] [--res 640 360] [--frame 30]

Runs are interleaved (A, B, Cycles per repetition) so that both checkouts see the same load; each checkout
renders with its own ``addon/`` and ``build/python`` (bench_fresh_frames.py's frame script). The .blend files
are built by make_parade.py unless ``--blend-dir`` holds parade_<variant>.blend already. Printed, never
asserted: per process, then medians with min-max and B/A ratios.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_fresh_frames as fresh  # noqa: E402


def run(script, blend, engine, args):
    """(wall s, cpu s, peak RSS MB) of one fresh blender -b process rendering the frame."""
    cmd = ["blender", "-b", "--factory-startup", "-noaudio", "--python", script, "--", blend, engine,
           str(args.spp), str(args.bounces), str(args.frame)]
    res = subprocess.run(["/usr/bin/time", "-f", "TIME %e %U %S %M"] + cmd, capture_output=True, text=True)
    stats = [ln for ln in res.stderr.splitlines() if ln.startswith("TIME ")]
    if "FRAME_DONE" not in res.stdout or not stats:
        sys.exit("%s frame failed:\n%s\n%s" % (engine, res.stdout[-3000:], res.stderr[-3000:]))
    _, wall, user, system, rss = stats[-1].split()
    return float(wall), float(user) + float(system), int(rss) / 1024.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", required=True)
    ap.add_argument("--b", required=True)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--bounces", type=int, default=8)
    ap.add_argument("--res", type=int, nargs=2, default=(640, 360))
    ap.add_argument("--frame", type=int, default=30)
    ap.add_argument("--variants", default="distinct,instanced")
    ap.add_argument("--blend-dir", default=None)
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="stbvh_ab_")
    scripts = {}
    for label, root in (("A", args.a), ("B", args.b)):
        scripts[label] = os.path.join(work, "frame_%s.py" % label)
        with open(scripts[label], "w") as f:
            f.write(fresh.FRAME_SCRIPT % {"root": os.path.abspath(root)})
    print("A = %s, B = %s; load average at start: %s" % (args.a, args.b, fresh.load()), flush=True)
    for variant in args.variants.split(","):
        blend = os.path.join(args.blend_dir or work, "parade_%s.blend" % variant)
        if not os.path.exists(blend):
            print("%s: %s" % (variant, fresh.build_blend(blend, variant, args)), flush=True)
        runs = {"A": [], "B": [], "CYCLES": []}
        for rep in range(args.reps):
            for label in runs:
                engine = "CYCLES" if label == "CYCLES" else "STBVH"
                r = run(scripts["A" if label == "CYCLES" else label], blend, engine, args)
                runs[label].append(r)
                print("  rep %d %-6s wall %.2f s, cpu %.2f s, peak RSS %.0f MB (load %s)" % (
                    (rep, label) + r + (fresh.load(),)), flush=True)
        print("\n%s, %dx%d, %d spp, frame %d, %d processes each (median, min-max):" % (
            variant, args.res[0], args.res[1], args.spp, args.frame, args.reps))
        med = {}
        for label, v in runs.items():
            cols = list(zip(*v))
            med[label] = [statistics.median(c) for c in cols]
            print("  %-6s wall %.2f s (%.2f-%.2f), cpu %.2f s (%.2f-%.2f), peak RSS %.0f MB" % (
                label, med[label][0], min(cols[0]), max(cols[0]), med[label][1], min(cols[1]), max(cols[1]),
                med[label][2]))
        print("  B/A: wall %.2fx, cpu %.2fx; Cycles/A wall %.2fx cpu %.2fx; Cycles/B wall %.2fx cpu %.2fx\n" % (
            med["B"][0] / med["A"][0], med["B"][1] / med["A"][1], med["CYCLES"][0] / med["A"][0],
            med["CYCLES"][1] / med["A"][1], med["CYCLES"][0] / med["B"][0], med["CYCLES"][1] / med["B"][1]),
            flush=True)
    print("load average at end: %s" % fresh.load())


if __name__ == "__main__":
    main()
