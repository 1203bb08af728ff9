"""One fresh bpy 4.2+ process as a user's Blender: install and render the STBVH extension, or the development add-on.

    BLENDER_USER_RESOURCES=... python extension_session.py --zip stbvh_render-0.1.0.zip --out DIR [--samples N ...]
    python extension_session.py --dev ADDON_DIR --out DIR ...   # the repository's add-on, stbvh from PYTHONPATH

With --zip: validates the zip with the checks of ``blender --command extension validate`` (Blender's own
bl_pkg/cli/blender_ext.py, from the running Blender), installs it with ``bpy.ops.extensions.package_install_files``
into the user repository ``user_default`` (under BLENDER_USER_EXTENSIONS, which the caller points at a temporary
directory) and enables it, as Preferences -> Get Extensions -> Install from Disk does. Then (both modes) builds the
demo scene (blend_scenes/scene_lib.build_demo), renders it with STBVH to OUT/render.exr, reads the EXR back into
OUT/render.npy and prints one line ``SESSION {json}`` with what happened (where ``stbvh`` was imported from, the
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


def diffuse_materials():
    """Every Principled BSDF replaced by a Diffuse BSDF of its base colour (plus an Emission of its emission
    colour and strength, through an Add Shader, where it emits): the add-on on main reads 3.x's Principled
    inputs only, and 4.x's (Specular Tint a colour) fail its checks; the Principled v2 work changes that."""
    for mat in bpy.data.materials:
        nt = mat.node_tree if mat.use_nodes else None
        bsdf = nt.nodes.get("Principled BSDF") if nt else None
        if bsdf is None:
            continue
        out = next(n for n in nt.nodes if n.type == "OUTPUT_MATERIAL")
        diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
        diffuse.inputs["Color"].default_value = bsdf.inputs["Base Color"].default_value
        shader = diffuse.outputs["BSDF"]
        strength = bsdf.inputs["Emission Strength"].default_value
        key = "Emission Color" if "Emission Color" in bsdf.inputs else "Emission"
        if strength > 0 and max(bsdf.inputs[key].default_value[:3]) > 0:
            em = nt.nodes.new("ShaderNodeEmission")
            em.inputs["Color"].default_value = bsdf.inputs[key].default_value
            em.inputs["Strength"].default_value = strength
            add = nt.nodes.new("ShaderNodeAddShader")
            nt.links.new(shader, add.inputs[0])
            nt.links.new(em.outputs["Emission"], add.inputs[1])
            shader = add.outputs["Shader"]
        nt.nodes.remove(bsdf)
        nt.links.new(shader, out.inputs["Surface"])


def render_demo(out_dir, res, samples, seed, frame, diffuse=False):
    """Build the demo scene, render it to OUT/render.exr and OUT/render.npy; returns the render's seconds."""
    sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
    import scene_lib
    scene = scene_lib.build_demo(res=res, samples=samples, frame=frame)
    if diffuse:
        diffuse_materials()
    scene.stbvh.seed = seed
    scene.render.threads_mode, scene.render.threads = "FIXED", 2
    scene.stbvh.threads = 2
    fmt = scene.render.image_settings
    fmt.file_format, fmt.color_depth, fmt.exr_codec = "OPEN_EXR", "32", "ZIP"
    scene.render.filepath = os.path.join(out_dir, "render.exr")
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - t0
    import numpy as np
    img = bpy.data.images.load(scene.render.filepath)
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    np.save(os.path.join(out_dir, "render.npy"), px.reshape(h, w, 4))
    return seconds


def main(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--zip")
    ap.add_argument("--dev")
    ap.add_argument("--out", required=True)
    ap.add_argument("--res", type=int, nargs=2, default=(96, 54))
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--frame", type=int, default=12)
    ap.add_argument("--diffuse", action="store_true", help="Diffuse BSDFs for the demo's Principled BSDFs")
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
    info["render_seconds"] = render_demo(args.out, tuple(args.res), args.samples, args.seed, args.frame,
                                         args.diffuse)
    engine = sys.modules[info["addon"] + ".engine"]
    info["status"] = engine.LAST.get("status")
    info["error"] = engine.LAST.get("error")
    info["steps"] = engine.LAST.get("steps")
    print("SESSION " + json.dumps(info, default=str), flush=True)
    return 0 if info["status"] == "finished" else 1


if __name__ == "__main__":
    code = main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    # os._exit: the bpy module's exit handlers can deadlock (seen: bpy 4.5's delayed_close_thread GlobalState
    # destructor waiting on its own condition variable), and everything this session had to write is written
    os._exit(code)
