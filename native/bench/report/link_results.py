"""Keep two sections of native/bench/RESULTS.md up to date (the other sections are left as they are):
"## Speed against error", which links the reports (and the full run's bench_accel tables), and "## The paper's Tables 2 and 3 on our scenes",
which quotes the tables of the full run's bench_accel --paper output (the quick run's if there is no full one)."""
import os
import re

import paper_tables

HEADING = "## Speed against error"
PAPER_HEADING = "## The paper's Tables 2 and 3 on our scenes"


def section(bench_dir):
    lines = [HEADING, "", "Written by `./dev bench` (full) and `./dev bench quick`; tables, answers and plots:", ""]
    for mode in ("full", "quick"):
        path = os.path.join(bench_dir, "report", "REPORT_%s.md" % mode)
        if os.path.exists(path):
            with open(path) as f:
                stamp = next((l[2:].strip() for l in f if l.startswith("- Date:")), "")
            lines.append("- [%s run](report/REPORT_%s.md) (%s)" % (mode, mode, stamp))
    if os.path.exists(os.path.join(bench_dir, "report", "accel_full.md")):
        lines.append("- [acceleration-structure tables of the full run](report/accel_full.md) (`bench_accel --rays "
                     "100000 --runs 5 --markdown`: every bench scene, stbvh w4/w8, per_segment and Embree 3 side by side)")
    return "\n".join(lines) + "\n"


def paper_section(bench_dir):
    for mode in ("full", "quick"):
        command, output = paper_tables.load(os.path.join(bench_dir, "report", "paper_%s.txt" % mode))
        if output:
            break
    if not output:
        return None
    lines = [PAPER_HEADING, "", "Written by `./dev bench%s` (issue 9): `%s`; whole output in "
             "[report/paper_%s.txt](report/paper_%s.txt). Scenes in `paper_scenes.h`. Shared, loaded machine:" % (
                 "" if mode == "full" else " quick", command, mode, mode), "", "```"]
    lines += paper_tables.header_lines(output) + ["```", ""] + ["- %s" % l for l in paper_tables.scene_lines(output)]
    lines += ["", paper_tables.tables(output)]
    return "\n".join(lines) + "\n"


def replace_section(text, heading, new):
    pattern = re.compile(r"^%s\n.*?(?=^## |\Z)" % re.escape(heading), re.S | re.M)
    if pattern.search(text):
        return pattern.sub(lambda _: new + "\n", text, count=1)
    return text.rstrip("\n") + "\n\n" + new


def update(results_md):
    with open(results_md) as f:
        text = f.read()
    bench_dir = os.path.dirname(results_md)
    text = replace_section(text, HEADING, section(bench_dir))
    paper = paper_section(bench_dir)
    if paper:
        text = replace_section(text, PAPER_HEADING, paper)
    with open(results_md, "w") as f:
        f.write(text)
