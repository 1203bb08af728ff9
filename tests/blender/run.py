#!/usr/bin/env python3
"""Run the pytest files of tests/blender inside Blender.

    /usr/bin/python3 tests/blender/run.py [pytest args]      e.g.  -q   or  -q -k cycles
    build/venv-bpy45/bin/python tests/blender/run.py [pytest args]   the same inside bpy 4.5 (PyPI's Blender module)

The first form launches

    blender -b --factory-startup -noaudio --python-exit-code 1 --python tests/blender/run.py -- [pytest args]

and, inside Blender, this same file puts the stbvh package on sys.path and calls pytest.main.
Blender ignores PYTHONPATH, so the inner part adds, in this order: the entries of STBVH_PYTHONPATH
(os.pathsep-separated), the entries of PYTHONPATH (the Makefile exports <repo>/build/python there),
and <repo>/build/python. Without path arguments pytest runs the whole tests/blender directory.
The exit code is pytest's; "no tests collected" (5) counts as failure. Environment: BLENDER
(executable, default `blender` on PATH, then /usr/bin/blender). The second form is already inside Blender
(an interpreter that imports `bpy`: tests/blender/bpy_venv.sh makes one) and runs pytest in this process.
"""

import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))


def _python_paths():
    paths = []
    for var in ("STBVH_PYTHONPATH", "PYTHONPATH"):
        paths += [p for p in os.environ.get(var, "").split(os.pathsep) if p]
    paths.append(os.path.join(REPO, "build", "python"))
    out = []
    for p in paths:
        p = os.path.abspath(p)
        if p not in out:
            out.append(p)
    return out


def _has_path_arg(args):
    return any(not a.startswith("-") and os.path.exists(a.split("::")[0]) for a in args)


def inner(args):
    """Inside Blender: set sys.path, run pytest, exit with its code."""
    for p in reversed(_python_paths()):  # first entry ends up first (Blender may already list some)
        while p in sys.path:
            sys.path.remove(p)
        sys.path.insert(0, p)
    if HERE not in sys.path:
        sys.path.insert(0, HERE)
    import bpy
    import pytest

    if not _has_path_arg(args):
        args = list(args) + [HERE]
    args = ["-p", "no:cacheprovider", "--rootdir", HERE] + list(args)
    code = int(pytest.main(args))
    if code == 5:
        print("tests/blender/run.py: no tests collected: counted as a failure", file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    if not bpy.app.binary_path:
        # PyPI's bpy module (4.5) hangs in its exit handlers (a static GlobalState's destructor waits on its
        # own delayed-close thread), so the process leaves without them.
        os._exit(code)
    sys.exit(code)


def outer(args):
    blender = os.environ.get("BLENDER") or shutil.which("blender") or "/usr/bin/blender"
    cmd = [blender, "-b", "--factory-startup", "-noaudio", "--python-exit-code", "1",
           "--python", os.path.abspath(__file__), "--"] + list(args)
    try:
        return subprocess.call(cmd, cwd=REPO)
    except OSError as e:
        print(f"tests/blender/run.py: cannot start Blender ({blender}): {e}", file=sys.stderr)
        return 2


def _in_blender():
    try:
        import bpy  # noqa: F401
    except ImportError:
        return False
    return True


if __name__ == "__main__":
    if _in_blender():
        # Blender's executable passes our arguments after "--"; the bpy module's interpreter passes them as usual.
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
        inner(argv)
    else:
        sys.exit(outer(sys.argv[1:]))
