"""Shared pytest setup of tests/blender (run inside Blender through tests/blender/run.py).

Generic on purpose: several test files of different areas live here. Outside Blender (plain
pytest) the directory is skipped instead of failing on `import bpy`.
"""

import os
import sys

try:
    import bpy  # noqa: F401
    IN_BLENDER = True
except ImportError:
    IN_BLENDER = False

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

if not IN_BLENDER:
    collect_ignore_glob = ["test_*.py"]


def pytest_report_header(config):
    if not IN_BLENDER:
        return "tests/blender: not inside Blender, skipped (use tests/blender/run.py)"
    import bpy
    try:
        import stbvh
        where = os.path.dirname(stbvh.__file__)
    except Exception as e:  # report, the tests themselves fail on it
        where = f"not importable ({e})"
    return f"blender {bpy.app.version_string}; stbvh from {where}"
