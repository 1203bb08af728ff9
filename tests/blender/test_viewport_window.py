"""The Rendered viewport in a real Blender window under Xvfb (issue 20 item 1).

Starts `xvfb-run blender` on a start file with tests/blender/viewport_tour.py, which builds a floor lit
only by a red emissive plane, switches the camera view to Rendered with STBVH, zooms, deletes the emitter
and switches the engine while it renders, taking screenshots (build/viewport_window/, the path is
printed). Skipped when xvfb-run, xauth or ImageMagick is missing.
"""

import json
import os
import shutil
import signal
import subprocess
import sys

import pytest

import addon_testlib as lib

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(lib.ROOT, "build", "viewport_window")


def _blender():
    return os.environ.get("BLENDER") or shutil.which("blender") or "/usr/bin/blender"


def _run_tour(tmp_path_factory, script, out, result_name, timeout, args=(), python_debug=False):
    """Run ``script`` in a real Blender window under Xvfb (a fresh start file, the add-on linked into user
    scripts); the JSON it writes to ``out``/``result_name``, plus "returncode" and "log". ``python_debug``:
    Python's debug allocator (``PYTHONMALLOC=debug``), which stops Blender with "Python memory allocator
    called without holding the GIL" where Python runs on another thread while Blender's main thread runs
    Python inside an operator without the GIL (undo does; it corrupts the interpreter's heap otherwise)."""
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
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(work / "scripts"))
    debug = []
    if python_debug:
        env["PYTHONMALLOC"] = "debug"
        debug = ["--python-use-system-env"]  # else Blender's Python ignores PYTHONMALLOC
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", _blender(), "--factory-startup", "-noaudio"] + debug + [
           str(start), "--python", os.path.join(HERE, script), "--", out] + list(args)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # its own process group: a hang is killed with Xvfb
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("Blender under Xvfb did not finish within %d s (a hang)" % timeout)
    proc = subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)
    with open(os.path.join(out, "blender.log"), "w") as f:
        f.write(proc.stdout + proc.stderr)
    path = os.path.join(out, result_name)
    if not os.path.exists(path):
        if "xvfb-run: error" in proc.stderr or "cannot open display" in (proc.stdout + proc.stderr):
            pytest.skip("no X server could start: %s" % proc.stderr[-300:])
        pytest.fail("the viewport tour wrote no result (rc %d, a crash?): %s" % (proc.returncode,
                                                                                  proc.stderr[-2000:]))
    print("screenshots and log in", out, file=sys.stderr)
    with open(path) as f:
        result = json.load(f)
    result["returncode"] = proc.returncode
    result["log"] = proc.stdout + proc.stderr
    return result


@pytest.fixture(scope="module")
def tour(tmp_path_factory):
    return _run_tour(tmp_path_factory, "viewport_tour.py", OUT, "tour.json", 180)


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


def test_switching_engine_stops_the_render(tour):
    step = tour["steps"]["eevee"]
    assert step["engine"] == "BLENDER_EEVEE"
    assert step["threads"] == [], step  # stopped (native threads joined) when the viewport engine was freed; no Python thread
    assert step["counts"]["started"] == step["counts"]["ended"] > 0, step


def test_blender_quits(tour):
    assert tour["returncode"] == 0, tour["log"][-2000:]


# ---------------------------------------------------------------------------------------------------------
# viewport_checks_tour.py: transform edits, the render border against F12, the edit storm
# ---------------------------------------------------------------------------------------------------------

CHECKS_OUT = os.path.join(lib.ROOT, "build", "viewport_checks")


@pytest.fixture(scope="module")
def checks(tmp_path_factory):
    return _run_tour(tmp_path_factory, "viewport_checks_tour.py", CHECKS_OUT, "checks.json", 900, python_debug=True)


def test_checks_no_errors(checks):
    assert not checks["errors"], checks["errors"]
    assert "Traceback" not in checks["log"], checks["log"][-3000:]
    assert "did not stop" not in checks["log"], checks["log"][-3000:]
    assert checks["returncode"] == 0, checks["log"][-2000:]


