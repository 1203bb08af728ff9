"""The speed-against-error report's arithmetic (native/bench/report): masks, errors, read-offs."""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "native", "bench", "report"))
import analysis  # noqa: E402
import link_results  # noqa: E402
import metrics  # noqa: E402
import paper_tables  # noqa: E402
import report_md  # noqa: E402
from modes import cycles_steps_count  # noqa: E402


def test_blur_mask_marks_only_changed_pixels():
    ref = np.full((4, 5, 4), 0.5, np.float32)
    nomb = ref.copy()
    nomb[1, 2, 0] = 0.9
    nomb[3, 4, 2] = 0.5 + 0.001  # below 2% of the mean
    mask = metrics.blur_mask(ref, nomb)
    assert mask.sum() == 1 and mask[1, 2]


def test_relative_rmse_over_mask_and_frame():
    ref = np.ones((2, 2, 4), np.float32)
    img = ref.copy()
    img[0, 0, :3] = 1.3
    mask = np.zeros((2, 2), bool)
    mask[0, 0] = True
    assert metrics.relative_rmse(img, ref, mask) == pytest.approx(0.3, rel=1e-6)
    assert metrics.relative_rmse(img, ref) == pytest.approx(0.3 / 2, rel=1e-6)
    assert np.isnan(metrics.relative_rmse(img, ref, np.zeros((2, 2), bool)))


def test_time_to_error_interpolates_in_log_log():
    pts = [(1.0, 0.1), (4.0, 0.05), (16.0, 0.025)]   # error ~ 1/sqrt(t)
    assert analysis.time_to_error(pts, 0.05 / np.sqrt(2)) == pytest.approx(8.0, rel=1e-9)
    assert analysis.time_to_error(pts, 0.01) is None
    assert analysis.time_to_error(pts, 0.2) == 1.0


def rows(errs):
    return [{"method": "fixed", "steps": n, "motion": {"blur": e}, "name": "fixed_%d" % n} for n, e in errs]


def test_steps_for_and_auto_match_pick_the_cheapest():
    r = rows([(2, 0.2), (3, 0.05), (5, 0.008), (9, 0.002)])
    assert analysis.steps_for(r) == 5
    assert analysis.steps_for(r, limit=0.001) is None
    auto = {"method": "auto", "steps": 7, "motion": {"blur": 0.01}, "name": "auto_0.01"}
    [(a, f)] = analysis.auto_against_fixed(r + [auto])
    assert a is auto and f["steps"] == 5


def test_cycles_motion_steps_count():
    assert [cycles_steps_count(k) for k in (1, 2, 3, 7)] == [3, 5, 9, 129]


def test_link_section_is_replaced_not_duplicated(tmp_path):
    md = tmp_path / "RESULTS.md"
    md.write_text("# Benchmark results\n\n## Acceleration structure\n\nA\n\n## Renderer\n\nB\n")
    link_results.update(str(md))
    link_results.update(str(md))
    text = md.read_text()
    assert text.count(link_results.HEADING) == 1
    assert "## Acceleration structure\n\nA" in text and "## Renderer\n\nB" in text


PAPER_OUTPUT = """bench_accel: AMD EPYC, 2 hardware threads, Embree 3.13.5, 1000 rays per scene
stbvh/per_segment BuildConfig: defaults
load average at start: 9.0 8.0 7.0 1/2 3

== paper_crowd: 310 galloping copies
   310 geometries
| method | build s |
| embree3 | 1.0 |
load average at end: 5.0 4.0 3.0 1/2 3

== paper tables (Woop et al. 2017, Tables 2 and 3) on our scenes

| scene | BVH | MB |
| paper_crowd | Embree 3 | 0.71x |

== summary: stbvh w8 ratios (medians of 5 runs)
"""


def test_paper_tables_are_cut_from_the_tool_output():
    assert paper_tables.tables(PAPER_OUTPUT).startswith("| scene | BVH | MB |")
    assert "paper_crowd | Embree 3 | 0.71x" in paper_tables.tables(PAPER_OUTPUT)
    assert paper_tables.scene_lines(PAPER_OUTPUT) == ["paper_crowd: 310 galloping copies"]
    head = paper_tables.header_lines(PAPER_OUTPUT)
    assert head[0].startswith("bench_accel: AMD EPYC") and head[-1].startswith("load average at end")
    assert "summary" not in paper_tables.tables(PAPER_OUTPUT)
    assert paper_tables.tables("no tables here") == ""


def test_paper_output_round_trips_and_lands_in_results_once(tmp_path):
    (tmp_path / "report").mkdir()
    paper_tables.save(str(tmp_path / "report" / "paper_quick.txt"), "bench_accel --paper", PAPER_OUTPUT)
    assert paper_tables.load(str(tmp_path / "report" / "paper_quick.txt")) == ("bench_accel --paper", PAPER_OUTPUT)
    assert paper_tables.load(str(tmp_path / "report" / "paper_full.txt")) == (None, None)
    md = tmp_path / "RESULTS.md"
    md.write_text("# Benchmark results\n\n## Renderer\n\nB\n")
    link_results.update(str(md))
    link_results.update(str(md))
    text = md.read_text()
    assert text.count(link_results.PAPER_HEADING) == 1 and text.count("paper_crowd | Embree 3") == 1
    assert "## Renderer\n\nB" in text and "`./dev bench quick`" in text


def test_report_says_why_the_paper_tables_are_missing():
    lines = report_md.paper_section({"command": None, "output": None, "note": "skipped (--no-paper)"})
    assert lines[-1] == "Not in this run: skipped (--no-paper)."
    lines = report_md.paper_section({"command": "bench_accel --paper", "output": PAPER_OUTPUT, "mode": "quick"})
    assert any("paper_quick.txt" in l for l in lines) and "paper_crowd | Embree 3 | 0.71x" in lines[-1]
