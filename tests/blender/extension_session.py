"""One fresh bpy 4.2+ process as a user's Blender: install and render the STBVH extension, or the development add-on.

    BLENDER_USER_RESOURCES=... python extension_session.py --zip stbvh_render-0.1.0.zip --out DIR [--samples N ...]
    python extension_session.py --dev ADDON_DIR --out DIR ...   # the repository's add-on, stbvh from PYTHONPATH

With --zip: validates the zip with the checks of ``blender --command extension validate`` (Blender's own
bl_pkg/cli/blender_ext.py, from the running Blender), installs it with ``bpy.ops.extensions.package_install_files``
into the user repository ``user_default`` (under BLENDER_USER_EXTENSIONS, which the caller points at a temporary
directory) and enables it, as Preferences -> Get Extensions -> Install from Disk does. Then (both modes) builds the
demo scene (blend_scenes/scene_lib.build_demo) or a glTF model (--model), renders it with STBVH to OUT/render.exr,
reads the EXR back into OUT/render.npy (--then-cycles: then Cycles writes OUT/cycles.exr through Blender's own
OpenImageIO in the same process, and STBVH renders again: must equal the first) and prints one line ``SESSION {json}`` with what happened (where ``stbvh`` was imported from, the
add-on module, the render status, times). Run by tests/blender/test_extension.py.
"""
import argparse
import importlib.util
import json
import os
import sys
import time

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def blender_ext():
    """Blender's own extension command-line module (what ``blender --command extension`` runs)."""
    path = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")
    spec = importlib.util.spec_from_file_location("stbvh_test_blender_ext", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def validate(zip_path):
    """``blender --command extension validate ZIP``, in process: (ok, messages)."""
    ext = blender_ext()
    tags = os.path.join(bpy.utils.system_resource("SCRIPTS"), "modules", "_bpy_internal", "extensions", "tags.py")
    messages = []

    def msg_fn(kind, text):
        messages.append("%s: %s" % (kind, text))
        return False   # False: go on

    ok = ext.subcmd_author.validate(ext.MessageLogger(msg_fn), source_path=zip_path, valid_tags_filepath=tags)
    return bool(ok), messages


def install(zip_path):
    """Install and enable the extension in the user repository; returns the add-on's module name."""
    import addon_utils
    if not hasattr(bpy.ops.extensions, "package_install_files"):
        addon_utils.enable("bl_pkg", default_set=True)
    repos = {r.module: r for r in bpy.context.preferences.extensions.repos}
    if "user_default" not in repos:
        raise SystemExit("no user_default extension repository (have %s)" % sorted(repos))
    result = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                      enable_on_install=True)
    if result != {"FINISHED"}:
        raise SystemExit("package_install_files returned %s" % result)
    name = "bl_ext.user_default.stbvh_render"
    if name not in bpy.context.preferences.addons:
        raise SystemExit("extension installed but not enabled: addons %s"
                         % sorted(a.module for a in bpy.context.preferences.addons))
    return name


def register_dev(addon_dir):
    """The repository's add-on (legacy layout), as addon/register.py does."""
    sys.path.insert(0, addon_dir)
    import stbvh_render
    stbvh_render.register()
    return "stbvh_render"


def build_model(path, res, samples, frame):
    """A glTF model (CesiumMilkTruck: textured) with a camera, a sun, a world, as bench_e2e_blender does."""
    from mathutils import Vector
    sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
    import scene_lib
    scene = scene_lib.empty_scene()
    assert bpy.ops.import_scene.gltf(filepath=path) == {"FINISHED"}
    for ob in [o for o in scene.objects if o.type == "CAMERA"]:
        bpy.data.objects.remove(ob, do_unlink=True)
    scene.frame_set(frame)
    dg = bpy.context.evaluated_depsgraph_get()
    pts = [ob.evaluated_get(dg).matrix_world @ Vector(c) for ob in scene.objects if ob.type == "MESH"
           for c in ob.evaluated_get(dg).bound_box]
    lo = Vector([min(p[i] for p in pts) for i in range(3)])
    hi = Vector([max(p[i] for p in pts) for i in range(3)])
    centre, radius = (lo + hi) / 2, (hi - lo).length / 2
    cam = scene_lib.camera(tuple(centre + Vector((0.9, -2.2, 0.8)).normalized() * radius * 2.6), tuple(centre))
    scene.camera = cam
    scene_lib.light("SUN", (0, 0, 10), 3.0, rotation=(0.6, 0.2, 0.8), name="Sun")
    scene_lib.world((0.3, 0.35, 0.4), 1.0)
    scene_lib.render_settings(scene, res=res, samples=samples, frame=frame)
    return scene


def render_stbvh(scene, out_dir, name, seed):
    """Render with STBVH to OUT/NAME.exr and OUT/NAME.npy; returns the render's seconds."""
    scene.render.engine = "STBVH"
    scene.stbvh.seed = seed
    scene.render.threads_mode, scene.render.threads = "FIXED", 2
    scene.stbvh.threads = 2
    return _render(scene, out_dir, name)


