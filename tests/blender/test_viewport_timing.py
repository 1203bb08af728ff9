"""The Rendered viewport's timings against Cycles' (issue 20's measurements), in real Blender windows under
Xvfb: viewport_edit_tour.py on a 138k-triangle scene of 277 objects, for STBVH (edits that cost what they
change), STBVH with ``viewport.FAST_EDITS = False`` (every edit a full sync: the "before") and Cycles (CPU).
Prints the table. Minutes of CPU: runs only with STBVH_VIEWPORT_TIMING=1.

    STBVH_VIEWPORT_TIMING=1 python3 tests/blender/run.py -q -s tests/blender/test_viewport_timing.py
"""

import os

import pytest

import addon_testlib as lib
from test_viewport_window import _run_tour

OUT = os.path.join(lib.ROOT, "build", "viewport_timing")
pytestmark = pytest.mark.skipif(os.environ.get("STBVH_VIEWPORT_TIMING") != "1",
                                reason="minutes of CPU: set STBVH_VIEWPORT_TIMING=1")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for engine, extra in (("STBVH", []), ("STBVH", ["slow"]), ("CYCLES", [])):
        tag = engine.lower() + ("_slow" if extra else "")
        out[tag] = _run_tour(tmp_path_factory, "viewport_edit_tour.py", os.path.join(OUT, tag),
                             "edit_tour_%s.json" % tag, 900, args=[engine] + extra)
    return out


def test_timings(runs):
    print("\n%-12s %12s %14s %12s %12s %12s" % ("", "first image", "viewport spp/s", "transform", "material",
                                                "idle RSS MB"))
    for tag, r in runs.items():
        ev = r["events"]
        cell = lambda k: "%.2f s" % ev[k]["seconds"] if k in ev else "-"  # noqa: E731
        rate = "-"
        if "settled" in ev and "first_image" in ev and ev["settled"]["seconds"] > ev["first_image"]["seconds"]:
            rate = "%.1f" % (r["view_samples"] / (ev["settled"]["seconds"] - ev["first_image"]["seconds"]))
        print("%-12s %12s %14s %12s %12s %12.0f" % (tag, cell("first_image"), rate, cell("transform"),
                                                    cell("material"), r.get("rss_rendered_mb") or 0))
    for tag, r in runs.items():
        assert not r["errors"], (tag, r["errors"])
        assert not r["pending"], (tag, r["pending"])
    fast = runs["stbvh"]["state_after_material"][0]
    assert fast["syncs"] == 1 and fast["edits"]["transform"] == 1 and fast["edits"]["materials"] == 1, fast
    slow = runs["stbvh_slow"]["state_after_material"][0]
    assert slow["syncs"] == 3, slow
