#!/usr/bin/env python3
"""The extension on a clean system (issue 19): a minimal Debian 12 made with debootstrap inside the build tree,
with no OpenImageIO, no TBB, no Debian Blender: only Python 3.11 and a venv holding PyPI's bpy 4.5.

    /usr/bin/python3 tests/clean_system/clean_system.py ZIP [--root build-ext/chroot/bookworm]

1. The chroot: ``debootstrap --variant=minbase bookworm``, then ``python3.11-venv`` and the few X11/GL client
   libraries bpy's own binary links (no image, TBB or Blender packages); cached by ROOT/.stbvh-done, so a machine
   pays for it once. The check that OpenImageIO and TBB are absent runs every time.
2. The venv: ROOT/opt/venv-bpy45 with ``bpy==4.5.*`` and ``numpy<2`` from PyPI (cached by a stamp).
3. In the chroot (with /proc and /dev bound): tests/blender/extension_session.py --zip ZIP validates, installs
   and enables the extension through Blender's own API, renders the demo scene to EXR.
4. On the host, the same session in the --dev mode (the development add-on and build) renders the same scene.
The two images must be equal. Prints one line ``CLEAN {json}`` with the times; exits non-zero on any failure.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SESSION = os.path.join(ROOT, "tests", "blender", "extension_session.py")
#: Shared libraries bpy's binary itself needs that minbase lacks (none of them image, TBB or Blender packages).
BPY_RUNTIME_DEBS = ["python3.11-venv", "libx11-6", "libxrender1", "libxxf86vm1", "libxfixes3", "libxi6",
                    "libxkbcommon0", "libsm6", "libice6", "libgl1", "libegl1", "libwayland-client0",
                    "libdbus-1-3"]
CHROOT = shutil.which("chroot") or "/usr/sbin/chroot"
FORBIDDEN = ("libOpenImageIO", "libtbb", "libOpenEXR", "libembree")
DEMO = ["--res", "96", "54", "--samples", "8", "--seed", "7", "--frame", "12"]
TRUCK = "CesiumMilkTruck.glb"   # ../shared/scenes: textured (base colour images packed in the .glb)


def scenes(model_dir):
    """(name, session arguments) of the scenes rendered in the chroot and on the host."""
    return [("demo", DEMO + ["--then-cycles"]),
            ("truck", ["--model", os.path.join(model_dir, TRUCK), "--res", "96", "72", "--samples", "8",
                       "--seed", "7", "--frame", "12"])]


def run(cmd, **kw):
    print("+", " ".join(cmd), flush=True)
    return subprocess.run(cmd, check=True, **kw)


def ensure_chroot(root):
    """Debian 12 minbase with Python 3.11 and bpy's runtime libraries, made once."""
    if not os.path.exists(os.path.join(root, ".stbvh-done")):
        if not shutil.which("debootstrap"):
            run(["apt-get", "install", "-y", "-qq", "debootstrap"])
        if os.path.isdir(root):
            shutil.rmtree(root)
        os.makedirs(os.path.dirname(root), exist_ok=True)
        run(["nice", "-n", "15", "debootstrap", "--variant=minbase", "--include=ca-certificates", "bookworm", root,
             "http://deb.debian.org/debian"])
        shutil.copy("/etc/resolv.conf", os.path.join(root, "etc", "resolv.conf"))
        run([CHROOT, root, "sh", "-c", "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y "
             "-qq --no-install-recommends " + " ".join(BPY_RUNTIME_DEBS)])
        open(os.path.join(root, ".stbvh-done"), "w").close()
    libdir = os.path.join(root, "usr", "lib", "x86_64-linux-gnu")
    present = sorted(f for f in os.listdir(libdir) if f.startswith(FORBIDDEN))
    if present or os.path.exists(os.path.join(root, "usr", "bin", "blender")):
        raise SystemExit("the chroot is not clean: %s" % (present or "usr/bin/blender"))


