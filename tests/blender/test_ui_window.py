"""The add-on in a real Blender window under Xvfb: tabs, Shader Editor and an F12 render.

Starts `xvfb-run blender` (not -b) on the default scene with tests/blender/window_tour.py, which
writes its findings to tour.json and screenshots next to it, in build/ui_window/ (the path is
printed). Skipped when xvfb-run, xauth or ImageMagick's `import` is missing.
"""

import json
import os
import shutil
import subprocess
import sys

import pytest

import addon_testlib as lib

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(lib.ROOT, "build", "ui_window")


def _blender():
    return os.environ.get("BLENDER") or shutil.which("blender") or "/usr/bin/blender"


@pytest.fixture(scope="module")
def tour(tmp_path_factory):
    if lib.BPY_MODULE:
        pytest.skip("the bpy module has no window; the window tests run in Debian's Blender 3.4")
    for tool in ("xvfb-run", "xauth", "import"):
        if shutil.which(tool) is None:
            pytest.skip("%s is not installed (Debian packages xvfb, xauth, imagemagick)" % tool)
    work = tmp_path_factory.mktemp("window")
    addons = work / "scripts" / "addons"
    addons.mkdir(parents=True)
    os.symlink(os.path.join(lib.ADDON_DIR, "stbvh_render"), addons / "stbvh_render")
    start = work / "start.blend"  # a .blend on the command line: no splash screen over the UI
    subprocess.run([_blender(), "-b", "--factory-startup", "-noaudio", "--python-expr",
                    "import bpy; bpy.ops.wm.save_as_mainfile(filepath=%r)" % str(start)],
                   check=True, capture_output=True, timeout=120)
    shutil.rmtree(OUT, ignore_errors=True)
    os.makedirs(OUT)
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(work / "scripts"))
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", _blender(), "--factory-startup", "-noaudio",
           str(start), "--python", os.path.join(HERE, "window_tour.py"), "--", OUT]
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired:
        pytest.fail("Blender under Xvfb did not finish within 240 s")
    with open(os.path.join(OUT, "blender.log"), "w") as f:
        f.write(proc.stdout + proc.stderr)
    path = os.path.join(OUT, "tour.json")
    if not os.path.exists(path):
        if "xvfb-run: error" in proc.stderr or "cannot open display" in (proc.stdout + proc.stderr):
            pytest.skip("no X server could start: %s" % proc.stderr[-300:])
        pytest.fail("the window tour wrote no result (rc %d): %s" % (proc.returncode, proc.stderr[-2000:]))
    print("screenshots and log in", OUT, file=sys.stderr)
    with open(path) as f:
        return json.load(f)


def test_no_errors_in_the_window(tour):
    assert not tour["errors"], tour["errors"]


@pytest.mark.parametrize("tab,panel", [
    ("OUTPUT", "RENDER_PT_format"), ("OUTPUT", "RENDER_PT_frame_range"), ("OUTPUT", "RENDER_PT_output"),
    ("DATA", "STBVH_LIGHT_PT_light"), ("DATA", "STBVH_LIGHT_PT_nodes"),
    ("MATERIAL", "STBVH_MATERIAL_PT_context"), ("MATERIAL", "STBVH_MATERIAL_PT_surface"),
])
def test_tab_panels_drawn(tour, tab, panel):
    t = tour["tabs"][tab]
    assert t["context"] == tab
    assert t["polls"][panel], t
    assert os.path.getsize(os.path.join(OUT, tab.lower() + ".png")) > 10000


def test_shader_editor_in_the_window(tour):
    assert tour["shader_editor"] == "ShaderNodeTree", tour["shader_editor"]


def test_f12_render_in_the_window(tour):
    assert tour["render_invoke"] == ["RUNNING_MODAL"], tour["render_invoke"]
    assert tour["render_status"] == "finished", (tour["render_status"], tour["render_error"])
    assert tour["render_result_size"] == [160, 120], tour["render_result_size"]
