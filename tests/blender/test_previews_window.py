"""Material, world and light previews rendered by STBVH in a real Blender window under Xvfb.

Starts `xvfb-run blender` (not -b) on the default scene with tests/blender/preview_tour.py, which opens the
Material tab with its Preview panel, renders the icon previews, turns the material from red to green and does
the icons again, and writes previews.json, the icon pixels (.npy) and screenshots to build/previews_window/ (the
path is printed). Skipped when xvfb-run, xauth or ImageMagick's `import` is missing.
"""

import json
import os
import shutil
import subprocess
import sys

import bpy
import numpy as np
import pytest

import addon_testlib as lib

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(lib.ROOT, "build", "previews_window")


def _blender():
    return os.environ.get("BLENDER") or shutil.which("blender") or "/usr/bin/blender"


@pytest.fixture(scope="module")
def tour(tmp_path_factory):
    for tool in ("xvfb-run", "xauth", "import"):
        if shutil.which(tool) is None:
            pytest.skip("%s is not installed (Debian packages xvfb, xauth, imagemagick)" % tool)
    work = tmp_path_factory.mktemp("previews")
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
           str(start), "--python", os.path.join(HERE, "preview_tour.py"), "--", OUT]
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired:
        pytest.fail("Blender under Xvfb did not finish within 240 s")
    with open(os.path.join(OUT, "blender.log"), "w") as f:
        f.write(proc.stdout + proc.stderr)
    path = os.path.join(OUT, "previews.json")
    if not os.path.exists(path):
        if "xvfb-run: error" in proc.stderr or "cannot open display" in (proc.stdout + proc.stderr):
            pytest.skip("no X server could start: %s" % proc.stderr[-300:])
        pytest.fail("the preview tour wrote no result (rc %d): %s" % (proc.returncode, proc.stderr[-2000:]))
    print("screenshots and log in", OUT, file=sys.stderr)
    with open(path) as f:
        return json.load(f)


def test_no_errors(tour):
    assert not tour["errors"], tour["errors"]


def test_previews_are_stbvh_preview_renders(tour):
    previews = [r for r in tour["renders"] if r["preview"]]
    print("\npreview renders: %d, %s" % (len(previews), [(r["size"], round(r["seconds"], 2)) for r in previews]),
          file=sys.stderr)
    assert previews, tour["renders"]
    for r in previews:
        assert r["status"] == "finished", r
        assert r["samples"] == 16, r
        assert max(r["size"]) <= 512, r  # the preview's own small size, not the scene's 1920x1080


def _load(name):
    return np.load(os.path.join(OUT, name + ".npy"))


def test_material_icon_shows_the_base_colour(tour):
    red, green = _load("material_red"), _load("material_green")
    assert red.shape[0] >= 32 and red.shape == green.shape, (red.shape, green.shape)
    for px in (red, green):
        assert px[..., :3].std() > 0.02, "flat preview"
        assert px[..., 3].max() > 0.5, "empty preview"
    r, g = red[..., :3].mean(axis=(0, 1)), green[..., :3].mean(axis=(0, 1))
    print("\nmaterial icon mean RGB: red %s, green %s" % (np.round(r, 3), np.round(g, 3)), file=sys.stderr)
    assert r[0] > r[1] + 0.05 and r[0] > r[2] + 0.05, r
    assert g[1] > g[0] + 0.05 and g[1] > g[2] + 0.05, g


def test_world_and_light_icons_are_not_blank(tour):
    for name in ("world_red", "pointlight_red"):
        px = _load(name)
        assert px.size and px[..., :3].max() > 0.02, (name, px.shape)
    ours, cycles = {}, {}
    for name in ("material_red", "world_red", "pointlight_red"):
        ours[name] = _load(name)[..., :3].mean(axis=(0, 1))
        cycles[name] = _load(name.replace("_red", "_cycles"))[..., :3].mean(axis=(0, 1))
    print("\nicon mean RGB (display), STBVH then Cycles:", {k: (np.round(ours[k], 3).tolist(),
                                                                np.round(cycles[k], 3).tolist()) for k in ours},
          file=sys.stderr)
    for name in ("world_red", "pointlight_red"):  # Cycles' own previews of the same data-blocks
        assert np.abs(ours[name] - cycles[name]).max() < 0.1, (name, ours[name], cycles[name])


def _screenshot_area(name, tour):
    img = bpy.data.images.load(os.path.join(OUT, name + ".png"), check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        px = px.reshape(h, w, 4)[..., :3]  # rows bottom-up, as Blender's area coordinates
    finally:
        bpy.data.images.remove(img)
    x, y, aw, ah = tour["tab"]["area"]
    return px[y:y + ah, x:x + aw]


def _count(px, channel):
    others = [c for c in range(3) if c != channel]
    return int(((px[..., channel] > 0.25) & (px[..., channel] > 2.0 * px[..., others[0]])
                & (px[..., channel] > 2.0 * px[..., others[1]])).sum())


def test_material_tab_preview_is_rendered_red(tour):
    """The Material tab's Preview panel shows the red sphere (the icons check the change to green)."""
    red = _screenshot_area("material_red", tour)
    counts = {"red": _count(red, 0), "green": _count(red, 1)}
    print("\nMaterial tab pixels:", counts, file=sys.stderr)
    # the preview sphere is thousands of pixels; the Base Color swatch of the Surface panel is a few hundred
    assert counts["red"] > 3000 and counts["green"] < 1000, counts


def test_the_ui_keeps_drawing_while_a_preview_renders(tour):
    busy, idle = tour["redraw_ms"], tour["idle_redraw_ms"]
    print("\nwindow redraws while the preview job renders %s ms, idle %s ms" % (busy, idle), file=sys.stderr)
    # Xvfb draws in software (about a second a redraw on a loaded machine): the job may slow a redraw down,
    # not hold it for the whole render (the median: the first redraw also opens the tab and starts the job)
    assert busy and float(np.median(busy)) < 2.0 * max(idle) + 500.0, (busy, idle)
