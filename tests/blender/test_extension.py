"""The Blender 4.2+ extension (issue 19): validated, installed and enabled through Blender's own extension API in
a fresh bpy process with an empty user directory, it renders the demo scene to EXR; the render equals the
development add-on's with the development build's module (same scene, samples, seed).

bpy 4.2+ only (the shared venv's bpy 4.5): Debian's Blender 3.4 has no extensions, the test skips there.

Which module the extension carries: STBVH_EXTENSION_BUILD (a build directory with python/stbvh), else
<repo>/build-ext (the self-contained module, ``make build-ext``) when it is built, else the build whose ``stbvh``
this Blender imports (run.py puts <repo>/build/python on the path). The zip is written into the test's temporary
directory by addon/build_extension.py, as ``./dev extension`` writes it.
"""
import json
import os
import subprocess
import sys
import zipfile

import bpy
import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SESSION = os.path.join(HERE, "extension_session.py")
HAS_EXTENSIONS = bpy.app.version >= (4, 2, 0)
#: The demo scene's settings in both sessions.
DEMO = ["--res", "96", "54", "--samples", "8", "--seed", "7", "--frame", "12"]
SKIP_REASON = "Blender %s has no extension system (4.2+): test_extension.py runs in bpy 4.5" % (
    bpy.app.version_string)

if not HAS_EXTENSIONS:
    sys.__stderr__.write("test_extension.py: skipped: %s\n" % SKIP_REASON)
pytestmark = pytest.mark.skipif(not HAS_EXTENSIONS, reason=SKIP_REASON)


def _module_build_dir():
    env = os.environ.get("STBVH_EXTENSION_BUILD")
    if env:
        return os.path.abspath(env)
    ext = os.path.join(ROOT, "build-ext")
    if os.path.isdir(os.path.join(ext, "python", "stbvh")) and any(
            f.startswith("_native") for f in os.listdir(os.path.join(ext, "python", "stbvh"))):
        return ext
    import stbvh
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(stbvh.__file__))))


def _session(args, out_dir, env_extra, drop_pythonpath):
    env = dict(os.environ)
    if drop_pythonpath:
        env.pop("PYTHONPATH", None)
        env.pop("STBVH_PYTHONPATH", None)
    env.update(env_extra)
    cmd = [sys.executable, SESSION, "--"] + args + ["--out", out_dir] + DEMO
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600, cwd=out_dir)
    lines = [l for l in p.stdout.splitlines() if l.startswith("SESSION ")]
    info = json.loads(lines[-1][8:]) if lines else None
    assert p.returncode == 0 and info, "session failed (%d):\n%s\n%s" % (
        p.returncode, p.stdout[-3000:], p.stderr[-3000:])
    return info


@pytest.fixture(scope="module")
def extension_run(tmp_path_factory):
    sys.path.insert(0, os.path.join(ROOT, "addon"))
    import build_extension
    tmp = tmp_path_factory.mktemp("extension")
    build_dir = _module_build_dir()
    zip_path, wheel = build_extension.build_extension(build_dir, out=str(tmp / "stbvh_render.zip"),
                                                      wheel_dir=str(tmp / "wheels"))
    user = tmp / "user"
    env = {"BLENDER_USER_RESOURCES": str(user), "BLENDER_USER_CONFIG": str(user / "config"),
           "BLENDER_USER_SCRIPTS": str(user / "scripts"), "BLENDER_USER_DATAFILES": str(user / "datafiles"),
           "BLENDER_USER_EXTENSIONS": str(user / "extensions")}
    out = tmp / "render"
    out.mkdir()
    info = _session(["--zip", zip_path, "--denoise"], str(out), env, drop_pythonpath=True)
    sys.__stderr__.write("test_extension: module from %s, wheel %s, zip %d bytes; %s\n" % (
        build_dir, os.path.basename(wheel), os.path.getsize(zip_path),
        {k: info[k] for k in ("install_seconds", "import_seconds", "render_seconds")}))
    return {"info": info, "user": str(user), "out": str(out), "build_dir": build_dir, "zip": zip_path}


