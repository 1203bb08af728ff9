"""The sync phase of one frame (everything between the render operator starting and the native render starting),
timed by parts and optionally profiled, inside ``blender -b`` or bpy (issue 21).

    blender -b --factory-startup -noaudio --python native/bench/sync_profile.py -- FILE FRAME ROOT [MODULE_DIR]
        [--profile N [--callers NAME]] [--spp S] [--dump PATH] [--engine STBVH|CYCLES]

Opens FILE, sets FRAME, and renders it with STBVH at S samples (default 1: the render is not what is measured)
through the real render operator, with the add-on of ROOT (MODULE_DIR: the `stbvh` package's parent, default
ROOT/build/python). The engine's own calls are wrapped with timers (wall seconds, and ``_cpu``: the process's CPU
seconds, all its threads, which a loaded machine disturbs less; ``sync_cpu``: the operator's start to the native
render's): ``engine.export_frame`` (motion sampling and
export; its ``sampling_seconds`` part), ``native.build_accel`` (native adds and builds),
``native.renderer_inputs``; "before_export" is the render operator's start to the export's (Blender's render
depsgraph evaluation). Prints one "SYNC" line of JSON. ``--profile N`` runs cProfile over export and build and
prints the top N functions by cumulative and by own time (``--callers NAME``: and who calls the functions
matching NAME, with their times). ``--dump PATH`` saves the export's arrays (every numpy
array and plain value reachable from the ExportedScene, before the build releases any) as an .npz, for comparing
two add-ons' exports. Motion blur is switched on (the parade's file, saved by 3.4, loads in 4.2+ with it off).
``--engine CYCLES`` renders with Cycles instead (S samples, no adaptive sampling or denoising) and prints only the
operator's time: Cycles' own phases are its "Fra:" status lines.
"""
import cProfile
import io
import json
import os
import pstats
import sys
import time

argv = sys.argv[sys.argv.index("--") + 1:]
path, frame, root = argv[0], int(argv[1]), argv[2]
rest = argv[3:]
mod = rest.pop(0) if rest and not rest[0].startswith("--") else os.path.join(root, "build", "python")
opts = {"--profile": 0, "--spp": 1, "--dump": "", "--engine": "STBVH", "--callers": ""}
while rest:
    k = rest.pop(0)
    opts[k] = type(opts[k])(rest.pop(0))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

sys.path[:0] = [os.path.join(root, "addon"), mod]
import stbvh_render  # noqa: E402
if not hasattr(bpy.types.Scene, "stbvh"):
    stbvh_render.register()
from stbvh_render import engine as E  # noqa: E402
from stbvh_render import native as N  # noqa: E402

bpy.ops.wm.open_mainfile(filepath=path)
sc = bpy.context.scene
sc.render.engine = opts["--engine"]
sc.render.use_motion_blur = True  # Blender 4.2+ loads 3.4's files with it off (EEVEE's motion blur became this)
sc.stbvh.samples, sc.stbvh.use_denoising = opts["--spp"], False
if hasattr(sc.stbvh, "use_adaptive_sampling"):
    sc.stbvh.use_adaptive_sampling = False
c = sc.cycles
c.device, c.samples, c.use_adaptive_sampling, c.use_denoising = "CPU", opts["--spp"], False, False
sc.frame_set(frame)
if opts["--engine"] == "CYCLES":  # Cycles' phases are its "Fra:" status lines (sync: to "Sample 0/N")
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=False)
    print("SYNC " + json.dumps({"render_op": time.perf_counter() - t0, "status": "finished"}), flush=True)
    os._exit(0)

T = {}
prof = cProfile.Profile() if opts["--profile"] else None


