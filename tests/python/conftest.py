"""Make the build tree's stbvh package importable (the Makefile also exports PYTHONPATH)."""

import os
import sys

_build = os.environ.get("STBVH_BUILD", os.path.join(os.path.dirname(__file__), "..", "..", "build"))
sys.path.insert(0, os.path.abspath(os.path.join(_build, "python")))