def ensure_venv(root):
    """ROOT/opt/venv-bpy45 with PyPI's bpy 4.5 (made once)."""
    venv = "/opt/venv-bpy45"
    stamp = os.path.join(root, venv.lstrip("/"), ".stbvh-bpy-4.5")
    if not os.path.exists(stamp):
        # the host's certificate bundle: the one this machine reaches PyPI with
        shutil.copy("/etc/ssl/certs/ca-certificates.crt", os.path.join(root, "etc", "ssl", "certs",
                                                                       "ca-certificates.crt"))
        run([CHROOT, root, "/usr/bin/python3.11", "-m", "venv", venv])
        env = {"PATH": "/usr/bin:/bin", "HOME": "/root", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
        run([CHROOT, root, venv + "/bin/pip", "install", "-q", "bpy==4.5.*", "numpy<2"], env=env)
        open(stamp, "w").close()
    return venv + "/bin/python"


class Mounts:
    """/proc and /dev bound into the chroot for the session, unmounted after."""

    def __init__(self, root):
        self.points = [os.path.join(root, "proc"), os.path.join(root, "dev")]

    def __enter__(self):
        run(["mount", "-t", "proc", "proc", self.points[0]])
        run(["mount", "--bind", "/dev", self.points[1]])
        return self

    def __exit__(self, *exc):
        for p in reversed(self.points):
            subprocess.run(["umount", "-l", p])


def prepare_chroot_work(root, zip_path, model_dir):
    """ROOT/stbvh-test: the session script, blend_scenes, the zip and the model."""
    work = os.path.join(root, "stbvh-test")
    if os.path.isdir(work):
        shutil.rmtree(work)
    os.makedirs(os.path.join(work, "tests", "blender"))
    shutil.copy(SESSION, os.path.join(work, "tests", "blender"))
    shutil.copytree(os.path.join(ROOT, "blend_scenes"), os.path.join(work, "blend_scenes"))
    shutil.copy(zip_path, os.path.join(work, "stbvh_render.zip"))
    shutil.copy(os.path.join(model_dir, TRUCK), work)
    return work


def session_in_chroot(root, python, name, args):
    """The extension session inside the chroot (a fresh user directory each); returns (info, image)."""
    work = os.path.join(root, "stbvh-test")
    user = "/stbvh-test/user-" + name
    env = {"PATH": "/usr/bin:/bin", "HOME": "/root", "BLENDER_USER_RESOURCES": user,
           "BLENDER_USER_CONFIG": user + "/config", "BLENDER_USER_SCRIPTS": user + "/scripts",
           "BLENDER_USER_DATAFILES": user + "/datafiles", "BLENDER_USER_EXTENSIONS": user + "/extensions"}
    with Mounts(root):
        p = subprocess.run([CHROOT, root, python, "/stbvh-test/tests/blender/extension_session.py", "--",
                            "--zip", "/stbvh-test/stbvh_render.zip", "--out", "/stbvh-test/out-" + name] + args,
                           env=env, capture_output=True, text=True, timeout=900)
    return _result(p), np.load(os.path.join(work, "out-" + name, "render.npy"))


def session_on_host(out_dir, args):
    """The development add-on and build (the stbvh this Python imports) in the shared bpy 4.5 venv."""
    import stbvh
    dev_python = os.path.dirname(os.path.dirname(os.path.abspath(stbvh.__file__)))
    bpy_python = os.environ.get("STBVH_BPY45_PYTHON", os.path.join(ROOT, "build", "venv-bpy45", "bin", "python"))
    env = dict(os.environ, PYTHONPATH=dev_python)
    p = subprocess.run([bpy_python, SESSION, "--", "--dev", os.path.join(ROOT, "addon"), "--out", out_dir] + args,
                       env=env, capture_output=True, text=True, timeout=900)
    return _result(p), np.load(os.path.join(out_dir, "render.npy"))


def _result(p):
    lines = [l for l in p.stdout.splitlines() if l.startswith("SESSION ")]
    if p.returncode != 0 or not lines:
        sys.stdout.write(p.stdout[-4000:])
        sys.stderr.write(p.stderr[-4000:])
        raise SystemExit("session failed (%d)" % p.returncode)
    return json.loads(lines[-1][8:])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("zip")
    ap.add_argument("--root", default=os.path.join(ROOT, "build-ext", "chroot", "bookworm"))
    args = ap.parse_args(argv)
    sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
    import shared_scenes
    model_dir = shared_scenes.scenes_dir()
    t0 = time.perf_counter()
    root = os.path.abspath(args.root)
    ensure_chroot(root)
    python = ensure_venv(root)
    prepare_chroot_work(root, os.path.abspath(args.zip), model_dir)
    results, ok = {"setup_seconds": round(time.perf_counter() - t0, 1)}, True
    for name, session_args in scenes(model_dir):
        t1 = time.perf_counter()
        chroot_args = [("/stbvh-test/" + TRUCK) if a.endswith(TRUCK) else a for a in session_args]
        info, image = session_in_chroot(root, python, name, chroot_args)
        seconds = time.perf_counter() - t1
        _dev_info, dev_image = session_on_host(os.path.join(root, "stbvh-test", "host-" + name), session_args)
        diff = float(np.abs(image - dev_image).max())
        results[name] = {"session_seconds": round(seconds, 1), "install_seconds": info.get("install_seconds"),
                         "import_seconds": info.get("import_seconds"), "render_seconds": info.get("render_seconds"),
                         "stbvh_file": info["stbvh_file"], "status": info["status"], "max_abs_diff_to_dev": diff,
                         "mean": float(image[..., :3].mean()),
                         "after_cycles_max_abs_diff": info.get("again_max_abs_diff"),
                         "cycles_mean": info.get("cycles_mean")}
        ok = ok and info["status"] == "finished" and diff == 0.0 and info["stbvh_file"].startswith("/stbvh-test/user")
    results["total_seconds"] = round(time.perf_counter() - t0, 1)
    print("CLEAN " + json.dumps(results), flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
