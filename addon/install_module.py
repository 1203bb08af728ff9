#!/usr/bin/env python3
"""Copy the built ``stbvh`` package into the add-on, making addon/stbvh_render self-contained.

    python3 addon/install_module.py [BUILD_DIR]            # default: build
    python3 addon/install_module.py BUILD_DIR --zip out.zip  # also write the installable zip

Copies BUILD_DIR/python/stbvh (the Python files and the compiled _native
module) to addon/stbvh_render/stbvh, and BUILD_DIR/python/pydeps (PyPI's pyoidn
with the OpenImageDenoise library, and cffi: ``make pydeps``) to
addon/stbvh_render/pydeps, where stbvh.denoise looks for it (both git-ignored),
replacing older copies. Without a pydeps folder the add-on still works, with
Render > Denoise reporting that OpenImageDenoise is not installed.
With --zip, writes a zip with stbvh_render/ at its root (Preferences ->
Add-ons -> Install).
"""
import argparse
import os
import shutil
import sys
import zipfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PACKAGE = os.path.join(HERE, "stbvh_render")


def remove(dst):
    """Remove a file, link or folder if it exists."""
    if os.path.islink(dst) or os.path.isfile(dst):
        os.remove(dst)
    elif os.path.isdir(dst):
        shutil.rmtree(dst)


def copy_tree(src, dst):
    """Replace dst with a copy of src (links followed, Python caches left out)."""
    remove(dst)
    shutil.copytree(src, dst, symlinks=False, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    print("install_module: %s -> %s" % (src, dst))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("build", nargs="?", default=os.path.join(ROOT, "build"))
    ap.add_argument("--zip", help="also write the add-on zip here")
    args = ap.parse_args(argv)
    src = os.path.join(os.path.abspath(args.build), "python", "stbvh")
    if not os.path.isdir(src):
        print("install_module: %s not found (build first)" % src, file=sys.stderr)
        return 1
    if not any(f.startswith("_native") for f in os.listdir(src)):
        print("install_module: no compiled _native module in %s" % src, file=sys.stderr)
        return 1
    copy_tree(src, os.path.join(PACKAGE, "stbvh"))
    pydeps = os.path.join(os.path.abspath(args.build), "python", "pydeps")
    if os.path.isdir(pydeps):
        copy_tree(pydeps, os.path.join(PACKAGE, "pydeps"))
    else:
        remove(os.path.join(PACKAGE, "pydeps"))
        print("install_module: no %s (make pydeps): the add-on will not denoise" % pydeps, file=sys.stderr)
    if args.zip:
        out = os.path.abspath(args.zip)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            for base, dirs, files in os.walk(PACKAGE):
                dirs[:] = [d for d in dirs if d != "__pycache__"]
                for f in files:
                    if f.endswith(".pyc"):
                        continue
                    full = os.path.join(base, f)
                    z.write(full, os.path.relpath(full, HERE))
        print("install_module: wrote %s" % out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
