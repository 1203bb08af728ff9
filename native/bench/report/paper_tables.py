"""The paper's Tables 2 and 3 on our scenes: run ``bench_accel --paper`` (native/bench/paper_scenes.h) and
keep its output; the report and RESULTS.md quote the part from its ``== paper tables`` line on.

    /usr/bin/python3 native/bench/report/paper_tables.py [--mode quick|full]

runs it alone (with the mode's rays and runs) and saves paper_<mode>.txt, which
``run_report.py --reuse-paper`` then quotes.
"""
import argparse
import os
import subprocess
import sys

MARK = "== paper tables"


def bench_accel(root):
    return os.path.join(root, "build", "native", "bench", "bench_accel")


def run(root, settings, model):
    """(command line, whole output) of bench_accel --paper, or (command line, None) if it is not built.
    A failing run raises SystemExit with its output."""
    exe = bench_accel(root)
    cmd = [exe, "--paper", "--markdown", "--no-all-threads", "--rays", str(settings["rays"]),
           "--runs", str(settings["runs"]), "--repeat", str(settings["repeat"]), "--gltf", model]
    shown = " ".join([os.path.relpath(exe, root)] + cmd[1:])
    if not os.path.exists(exe):
        return shown, None
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=root)
    if p.returncode != 0:
        raise SystemExit("failed (%d): %s\n%s%s" % (p.returncode, shown, p.stdout[-3000:], p.stderr[-3000:]))
    return shown, p.stdout


def header_lines(output):
    """The tool's first lines (CPU, Embree, rays, load average at start) and its load average at the end."""
    lines = output.splitlines()
    head = [l for l in lines[:4] if l.strip()]
    end = [l for l in lines if l.startswith("load average at end")]
    return head + end


def tables(output):
    """The markdown after the ``== paper tables`` line, up to the next ``== `` line."""
    at = output.find(MARK)
    if at < 0:
        return ""
    return output[at:].split("\n", 1)[1].split("\n== ", 1)[0].strip("\n")


def scene_lines(output):
    """The '== scene: description' lines, one per scene measured."""
    return [l[3:] for l in output.splitlines() if l.startswith("== ") and not l.startswith(MARK) and
            not l.startswith("== summary")]


def save(path, command, output):
    with open(path, "w") as f:
        f.write("$ %s\n%s" % (command, output))


def load(path):
    """(command, output) saved by ``save``, or (None, None)."""
    if not os.path.exists(path):
        return None, None
    with open(path) as f:
        first, rest = f.read().split("\n", 1)
    return first[2:], rest


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(os.path.dirname(os.path.dirname(here)))
    sys.path.insert(0, os.path.join(root, "blend_scenes"))
    import shared_scenes
    from modes import PAPER_TABLES
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=sorted(PAPER_TABLES), default="full")
    args = ap.parse_args()
    model = shared_scenes.model_path("Horse.glb")
    if not model:
        raise SystemExit("Horse.glb not in %s" % shared_scenes.scenes_dir())
    command, output = run(root, PAPER_TABLES[args.mode], model)
    if output is None:
        raise SystemExit("not built: %s" % command.split()[0])
    path = os.path.join(here, "paper_%s.txt" % args.mode)
    save(path, command, output)
    print("wrote %s" % path)


if __name__ == "__main__":
    main()
