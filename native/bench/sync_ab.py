"""The sync phase of the parade frame, two add-ons interleaved in fresh processes, with Cycles' sync beside them
(issue 21): medians with min-max of `sync_profile.py`'s parts, and the load before and after.

    python3 native/bench/sync_ab.py --blends A.blend,B.blend [--a ROOT_A] [--b ROOT_B] [--module DIR] [--reps 3]
        [--frame 30] [--python PATH] [--cycles]

Each repetition runs, per .blend, one fresh process per add-on root (A then B, alternating the order every
repetition) of `sync_profile.py` (the real render operator at 1 sample; the parts from its "SYNC" line), and with
``--cycles`` one Cycles process at 1 sample, whose sync is the time of its "Sample 0/1" status line (Cycles' clock
starts with the render, so it includes what STBVH's ``sync_to_render`` does: Blender's render depsgraph, motion,
images and the BVH). ``--module``: the `stbvh` package's parent directory both add-ons use (default ROOT_B's
build/python). ``--python``: run the frames in that interpreter with the bpy module (Blender 4.5 LTS:
build/venv-bpy45/bin/python) instead of ``blender -b``.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PARTS = ("sync_to_render", "sync_cpu", "before_export", "export", "export_cpu", "sampling", "frame_set",
         "frame_set_cpu", "build", "build_cpu")


def load():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def command(args, script_args):
    if args.python:
        return [args.python] + script_args
    return ["blender", "-b", "--factory-startup", "-noaudio", "--python"] + script_args


def stbvh_sync(args, blend, root):
    script = os.path.join(HERE, "sync_profile.py")
    out = subprocess.run(["nice", "-n", "19"] + command(args, [script, "--", blend, str(args.frame), root,
                                                              args.module]),
                         capture_output=True, text=True)
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("SYNC ")]
    if not line:
        sys.exit("sync_profile failed:\n%s\n%s" % (out.stdout[-3000:], out.stderr[-3000:]))
    d = json.loads(line[-1][5:])
    if d.get("status") != "finished":
        sys.exit("render did not finish: %s" % d)
    return d


def cycles_sync(args, blend):
    script = os.path.join(HERE, "sync_profile.py")
    out = subprocess.run(["nice", "-n", "19"] + command(args, [script, "--", blend, str(args.frame), args.b,
                                                              args.module, "--engine", "CYCLES"]),
                         capture_output=True, text=True)
    for ln in out.stdout.splitlines():
        m = re.search(r"Time:(\d+):(\d+\.\d+) .*\| Sample 0/1", ln)
        if m:
            return 60 * int(m.group(1)) + float(m.group(2))
    sys.exit("no Cycles 'Sample 0/1' line:\n%s" % out.stdout[-3000:])


def summary(values):
    return "%.3f (%.3f-%.3f)" % (statistics.median(values), min(values), max(values))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--blends", required=True)
    ap.add_argument("--a", default=None, help="root of add-on A (omit to time B alone)")
    ap.add_argument("--b", default=ROOT)
    ap.add_argument("--module", default=None)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--frame", type=int, default=30)
    ap.add_argument("--python", default=None)
    ap.add_argument("--cycles", action="store_true")
    args = ap.parse_args()
    args.module = args.module or os.path.join(args.b, "build", "python")
    roots = {"B": os.path.abspath(args.b)}
    if args.a:
        roots["A"] = os.path.abspath(args.a)
    print("load before", load(), flush=True)
    results = {}
    for blend in args.blends.split(","):
        for rep in range(args.reps):
            order = sorted(roots) if rep % 2 == 0 else sorted(roots, reverse=True)
            for name in order:
                d = stbvh_sync(args, blend, roots[name])
                results.setdefault((blend, name), []).append(d)
                print("%s %s rep %d: %s | load %s" % (os.path.basename(blend), name, rep,
                      " ".join("%s %.3f" % (k, d.get(k) or 0.0) for k in PARTS), load()), flush=True)
            if args.cycles:
                c = cycles_sync(args, blend)
                results.setdefault((blend, "cycles"), []).append({"sync_to_render": c})
                print("%s cycles rep %d: sync %.3f | load %s" % (os.path.basename(blend), rep, c, load()), flush=True)
    print("load after", load())
    print("\nmedians (min-max), seconds")
    for (blend, name), ds in sorted(results.items()):
        parts = [k for k in PARTS if all(d.get(k) is not None for d in ds)]
        print("%s %s: %s" % (os.path.basename(blend), name,
                             " | ".join("%s %s" % (k, summary([d[k] for d in ds])) for k in parts)))


if __name__ == "__main__":
    main()
