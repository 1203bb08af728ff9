"""Keep a "## Speed against error" section in native/bench/RESULTS.md that links the reports (the other
sections are left as they are)."""
import os
import re

HEADING = "## Speed against error"


def section(bench_dir):
    lines = [HEADING, "", "Written by `./dev bench` (full) and `./dev bench quick`; tables, answers and plots:", ""]
    for mode in ("full", "quick"):
        path = os.path.join(bench_dir, "report", "REPORT_%s.md" % mode)
        if os.path.exists(path):
            with open(path) as f:
                stamp = next((l[2:].strip() for l in f if l.startswith("- Date:")), "")
            lines.append("- [%s run](report/REPORT_%s.md) (%s)" % (mode, mode, stamp))
    return "\n".join(lines) + "\n"


def update(results_md):
    with open(results_md) as f:
        text = f.read()
    new = section(os.path.dirname(results_md))
    pattern = re.compile(r"^%s\n.*?(?=^## |\Z)" % re.escape(HEADING), re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _: new + "\n", text, count=1)
    else:
        text = text.rstrip("\n") + "\n\n" + new
    with open(results_md, "w") as f:
        f.write(text)