def test_transform_edit_restarts_within_one_redraw_without_an_export(checks):
    before, after = checks["before_move"], checks["after_move"]
    assert len(before) == len(after) == 1, (before, after)
    assert after[0]["thread"] != before[0]["thread"], (before, after)  # restarted by the one redraw
    assert after[0]["syncs"] == before[0]["syncs"], (before, after)  # no export of the scene
    assert after[0]["edits"]["transform"] == before[0]["edits"]["transform"] + 1, (before, after)
    assert after[0]["last_sync"] == "transform", after
    build = checks["after_move_build"][0]
    assert build["error"] is None and build["built"] == build["prototypes"] >= 2, build  # prototypes kept


def _png(path):
    """float RGB [H, W, 3] (0..1) of a PNG, via ImageMagick (PPM)."""
    import numpy as np
    out = subprocess.run(["convert", path, "-depth", "8", "ppm:-"], capture_output=True, check=True).stdout
    parts = out.split(maxsplit=4)
    w, h = int(parts[1]), int(parts[2])
    return np.frombuffer(parts[4][:w * h * 3], np.uint8).reshape(h, w, 3) / 255.0


def _cells(img, n=(8, 6)):
    """Mean colour of n[0] x n[1] cells."""
    import numpy as np
    h, w = img.shape[:2]
    ys = np.linspace(0, h, n[1] + 1).astype(int)
    xs = np.linspace(0, w, n[0] + 1).astype(int)
    return np.array([[img[ys[j]:ys[j + 1], xs[i]:xs[i + 1]].reshape(-1, 3).mean(0) for i in range(n[0])]
                     for j in range(n[1])])


def test_render_border_matches_f12(checks):
    """The viewport's image over the border rectangle against an F12 render with the same border: 8 x 6 cell
    means within 0.06 (0..1 display values; both 64 samples, Standard view transform), and nothing drawn
    outside the border."""
    import numpy as np
    rect = checks["border_rect"][0]
    assert rect is not None, checks["border_rect"]
    reg = checks["region"]
    assert rect[2] < reg["w"] and rect[3] < reg["h"], (rect, reg)
    shot = _png(checks["border_screenshot"])
    x0 = reg["x"] + rect[0]
    y0 = reg["win_h"] - (reg["y"] + rect[1] + rect[3])  # screenshot rows top-down
    view = shot[y0 + 2:y0 + rect[3] - 2, x0 + 2:x0 + rect[2] - 2]
    f12 = _png(checks["border_f12"])
    H, W = f12.shape[:2]
    bx0, by0, bx1, by1 = 0.3, 0.2, 0.75, 0.7
    crop = f12[int(round((1 - by1) * H)) + 1:int(round((1 - by0) * H)) - 1,
               int(round(bx0 * W)) + 1:int(round(bx1 * W)) - 1]
    a, b = _cells(view), _cells(crop)
    diff = np.abs(a - b)
    print("border: viewport vs F12 cell means, max |diff| %.3f, mean %.3f" % (diff.max(), diff.mean()))
    assert diff.max() < 0.06 and diff.mean() < 0.025, (a.round(3).tolist(), b.round(3).tolist())


def test_edit_storm_no_crash_memory_back(checks):
    storm = checks["storm"]
    print("storm: %s; RSS before %.0f MB, peak %.0f MB, after closing the file %.0f MB; states at the end %s"
          % (storm["kinds"], storm["rss_before_mb"], storm["rss_peak_mb"], storm["rss_after_mb"],
             storm["states_at_end"]))
    assert sum(storm["kinds"].values()) == 200, storm["kinds"]
    assert all(s["error"] is None for s in storm["states_at_end"]), storm["states_at_end"]
    assert storm["render_threads"] == [], storm
    assert storm["counts"]["started"] == storm["counts"]["ended"], storm
    assert storm["rss_after_mb"] <= 1.05 * storm["rss_before_mb"], storm


def test_storm_runs_with_viewport_denoise(checks):
    """The storm's scene has Viewport Denoise on: OIDN ran on the session's thread before the storm, and
    every restart of the storm stopped a session that may have been in OIDN."""
    before = checks["storm"]["denoised_before"]
    print("storm: the first denoised image %.1f s after the scene was built; before the storm %s"
          % (checks["storm"]["denoise_wait_seconds"], before))
    assert len(before) == 1 and before[0]["denoise_error"] is None, before
    assert before[0]["denoised"] >= 1, before
