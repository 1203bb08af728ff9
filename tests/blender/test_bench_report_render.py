"""The speed-against-error report's Blender side (native/bench/report/render_configs.py) on a tiny
scene: one job each for fixed steps, Auto and Cycles, rendered through the add-on and Cycles."""
import json
import math
import os
import sys

import numpy as np

import addon_testlib as lib

sys.path.insert(0, os.path.join(lib.ROOT, "native", "bench", "report"))
import render_configs  # noqa: E402


def spinning_bar_scene():
    sc = lib.fresh_scene(res=(24, 16))
    lib.add_camera(sc, location=(0, -6, 0))
    bar = lib.add_cube(sc, "Bar")
    bar.scale = (2.0, 0.2, 0.2)
    lib.key_linear(bar, "rotation_euler", [(1, 0.0), (2, math.pi / 2)], index=1)
    sc.frame_set(1)
    return sc


def test_jobs_render_with_their_settings_and_figures(tmp_path):
    sc = spinning_bar_scene()
    saved = render_configs.snapshot(sc)
    jobs = [dict(name="fixed_2", engine="STBVH", samples=2, steps=2),
            dict(name="fixed_9", engine="STBVH", samples=2, steps=9),
            dict(name="auto", engine="STBVH", samples=2, auto=0.001),
            dict(name="auto_baked", engine="STBVH", samples=2, auto=0.001, bake=True),
            dict(name="baked_2", engine="STBVH", samples=2, steps=2, bake=True),
            dict(name="cycles", engine="CYCLES", samples=2, cycles_steps=2)]
    recs = {j["name"]: render_configs.render(sc, j, str(tmp_path), saved) for j in jobs}
    for n, rec in recs.items():
        img = np.load(tmp_path / (n + ".npy"))
        assert img.shape == (16, 24, 4) and np.isfinite(img).all()
        assert rec["wall_seconds"] > 0
        assert json.loads((tmp_path / (n + ".json")).read_text())["job"]["name"] == n
    assert recs["fixed_2"]["steps"]["Bar"] == 2 and recs["fixed_9"]["steps"]["Bar"] == 9
    assert recs["fixed_9"]["bvh_bytes"] > recs["fixed_2"]["bvh_bytes"] > 0
    assert recs["auto"]["steps"]["Bar"] == 2         # a constant spin: two slerped samples are the arc
    assert recs["auto_baked"]["steps"]["Bar"] > 2    # baked, a quarter turn per frame is not linear
    assert "bvh_bytes" not in recs["cycles"]
    # the rigid bar is an instance with 2 transform samples, or (bake) 2 vertex steps baked in world space
    assert recs["fixed_2"]["instances"] == 1 and recs["baked_2"]["instances"] == 0
    assert recs["baked_2"]["steps"]["Bar"] == 2
    # the jobs do not leak into the scene: the bar's own settings are restored before each job
    render_configs.restore(sc, saved)
    assert sc.objects["Bar"].stbvh.steps_mode == saved["Bar"][0]