def _render(scene, out_dir, name):
    fmt = scene.render.image_settings
    fmt.file_format, fmt.color_depth, fmt.exr_codec = "OPEN_EXR", "32", "ZIP"
    scene.render.filepath = os.path.join(out_dir, name + ".exr")
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - t0
    import numpy as np
    img = bpy.data.images.load(scene.render.filepath)
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    np.save(os.path.join(out_dir, name + ".npy"), px.reshape(h, w, 4))
    bpy.data.images.remove(img)
    return seconds


def render_cycles(scene, out_dir):
    """Cycles in the same process, writing its EXR through Blender's own OpenImageIO and OpenEXR."""
    scene.render.engine = "CYCLES"
    scene.cycles.device, scene.cycles.samples = "CPU", 4
    seconds = _render(scene, out_dir, "cycles")
    return seconds


def denoise_session(scene, out_dir, seed, engine):
    """Render again with Render > Denoise on to OUT/denoised.npy: where pyoidn was imported from, whether the
    image was denoised, the warnings."""
    import stbvh
    out = {"denoise_unavailable": stbvh.denoise.unavailable_reason()}
    pyoidn = sys.modules.get("pyoidn")
    out["pyoidn_file"] = getattr(pyoidn, "__file__", None)
    out["cffi_backend_file"] = getattr(sys.modules.get("_cffi_backend"), "__file__", None)
    scene.stbvh.use_denoising = True
    try:
        out["denoise_render_seconds"] = render_stbvh(scene, out_dir, "denoised", seed)
    finally:
        scene.stbvh.use_denoising = False
    out["denoised"] = engine.LAST.get("stats", {}).get("denoised")
    out["denoise_seconds"] = engine.LAST.get("stats", {}).get("denoise_seconds")
    out["denoise_warnings"] = [m for lv, m in engine.LAST.get("reports", []) if lv == "WARNING"]
    # Viewport Denoise's path: the render session's native code loads pyoidn's library itself (OIDN's C API)
    import numpy as np
    try:
        out["oidn_library"] = stbvh.denoise.library_path()
        noisy = np.load(os.path.join(out_dir, "render.npy"))
        out["native_denoise_diff"] = float(np.abs(stbvh.denoise.denoise_native(noisy) -
                                                  stbvh.denoise.denoise(noisy)).max())
    except stbvh.denoise.DenoiserUnavailable as e:
        out["native_denoise_error"] = str(e)
    return out


def main(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--zip")
    ap.add_argument("--dev")
    ap.add_argument("--out", required=True)
    ap.add_argument("--res", type=int, nargs=2, default=(96, 54))
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--frame", type=int, default=12)
    ap.add_argument("--model", help="a glTF model to render instead of the demo scene")
    ap.add_argument("--denoise", action="store_true",
                    help="then render again with Render > Denoise on (OUT/denoised.npy): OIDN from the install")
    ap.add_argument("--then-cycles", action="store_true",
                    help="then render with Cycles (EXR through Blender's OIIO) and STBVH again: must be equal")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    info = {"blender": bpy.app.version_string, "python": sys.version.split()[0]}
    if args.zip:
        t0 = time.perf_counter()
        ok, messages = validate(os.path.abspath(args.zip))
        info.update(valid=ok, validate_messages=messages)
        if not ok:
            print("SESSION " + json.dumps(info), flush=True)
            return 1
        info["addon"] = install(os.path.abspath(args.zip))
        info["install_seconds"] = time.perf_counter() - t0
    else:
        info["addon"] = register_dev(os.path.abspath(args.dev))
    t0 = time.perf_counter()
    import stbvh
    info["import_seconds"] = time.perf_counter() - t0
    info["stbvh_file"] = stbvh.__file__
    if args.model:
        scene = build_model(os.path.abspath(args.model), tuple(args.res), args.samples, args.frame)
    else:
        sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
        import scene_lib
        scene = scene_lib.build_demo(res=tuple(args.res), samples=args.samples, frame=args.frame)
    info["render_seconds"] = render_stbvh(scene, args.out, "render", args.seed)
    if args.then_cycles:
        import numpy as np
        info["cycles_seconds"] = render_cycles(scene, args.out)
        render_stbvh(scene, args.out, "render_again", args.seed)
        first, again = (np.load(os.path.join(args.out, n + ".npy")) for n in ("render", "render_again"))
        info["again_max_abs_diff"] = float(np.abs(first - again).max())
        info["cycles_mean"] = float(np.load(os.path.join(args.out, "cycles.npy"))[..., :3].mean())
    engine = sys.modules[info["addon"] + ".engine"]
    if args.denoise:
        info.update(denoise_session(scene, args.out, args.seed, engine))
    info["status"] = engine.LAST.get("status")
    info["error"] = engine.LAST.get("error")
    info["steps"] = engine.LAST.get("steps")
    print("SESSION " + json.dumps(info, default=str), flush=True)
    ok = info["status"] == "finished" and info.get("again_max_abs_diff", 0.0) == 0.0
    return 0 if ok else 1


if __name__ == "__main__":
    code = main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    # os._exit: the bpy module's exit handlers can deadlock (seen: bpy 4.5's delayed_close_thread GlobalState
    # destructor waiting on its own condition variable), and everything this session had to write is written
    os._exit(code)
