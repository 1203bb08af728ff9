"""Peak memory of one frame in a fresh process, by phase: RSS over time (VmRSS of /proc/<pid>/status, sampled
every 5 ms by a child process, which no long native call holding the GIL can stall) with the render's phases
marked, so the peak can be placed (issue 21 item 6).

    python3 native/bench/bench_memory_phases.py BLEND [--spp 16] [--bounces 8] [--frame 30] [--engine STBVH]
        [--trace FILE] [--module DIR] [--python PATH]

BLEND is a .blend (e.g. a parade of blend_scenes/make_parade.py, as bench_fresh_frames.py builds). Printed: the
exported scene's numpy arrays by kind at the build (MB, each array once), RSS at each phase change (the add-on's
update_stats phases, plus entry and exit of the native build and of render_full), the peak within each phase,
and the process peak (VmHWM). ``--engine CYCLES`` renders with Cycles instead (no phases marked); ``--trace``
writes every sample; ``--module`` picks the folder holding the ``stbvh`` package (default: this checkout's
build/python). ``STBVH_MEM_TRACEMALLOC=1`` also prints Python's live allocations at the build (tracemalloc, by
line, and its peak so far). Diagnostics only, nothing asserted.
"""
import argparse
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

FRAME_SCRIPT = r'''
import os, sys, time
argv = sys.argv[sys.argv.index("--") + 1:]
path, spp, bounces, frame, engine = argv[0], int(argv[1]), int(argv[2]), int(argv[3]), argv[4]
def rss():
    out = {}
    with open("/proc/self/status") as f:
        for ln in f:
            if ln.startswith(("VmRSS", "VmHWM")):
                k, v = ln.split(":")
                out[k] = int(v.split()[0]) / 1024.0
    return out
T0 = time.monotonic()
marks, samples = [], []
def mark(name):
    marks.append((time.monotonic() - T0, name, rss()["VmRSS"]))
# The sampler is a child process reading this one's VmRSS (a thread would wait for the GIL in long native calls).
import subprocess, tempfile
SAMPLES = tempfile.mktemp(prefix="stbvh_rss_")
SAMPLER = ("import sys, time\n"
           "pid, out = sys.argv[1], open(sys.argv[2], 'w')\n"
           "while True:\n"
           "    try:\n"
           "        s = open('/proc/%%s/status' %% pid).read()\n"
           "    except OSError:\n"
           "        break\n"
           "    kb = [l for l in s.splitlines() if l.startswith('VmRSS')][0].split()[1]\n"
           "    out.write('%%f %%s\\n' %% (time.monotonic(), kb)); out.flush()\n"
           "    time.sleep(0.005)\n")
child = subprocess.Popen(["/usr/bin/python3", "-c", SAMPLER, str(os.getpid()), SAMPLES])
mark("start")
import bpy
sys.path[:0] = [os.path.join(%(root)r, "addon"), %(pybuild)r]
import stbvh_render
from stbvh_render import engine as E, native as N
if not hasattr(bpy.types.Scene, "stbvh"):
    stbvh_render.register()
last = [None]
orig_stats = E._stats
def _stats(engine, phase, info=""):
    if phase != last[0]:
        last[0] = phase
        mark(phase)
    return orig_stats(engine, phase, info)
E._stats = _stats
orig_build = N.build_accel
def array_bytes(ex):
    """MB of the exported scene's numpy arrays by kind (each array counted once), and of the tracks kept."""
    import numpy as np
    seen, out = set(), {}
    def add(kind, a):
        if isinstance(a, np.ndarray) and id(a) not in seen:
            seen.add(id(a))
            base = a if a.base is None else a.base
            out[kind] = out.get(kind, 0.0) + a.nbytes / 2**20
    for where, items in (("geometry", ex.geometries), ("prototype", ex.prototypes)):
        for g in items:
            for key in list(dict.keys(g)):
                v = dict.__getitem__(g, key)
                if isinstance(v, dict):
                    for kk, vv in v.items():
                        add("%%s %%s.%%s" %% (where, key, kk), vv)
                else:
                    add("%%s %%s" %% (where, key), v)
    def walk(kind, obj, depth=0):
        if depth > 4:
            return
        if isinstance(obj, np.ndarray):
            add(kind, obj)
        elif isinstance(obj, (list, tuple)):
            for x in obj:
                walk(kind, x, depth + 1)
        elif isinstance(obj, dict):
            for x in obj.values():
                walk(kind, x, depth + 1)
        elif hasattr(obj, "__dict__"):
            for x in vars(obj).values():
                walk(kind, x, depth + 1)
    for g in ex.geometries:
        tr = getattr(g, "_track", None)
        if tr is not None:
            walk("instance tracks (kept for bake)", tr)
    return out
if os.environ.get("STBVH_MEM_TRACEMALLOC"):  # experiment: Python's and numpy's live allocations at the build
    import tracemalloc
    tracemalloc.start(1)
def build_accel(*a, **k):
    if os.environ.get("STBVH_MEM_TRACEMALLOC"):
        snap = tracemalloc.take_snapshot()
        total = sum(st.size for st in snap.statistics("filename"))
        print("TRACEMALLOC total %%.1f MB, peak so far %%.1f MB" %% (total / 2**20, tracemalloc.get_traced_memory()[1] / 2**20))
        for stat in snap.statistics("lineno")[:25]:
            print("TRACEMALLOC %%.1f MB %%s" %% (stat.size / 2**20, stat.traceback))
    for kind, mb in sorted(array_bytes(a[1]).items(), key=lambda kv: -kv[1]):
        print("EXARRAY %%.1f %%s" %% (mb, kind))
    mark("native scene + build")
    r = orig_build(*a, **k)
    mark("built")
    return r
N.build_accel = build_accel
st = N.import_stbvh()
orig_render = st.rendering.render_full
def render_full(*a, **k):
    mark("render_full")
    r = orig_render(*a, **k)
    mark("render_full returned")
    return r
st.rendering.render_full = render_full
bpy.ops.wm.open_mainfile(filepath=path)
mark("file loaded")
sc = bpy.context.scene
sc.render.engine = engine
sc.render.use_motion_blur = True  # Blender 4.2+ opens a 3.x file with Motion Blur off
c = sc.cycles
c.device, c.samples, c.use_adaptive_sampling, c.use_denoising, c.max_bounces = "CPU", spp, False, False, bounces
sc.stbvh.samples, sc.stbvh.max_bounces, sc.stbvh.use_denoising = spp, bounces, False
if hasattr(sc.stbvh, "use_adaptive_sampling"):
    sc.stbvh.use_adaptive_sampling = False
sc.frame_set(frame)
mark("frame set")
sc.render.filepath = os.path.join(os.path.dirname(path), "frame_mem")
bpy.ops.render.render(write_still=True)
mark("render done")
child.kill()
child.wait()
with open(SAMPLES) as f:
    samples = [(float(a) - T0, int(b) / 1024.0) for a, b in (ln.split() for ln in f if ln.count(" ") == 1)]
os.remove(SAMPLES)
marks.append((time.monotonic() - T0, "end", rss()["VmRSS"]))
print("MEMMARKS", repr(marks))
print("MEMSAMPLES", repr(samples))
print("MEMHWM", rss()["VmHWM"])
sys.stdout.flush()
os._exit(0)
'''


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("blend")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--bounces", type=int, default=8)
    ap.add_argument("--frame", type=int, default=30)
    ap.add_argument("--module", default=os.path.join(ROOT, "build", "python"),
                    help="the folder holding the stbvh package (default: this checkout's build/python)")
    ap.add_argument("--engine", default="STBVH", help="STBVH or CYCLES (its phases are not marked)")
    ap.add_argument("--trace", default=None, help="write every (seconds, RSS MB) sample to this file")
    ap.add_argument("--python", default=None, help="a bpy interpreter to render with instead of blender")
    args = ap.parse_args()
    script = os.path.join(tempfile.mkdtemp(prefix="stbvh_mem_"), "frame_mem.py")
    with open(script, "w") as f:
        f.write(FRAME_SCRIPT % {"root": ROOT, "pybuild": args.module})
    tail = ["--", os.path.abspath(args.blend), str(args.spp), str(args.bounces), str(args.frame), args.engine]
    cmd = ([args.python, script] if args.python else
           ["blender", "-b", "--factory-startup", "-noaudio", "--python", script]) + tail
    res = subprocess.run(cmd, capture_output=True, text=True)
    out = {ln.split(" ", 1)[0]: ln.split(" ", 1)[1] for ln in res.stdout.splitlines()
           if ln.startswith(("MEMMARKS", "MEMSAMPLES", "MEMHWM"))}
    if "MEMMARKS" not in out:
        sys.exit("frame failed:\n%s\n%s" % (res.stdout[-3000:], res.stderr[-3000:]))
    marks, samples = eval(out["MEMMARKS"]), eval(out["MEMSAMPLES"])  # noqa: S307 - our own repr
    for ln in res.stdout.splitlines():
        if ln.startswith("TRACEMALLOC"):
            print(ln)
        if ln.startswith("EXARRAY"):
            print("exported arrays: %7s MB  %s" % tuple(ln.split(" ", 2)[1:]))
    print("%8s %9s %9s  %s" % ("t (s)", "RSS MB", "peak MB", "phase (peak = highest RSS until the next mark)"))
    for i, (t, name, r) in enumerate(marks):
        t1 = marks[i + 1][0] if i + 1 < len(marks) else 1e30
        peak = max([s for ts, s in samples if t <= ts < t1] + [r])
        print("%8.2f %9.0f %9.0f  %s" % (t, r, peak, name))
    if args.trace:
        with open(args.trace, "w") as f:
            f.writelines("%.3f %.1f\n" % s for s in samples)
    top = max(samples, key=lambda s: s[1])
    print("sampled peak %.0f MB at %.2f s; VmHWM %.0f MB" % (top[1], top[0], float(out["MEMHWM"])))


if __name__ == "__main__":
    main()
