"""One frame of a .blend in this Blender process, with the phases timed, for bench tables and for `perf record`.

    blender -b --factory-startup -noaudio --python native/bench/frame_phases.py -- FILE ENGINE SPP BOUNCES FRAME
        ROOT [MODULE_DIR]

ENGINE is STBVH or CYCLES; ROOT is the checkout whose add-on is used, MODULE_DIR the `stbvh` package directory
(default ROOT/build/python). Prints "PHASES" (file load, frame set, the render operator's seconds) and for STBVH the
add-on's engine.LAST stats (render seconds, native render seconds, texture set-up, rays). Cycles' own phases are
in Blender's "Fra:" status lines of the same output (sync ends at "Sample 0/N", the render at "Finished").
The frame is written to $TMPDIR/frame_ENGINE.exr (32-bit float).
"""
import os, sys, time, json
T0 = time.time()
argv = sys.argv[sys.argv.index("--") + 1:]
path, engine, spp, bounces, frame, root = argv[0], argv[1], int(argv[2]), int(argv[3]), int(argv[4]), argv[5]
mod = argv[6] if len(argv) > 6 else os.path.join(root, "build", "python")
import bpy
sys.path[:0] = [os.path.join(root, "addon"), mod]
import stbvh_render
if not hasattr(bpy.types.Scene, "stbvh"):
    stbvh_render.register()
t_load0 = time.time()
bpy.ops.wm.open_mainfile(filepath=path)
t_load1 = time.time()
sc = bpy.context.scene
sc.render.engine = engine
# Blender 4.2+ opens a 3.x file with Motion Blur off (its versioning merges EEVEE's switch into it): on again
sc.render.use_motion_blur = True
c = sc.cycles
c.device, c.samples, c.use_adaptive_sampling, c.use_denoising, c.max_bounces = "CPU", spp, False, False, bounces
sc.stbvh.samples, sc.stbvh.max_bounces, sc.stbvh.use_denoising = spp, bounces, False
if hasattr(sc.stbvh, "use_adaptive_sampling"): sc.stbvh.use_adaptive_sampling = False
sc.frame_set(frame)
t_fs = time.time()
sc.render.image_settings.file_format = "OPEN_EXR"  # float, so that two builds' frames can be compared exactly
sc.render.image_settings.color_depth = "32"
sc.render.filepath = os.path.join(os.environ.get("TMPDIR", "/tmp"), "frame_%s" % engine)
bpy.ops.render.render(write_still=True)
t_r = time.time()
print("PHASES script_start %.3f load %.3f frame_set %.3f render_op %.3f" % (T0, t_load1 - t_load0, t_fs - t_load1, t_r - t_fs))
if engine == "STBVH":
    from stbvh_render import engine as E
    L = E.LAST
    def j(x):
        try: return json.dumps(x, default=str)[:3000]
        except Exception as e: return str(e)
    print("LASTKEYS", list(L.keys()))
    print("STATS", j(L.get("stats")))
    print("TIMES", j(L.get("times")))
print("FRAME_DONE", flush=True)
os._exit(0)