def flatten(obj, prefix, out):
    """Every array and plain value under obj, keyed by its path (for --dump)."""
    if isinstance(obj, np.ndarray):
        out[prefix] = obj
    elif isinstance(obj, dict):
        for k in sorted(obj, key=str):
            flatten(obj[k], "%s/%s" % (prefix, k), out)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            flatten(v, "%s/%d" % (prefix, i), out)
    elif isinstance(obj, (int, float, str, bool)) or obj is None:
        out[prefix] = np.asarray(str(obj) if obj is None else obj)
    elif hasattr(obj, "keys") and hasattr(obj, "__getitem__"):  # dict-like geometries
        for k in sorted(obj.keys(), key=str):
            flatten(obj[k], "%s/%s" % (prefix, k), out)


def frame_set_timed(frame_set):
    """The engine's frame_set (a Blender function cProfile does not see) as a Python function, timed."""
    def frame_set_call(frame, subframe=0.0):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return frame_set(frame, subframe)
        finally:
            T["frame_set"] = T.get("frame_set", 0.0) + time.perf_counter() - t0
            T["frame_set_cpu"] = T.get("frame_set_cpu", 0.0) + time.process_time() - c0
            T["frame_sets"] = T.get("frame_sets", 0) + 1
    return frame_set_call


def timed(name, fn, profiled=False):
    def wrapper(*a, **kw):
        if name == "renderer_inputs" and "sync_cpu" not in T:  # the native render starts right after it
            T["sync_cpu"] = time.process_time() - T["op_cpu"]
        if name == "export":
            a = (a[0], frame_set_timed(a[1])) + tuple(a[2:])
        if "before_export" not in T and name == "export":
            T["before_export"] = time.perf_counter() - T["op_start"]
        if profiled and prof is not None:
            prof.enable()
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            out = fn(*a, **kw)
        finally:
            T[name] = T.get(name, 0.0) + time.perf_counter() - t0
            T[name + "_cpu"] = T.get(name + "_cpu", 0.0) + time.process_time() - c0
            if profiled and prof is not None:
                prof.disable()
        if name == "export" and out is not None:
            T["sampling"] = out.settings.get("sampling_seconds")
        if name == "export" and opts["--dump"] and out is not None:
            flat = {}
            for key in ("geometries", "prototypes", "prototype_keys", "materials", "lights", "world", "camera",
                        "settings", "steps", "textures", "environment", "sample_times", "frames"):
                flatten(getattr(out, key, None), key, flat)
            flat = {k: v for k, v in flat.items() if not k.startswith("settings/sampling_seconds")}
            # texture files of packed images have random temporary names: keep their base names
            np.savez(opts["--dump"], **{k: (np.asarray(os.path.basename(str(v))) if "path" in k and v.dtype.kind == "U"
                                            else v) for k, v in flat.items()})
        return out
    return wrapper


E.export_frame = timed("export", E.export_frame, True)
N.build_accel = timed("build", N.build_accel, True)
N.renderer_inputs = timed("renderer_inputs", N.renderer_inputs)
T["op_start"], T["op_cpu"] = time.perf_counter(), time.process_time()
bpy.ops.render.render(write_still=False)
T.pop("op_cpu")
T["render_op"] = time.perf_counter() - T.pop("op_start")
st = E.LAST.get("stats", {})
render = st.get("render", {})
T["render_seconds"] = st.get("render_seconds")
T["native_render_seconds"] = render.get("seconds")
T["texture_seconds"] = render.get("texture_seconds")
T["sync_to_render"] = T["render_op"] - (T["render_seconds"] or 0.0)
T["status"] = E.LAST.get("status")
T["error"] = E.LAST.get("error")
T["accel_build_seconds"] = st.get("accel", {}).get("build_seconds")
print("SYNC " + json.dumps(T, default=str), flush=True)
if prof is not None:
    for key in ("cumulative", "tottime"):
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats(key).print_stats(opts["--profile"])
        print("PROFILE by %s\n%s" % (key, s.getvalue()), flush=True)
    if opts["--callers"]:
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("tottime").print_callers(opts["--callers"])
        print("CALLERS of %s\n%s" % (opts["--callers"], s.getvalue()), flush=True)
os._exit(0)
