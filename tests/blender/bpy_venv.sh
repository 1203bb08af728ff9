#!/usr/bin/env bash
# Make (once) a virtual environment of Debian's Python 3.11 holding the official Blender as a module (PyPI `bpy`).
#
#     tests/blender/bpy_venv.sh 4.5 build/venv-bpy45      # bpy 4.5.x LTS (Cycles 4.5), numpy < 2, pytest
#
# The venv is made from /usr/bin/python3, the interpreter the native module is built for, so the same
# build/python/stbvh imports in Debian's Blender 3.4 and in bpy. A stamp file records what was installed; a second
# call with the same version does nothing. Prints the venv's python on its last line.
set -euo pipefail
version=${1:?usage: bpy_venv.sh VERSION DIR}
dir=${2:?usage: bpy_venv.sh VERSION DIR}
stamp="$dir/.stbvh-bpy-$version"
if [ ! -e "$stamp" ]; then
  rm -rf "$dir"
  /usr/bin/python3 -m venv "$dir"
  "$dir/bin/pip" install -q --disable-pip-version-check "bpy==$version.*" "numpy<2" pytest
  "$dir/bin/python" -c "import bpy; assert bpy.app.version_string.startswith('$version'), bpy.app.version_string"
  touch "$stamp"
fi
echo "$dir/bin/python"
