#!/usr/bin/python3
"""Build the demo scene and render it with STBVH, plus a 2-step render of the same frame.

    /usr/bin/python3 blend_scenes/render_demo.py [--out demo] [--res-x 320 --res-y 180 --samples 64]

Writes into OUT (default demo/, git-ignored):
  demo.blend            the scene (blend_scenes/make_demo.py)
  demo.exr, demo.png    per-object steps (Auto: wheels many, body 2, the set 1)
  demo_2steps.exr/.png  every moving object at 2 steps (linear blur), same frame and samples
  compare.png           the two side by side (left: per-object steps, right: 2 steps)
  steps.txt             the stats lines of both renders (steps per object, BVH, memory)
Each render is `blender -b demo.blend --python addon/register.py -E STBVH -F OPEN_EXR -o ... -f N`.
"""
import argparse
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BLENDER = os.environ.get("BLENDER", "blender")


def run(cmd, env=None):
    print("+", " ".join(cmd), flush=True)
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        sys.stdout.write(p.stdout[-4000:])
        sys.stderr.write(p.stderr[-4000:])
        raise SystemExit("command failed (%d)" % p.returncode)
    return p.stdout


def render(blend, out_dir, name, frame, env, extra_expr=None):
    png = os.path.join(out_dir, name + ".png")
    env = dict(env, STBVH_ALSO_PNG=png)
    cmd = [BLENDER, "-b", blend, "--python", os.path.join(ROOT, "addon", "register.py")]
    if extra_expr:
        cmd += ["--python-expr", extra_expr]
    cmd += ["-E", "STBVH", "-F", "OPEN_EXR", "-o", os.path.join(out_dir, name + "_####"),
            "-f", str(frame)]
    stdout = run(cmd, env)
    exr = os.path.join(out_dir, "%s_%04d.exr" % (name, frame))
    if not os.path.exists(exr):
        sys.stdout.write(stdout[-4000:])
        raise SystemExit("no image written: %s" % exr)
    shutil.move(exr, os.path.join(out_dir, name + ".exr"))
    # (the .blend is read before register.py runs: Blender's "Engine 'STBVH' not available" is harmless)
    errors = [l for l in stdout.splitlines() if l.startswith("Error") and "not available" not in l]
    if errors:
        raise SystemExit("render reported: %s" % errors[0])
    stats = [l for l in stdout.splitlines() if l.startswith("Info: Steps:")]
    bvh = [l.split("| ", 2)[-1] for l in stdout.splitlines() if l.startswith("Fra:") and "| BVH " in l]
    line = stats[-1][6:] if stats else ""
    if bvh:
        line += "\n    " + bvh[-1].split(" | Steps:")[0]
    return line


COMPARE = r"""
import bpy, numpy as np, sys
a, b, out = sys.argv[sys.argv.index('--') + 1:]
ims = [bpy.data.images.load(p) for p in (a, b)]
w, h = ims[0].size
px = [np.array(im.pixels[:], np.float32).reshape(h, w, 4) for im in ims]
gap = np.ones((h, 4, 4), np.float32)
both = np.concatenate([px[0], gap, px[1]], axis=1)
img = bpy.data.images.new('compare', both.shape[1], h, alpha=True)
img.pixels.foreach_set(both.ravel())
img.filepath_raw = out
img.file_format = 'PNG'
img.save()
"""


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "demo"))
    ap.add_argument("--res-x", type=int, default=320)
    ap.add_argument("--res-y", type=int, default=180)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--frame", type=int, default=12)
    args = ap.parse_args()
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    env = dict(os.environ)
    build_py = os.path.join(ROOT, "build", "python")
    if "STBVH_PYTHON_DIR" not in env and os.path.isdir(os.path.join(build_py, "stbvh")):
        env["STBVH_PYTHON_DIR"] = build_py
    blend = os.path.join(out, "demo.blend")
    run([BLENDER, "-b", "--factory-startup", "--python", os.path.join(HERE, "make_demo.py"), "--",
         blend, "--res-x", str(args.res_x), "--res-y", str(args.res_y), "--samples", str(args.samples),
         "--frame", str(args.frame)], env)
    multi = render(blend, out, "demo", args.frame, env)
    two = render(blend, out, "demo_2steps", args.frame, env,
                 extra_expr="import bpy; bpy.context.scene.stbvh.override_steps = 2")
    run([BLENDER, "-b", "--factory-startup", "--python-expr", COMPARE, "--",
         os.path.join(out, "demo.png"), os.path.join(out, "demo_2steps.png"),
         os.path.join(out, "compare.png")], env)
    with open(os.path.join(out, "steps.txt"), "w") as f:
        f.write("per-object steps: %s\n2 steps:          %s\n" % (multi, two))
    print("per-object steps:", multi)
    print("2 steps:         ", two)
    for n in ("demo.png", "demo.exr", "demo_2steps.png", "demo_2steps.exr", "compare.png", "steps.txt"):
        print("wrote", os.path.join(out, n))
