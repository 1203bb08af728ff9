"""The Rendered viewport in a real Blender window under Xvfb (issue 20 item 1).

Starts `xvfb-run blender` on a start file with tests/blender/viewport_tour.py, which builds a floor lit
only by a red emissive plane, switches the camera view to Rendered with STBVH, zooms, deletes the emitter
and switches the engine while it renders, taking screenshots (build/viewport_window/, the path is
printed). Skipped when xvfb-run, xauth or ImageMagick is missing.
"""

import json
import os
import shutil
import subprocess
import sys

import pytest

import addon_testlib as lib

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(lib.ROOT, "build", "viewport_window")


def _blender():
    return os.environ.get("BLENDER") or shutil.which("blender") or "/usr/bin/blender"


@pytest.fixture(scope="module")
def tour(tmp_path_factory):
    for tool in ("xvfb-run", "xauth", "import", "convert"):
        if shutil.which(tool) is None:
            pytest.skip("%s is not installed (Debian packages xvfb, xauth, imagemagick)" % tool)
    work = tmp_path_factory.mktemp("viewport")
    addons = work / "scripts" / "addons"
    addons.mkdir(parents=True)
    os.symlink(os.path.join(lib.ADDON_DIR, "stbvh_render"), addons / "stbvh_render")
    start = work / "start.blend"
    subprocess.run([_blender(), "-b", "--factory-startup", "-noaudio", "--python-expr",
                    "import bpy; bpy.ops.wm.save_as_mainfile(filepath=%r)" % str(start)],
                   check=True, capture_output=True, timeout=120)
    shutil.rmtree(OUT, ignore_errors=True)
    os.makedirs(OUT)
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(work / "scripts"))
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", _blender(), "--factory-startup", "-noaudio",
           str(start), "--python", os.path.join(HERE, "viewport_tour.py"), "--", OUT]
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=180)
    except subprocess.TimeoutExpired:
        pytest.fail("Blender under Xvfb did not finish within 180 s (a hang)")
    with open(os.path.join(OUT, "blender.log"), "w") as f:
        f.write(proc.stdout + proc.stderr)
    path = os.path.join(OUT, "tour.json")
    if not os.path.exists(path):
        if "xvfb-run: error" in proc.stderr or "cannot open display" in (proc.stdout + proc.stderr):
            pytest.skip("no X server could start: %s" % proc.stderr[-300:])
        pytest.fail("the viewport tour wrote no result (rc %d, a crash?): %s" % (proc.returncode,
                                                                                  proc.stderr[-2000:]))
    print("screenshots and log in", OUT, file=sys.stderr)
    with open(path) as f:
        result = json.load(f)
    result["returncode"] = proc.returncode
    result["log"] = proc.stdout + proc.stderr
    return result


def test_no_errors(tour):
    assert not tour["errors"], tour["errors"]
    assert "Traceback" not in tour["log"], tour["log"][-3000:]
    assert "did not stop" not in tour["log"], tour["log"][-3000:]


def test_solid_shading_is_grey(tour):
    r, g, b = tour["steps"]["solid"]["mean"]
    assert abs(r - g) < 12 and abs(r - b) < 12, tour["steps"]["solid"]


def test_rendered_viewport_shows_the_red_lit_floor(tour):
    step = tour["steps"]["rendered"]
    assert step["shading"] == "RENDERED" and step["engine"] == "STBVH"
    assert any(s.get("version") for s in step["states"]), step  # images arrived from the render thread
    r, g, b = step["mean"]
    assert r > 25 and r > 2.0 * g + 5 and r > 2.0 * b + 5, step


def test_zoom_restarts_with_the_new_view(tour):
    assert tour["keys_before_zoom"] != tour["keys_after_zoom"], tour
    step = tour["steps"]["zoomed"]
    r, g, b = step["mean"]
    assert r > 2.0 * g + 5, step


def test_first_image_arrives(tour):
    print("first viewport image %.2f s after switching to Rendered" % tour["first_image_seconds"])
    assert tour["first_image_seconds"] is not None and tour["first_image_seconds"] < 30, tour


def test_material_edit_retranslates_that_material_alone(tour):
    after = tour["after_recolour"]
    assert [a["syncs"] for a in after] == tour["syncs_before_recolour"], after  # no full sync
    assert [a["last_sync"] for a in after] == ["materials"], after
    r, g, b = tour["steps"]["green"]["mean"]
    assert g > 25 and g > 2.0 * r + 5 and g > 2.0 * b + 5, tour["steps"]["green"]


def test_world_edit_rereads_the_lights_only(tour):
    after = tour["after_world"]
    assert [a["syncs"] for a in after] == tour["syncs_before_world"], after  # no full sync
    assert [a["last_sync"] for a in after] == ["lights"], after
    r, g, b = tour["steps"]["blue"]["mean"]
    assert b > tour["steps"]["green"]["mean"][2] + 10, tour["steps"]["blue"]  # the blue world shows


def test_viewport_motion_blur_samples_the_shutter(tour):
    after = tour["after_motion"]
    assert [a["last_sync"] for a in after] == ["motion"], after
    assert after[0]["times"] >= 3 and after[0]["error"] is None, after  # the moving emitter's steps
    assert tour["frame_after_motion"] == tour["frame_before_motion"], tour  # the frame restored


def test_deleting_the_emitter_while_rendering(tour):
    step = tour["steps"]["deleted"]
    assert all(s.get("error") is None for s in step["states"]), step
    r, g, b = step["mean"]
    green = tour["steps"]["green"]["mean"][1]
    assert g < 0.5 * green, (step, green)  # the (green by now) light is gone from the image


def test_switching_engine_stops_the_render_thread(tour):
    step = tour["steps"]["eevee"]
    assert step["engine"] == "BLENDER_EEVEE"
    assert step["threads"] == [], step  # joined when the viewport engine was freed
    assert step["counts"]["started"] == step["counts"]["ended"] > 0, step


def test_blender_quits(tour):
    assert tour["returncode"] == 0, tour["log"][-2000:]
