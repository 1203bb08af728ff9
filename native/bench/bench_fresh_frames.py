"""Whole frames in fresh processes, as a render farm runs them: STBVH against Cycles on the large parade scene
(blend_scenes/make_parade.py, issue 21), wall time and peak RSS of each process (printed, never asserted).

    python3 native/bench/bench_fresh_frames.py [--reps 3] [--spp 16] [--bounces 8] [--res 640 360]
        [--variants distinct,instanced] [--frame 30] [--python PATH]

Each variant's .blend is built once (make_parade.py; ``instanced`` is its linked-duplicate variant). Then each
repetition runs one ``blender -b`` process per engine, alternating, at the same samples and bounces, Cycles
without adaptive sampling or denoising and STBVH without denoising; `/usr/bin/time` gives wall seconds and
peak RSS of the whole process (start-up, file load, sync, build, render). ``--python`` runs the frames in
that interpreter with the bpy module instead (e.g. build/venv-bpy45/bin/python for Blender 4.5 LTS); the blend
files are still built by Debian's Blender 3.4. Printed: per process, then medians with min-max, the
STBVH/Cycles ratios, and the load average before and after.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

#: Renders one frame of a .blend (argv after "--": file engine spp bounces frame), inside Blender or bpy.
FRAME_SCRIPT = r'''
import os, sys
argv = sys.argv[sys.argv.index("--") + 1:]
path, engine, spp, bounces, frame = argv[0], argv[1], int(argv[2]), int(argv[3]), int(argv[4])
import bpy
sys.path[:0] = [os.path.join(%(root)r, "addon"), os.path.join(%(root)r, "build", "python")]
import stbvh_render
if not hasattr(bpy.types.Scene, "stbvh"):
    stbvh_render.register()
bpy.ops.wm.open_mainfile(filepath=path)
sc = bpy.context.scene
sc.render.engine = engine
sc.render.use_motion_blur = True  # Blender 4.2+ opens a 3.x file with Motion Blur off
c = sc.cycles
c.device, c.samples, c.use_adaptive_sampling, c.use_denoising, c.max_bounces = "CPU", spp, False, False, bounces
sc.stbvh.samples, sc.stbvh.max_bounces, sc.stbvh.use_denoising = spp, bounces, False
for k in ("use_adaptive_sampling",):
    if hasattr(sc.stbvh, k):
        setattr(sc.stbvh, k, False)
sc.frame_set(frame)
sc.render.filepath = os.path.join(os.path.dirname(path), "frame_%%s" %% engine)
bpy.ops.render.render(write_still=True)
print("FRAME_DONE", engine, flush=True)
os._exit(0)
'''


def load():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def build_blend(out, variant, args):
    cmd = ["blender", "-b", "--factory-startup", "-noaudio", "--python",
           os.path.join(ROOT, "blend_scenes", "make_parade.py"), "--", out, "--res-x", str(args.res[0]),
           "--res-y", str(args.res[1]), "--samples", str(args.spp), "--frame", str(args.frame),
           "--instanced", "1" if variant == "instanced" else "0"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("PARADE")]
    if res.returncode != 0 or not line or not os.path.exists(out):
        sys.exit("building %s failed:\n%s\n%s" % (variant, res.stdout[-2000:], res.stderr[-2000:]))
    return line[0]


def run_frame(script, blend, engine, args):
    """(wall seconds, peak RSS in MB) of one fresh process rendering the frame."""
    tail = ["--", blend, engine, str(args.spp), str(args.bounces), str(args.frame)]
    if args.python:
        cmd = [args.python, script] + tail
    else:
        cmd = ["blender", "-b", "--factory-startup", "-noaudio", "--python", script] + tail
    res = subprocess.run(["/usr/bin/time", "-f", "TIME %e %M"] + cmd, capture_output=True, text=True)
    stats = [ln for ln in res.stderr.splitlines() if ln.startswith("TIME ")]
    if "FRAME_DONE" not in res.stdout or not stats:
        sys.exit("%s frame failed:\n%s\n%s" % (engine, res.stdout[-3000:], res.stderr[-3000:]))
    _, wall, rss_kb = stats[-1].split()
    return float(wall), int(rss_kb) / 1024.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--bounces", type=int, default=8)
    ap.add_argument("--res", type=int, nargs=2, default=(640, 360))
    ap.add_argument("--frame", type=int, default=30)
    ap.add_argument("--variants", default="distinct,instanced")
    ap.add_argument("--python", default=None, help="a bpy interpreter to render with instead of blender")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="stbvh_fresh_")
    script = os.path.join(work, "render_frame.py")
    with open(script, "w") as f:
        f.write(FRAME_SCRIPT % {"root": ROOT})
    print("load average at start: %s" % load(), flush=True)
    for variant in args.variants.split(","):
        blend = os.path.join(work, "parade_%s.blend" % variant)
        print("%s: %s" % (variant, build_blend(blend, variant, args)), flush=True)
        runs = {"CYCLES": [], "STBVH": []}
        for rep in range(args.reps):
            for engine in runs:
                wall, rss = run_frame(script, blend, engine, args)
                runs[engine].append((wall, rss))
                print("  rep %d %-6s %.2f s, peak RSS %.0f MB (load %s)" % (rep, engine, wall, rss, load()), flush=True)
        print("\n%s, %dx%d, %d spp, %d bounces, frame %d, %d fresh processes per engine (median, min-max):" % (
            variant, args.res[0], args.res[1], args.spp, args.bounces, args.frame, args.reps))
        med = {}
        for engine, v in runs.items():
            walls, rsss = [w for w, _ in v], [r for _, r in v]
            med[engine] = statistics.median(walls), statistics.median(rsss)
            print("  %-6s %.2f s (%.2f-%.2f), peak RSS %.0f MB (%.0f-%.0f)" % (
                engine, med[engine][0], min(walls), max(walls), med[engine][1], min(rsss), max(rsss)))
        print("  STBVH speed / Cycles': %.2fx; STBVH peak RSS / Cycles': %.2fx\n" % (
            med["CYCLES"][0] / med["STBVH"][0], med["STBVH"][1] / med["CYCLES"][1]), flush=True)
    print("load average at end: %s" % load())


if __name__ == "__main__":
    main()