def test_extension_validates_installs_and_renders(extension_run):
    info = extension_run["info"]
    assert info["valid"], info["validate_messages"]
    assert info["addon"] == "bl_ext.user_default.stbvh_render"
    # the module came from the wheel Blender installed in the temporary user directory, not from the checkout
    assert info["stbvh_file"].startswith(extension_run["user"]), info["stbvh_file"]
    assert info["status"] == "finished", info["error"]
    img = np.load(os.path.join(extension_run["out"], "render.npy"))
    assert img.shape == (54, 96, 4)
    assert np.isfinite(img).all()
    assert 0.02 < float(img[..., :3].mean()) < 5.0
    assert info["steps"].get("Body") == 2, info["steps"]


def test_extension_render_equals_development_build(extension_run, tmp_path):
    import stbvh
    dev_python = os.path.dirname(os.path.dirname(os.path.abspath(stbvh.__file__)))
    info = _session(["--dev", os.path.join(ROOT, "addon")], str(tmp_path),
                    {"PYTHONPATH": dev_python}, drop_pythonpath=True)
    assert info["stbvh_file"].startswith(dev_python), info["stbvh_file"]
    assert info["status"] == "finished", info["error"]
    dev = np.load(os.path.join(str(tmp_path), "render.npy"))
    ext = np.load(os.path.join(extension_run["out"], "render.npy"))
    sys.__stderr__.write("test_extension: dev module %s, extension module from %s: max |diff| %g\n" % (
        dev_python, extension_run["build_dir"], float(np.abs(dev - ext).max())))
    np.testing.assert_array_equal(ext, dev)


def test_extension_denoises_with_its_own_oidn(extension_run):
    """Render > Denoise in the extension install: pyoidn (and cffi) come from the wheels Blender installed in the
    user's extension site-packages, the render is denoised with no warning, and denoising changes the image."""
    info = extension_run["info"]
    with zipfile.ZipFile(extension_run["zip"]) as z:
        wheels = sorted(n for n in z.namelist() if n.startswith("wheels/"))
    sys.__stderr__.write("test_extension: zip %d bytes, wheels %s; denoise: %s\n" % (
        os.path.getsize(extension_run["zip"]), [w[7:] for w in wheels],
        {k: info.get(k) for k in ("denoised", "denoise_seconds", "pyoidn_file", "denoise_unavailable",
                                  "denoise_warnings", "oidn_library", "native_denoise_diff")}))
    assert any(w.startswith("wheels/pyoidn-") for w in wheels), wheels
    assert info["denoise_unavailable"] is None, info["denoise_unavailable"]
    assert info["denoised"] is True, info["denoise_warnings"]
    assert not info["denoise_warnings"], info["denoise_warnings"]
    assert info["pyoidn_file"].startswith(extension_run["user"]), info["pyoidn_file"]
    # Viewport Denoise's native path finds the same install's library and denoises as pyoidn does
    assert info.get("native_denoise_error") is None, info["native_denoise_error"]
    assert info["oidn_library"].startswith(extension_run["user"]), info["oidn_library"]
    assert info["native_denoise_diff"] <= 1e-5, info["native_denoise_diff"]
    noisy = np.load(os.path.join(extension_run["out"], "render.npy"))
    clean = np.load(os.path.join(extension_run["out"], "denoised.npy"))
    assert clean.shape == noisy.shape and np.isfinite(clean).all()
    assert float(np.abs(clean - noisy)[..., :3].mean()) > 1e-3  # OIDN ran: the 8-sample image changed
    # denoising keeps the exposure: the mean within 5 % of the noisy one
    assert abs(float(clean[..., :3].mean()) / float(noisy[..., :3].mean()) - 1.0) < 0.05
