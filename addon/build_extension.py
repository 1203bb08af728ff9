#!/usr/bin/env python3
"""Write the Blender 4.2+ extension ``stbvh_render-<version>.zip`` (issue 19).

    python3 addon/build_extension.py [BUILD_DIR] [--out FILE]    # default: build-ext, <repo>/stbvh_render-<v>.zip

The zip holds, at its root:

* ``blender_manifest.toml`` (made here from the add-on's ``bl_info`` version and the fields below);
* the add-on's Python (addon/stbvh_render, without the ``stbvh/`` copy that install_module.py bundles for the
  legacy zip);
* ``wheels/stbvh-<version>-<python>-<abi>-<platform>.whl``: the ``stbvh`` package of BUILD_DIR/python/stbvh with its
  compiled modules, listed in the manifest's ``wheels``.

Why a wheel and not a loose package: Blender reads the wheel's tags, so an extension whose module was built for
Python 3.11 is refused with a message by a Blender that bundles another Python (5.1+: 3.13) instead of failing
with an ImportError at render time, and ``auditwheel show`` judges the very file that ships. The engine imports
``stbvh`` (engine.import_stbvh), which Blender puts in the extensions' site-packages; the legacy zip keeps the
bundled copy that the same function falls back to.

The wheel's platform tag is read off the modules themselves (elf_info): ``manylinux_2_<N>_x86_64`` with N the
highest GLIBC_2.N they import, when they need no library beyond glibc, libstdc++ and libgcc_s; otherwise
``linux_x86_64`` (a development build linked to Debian's libraries).
"""
import argparse
import ast
import base64
import glob
import hashlib
import io
import os
import re
import sys
import zipfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
ADDON = os.path.join(HERE, "stbvh_render")
sys.path.insert(0, HERE)
import elf_info  # noqa: E402

#: Blender versions whose bundled Python is 3.11 (the wheel's cp311): 4.2 LTS up to 5.0; 5.1 moved to 3.13.
BLENDER_MIN = "4.2.0"
BLENDER_MAX = "5.1.0"   # exclusive

MANIFEST_FIELDS = {
    "id": "stbvh_render",
    "name": "STBVH Render",
    "tagline": "Multi-segment motion blur path tracer on a spatial-temporal BVH",
    "maintainer": "STBVH project",
    "type": "add-on",
    "tags": ["Render"],
    "license": ["SPDX:GPL-3.0-or-later"],
    "platforms": ["linux-x64"],
}
#: What the add-on writes (material.ImageTable: packed and generated textures; operators: the Dump Scene file).
PERMISSIONS = {
    "files": "Writes temporary copies of packed textures and scene dumps",
}


def addon_version():
    """The add-on's version "x.y.z", read from ``bl_info`` in stbvh_render/__init__.py (without importing bpy)."""
    tree = ast.parse(open(os.path.join(ADDON, "__init__.py"), encoding="utf-8").read())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "bl_info" for t in node.targets):
            info = ast.literal_eval(node.value)
            return ".".join(str(v) for v in info["version"])
    raise ValueError("no bl_info in stbvh_render/__init__.py")


def _toml_value(v):
    if isinstance(v, str):
        return '"%s"' % v.replace("\\", "\\\\").replace('"', '\\"')
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(v)


def manifest_text(version, wheels):
    """blender_manifest.toml for this version and these wheel paths (relative to the zip root)."""
    fields = {"id": MANIFEST_FIELDS["id"], "version": version}
    fields.update(MANIFEST_FIELDS)
    fields.update(blender_version_min=BLENDER_MIN, blender_version_max=BLENDER_MAX, wheels=wheels)
    lines = ["# Made by addon/build_extension.py: edit it there.", 'schema_version = "1.0.0"']
    lines += ["%s = %s" % (k, _toml_value(v)) for k, v in fields.items()]
    lines += ["", "[permissions]"] + ["%s = %s" % (k, _toml_value(v)) for k, v in PERMISSIONS.items()]
    return "\n".join(lines) + "\n"


def _python_tag(so_files):
    tags = set()
    for f in so_files:
        m = re.search(r"\.cpython-(\d)(\d+)-", os.path.basename(f))
        if not m:
            raise ValueError("%s: not a CPython extension module name" % f)
        tags.add("cp%s%s" % m.groups())
    if len(tags) != 1:
        raise ValueError("modules built for several Pythons: %s" % sorted(tags))
    return tags.pop()


def platform_tag(so_files):
    """``manylinux_2_N_x86_64`` when the modules need only the system libraries, else ``linux_x86_64``."""
    for f in so_files:
        extra = set(elf_info.needed(f)) - elf_info.SYSTEM_LIBS
        if extra:
            return "linux_x86_64"
    major, minor = elf_info.glibc_floor(so_files)
    return "manylinux_%d_%d_x86_64" % (major, max(minor, 17))


def _record_hash(data):
    return "sha256=" + base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()


def build_wheel(package_dir, version, out_dir):
    """Write the ``stbvh`` wheel of ``package_dir`` (a built python/stbvh) into out_dir; returns its path."""
    py_files = sorted(glob.glob(os.path.join(package_dir, "*.py")))
    so_files = sorted(glob.glob(os.path.join(package_dir, "*.so")))
    if not any(os.path.basename(f).startswith("_native") for f in so_files):
        raise ValueError("no compiled _native module in %s (build first)" % package_dir)
    py = _python_tag(so_files)
    tag = "%s-%s-%s" % (py, py, platform_tag(so_files))
    name = "stbvh-%s-%s.whl" % (version, tag)
    dist_info = "stbvh-%s.dist-info" % version
    entries = [("stbvh/" + os.path.basename(f), open(f, "rb").read()) for f in py_files + so_files]
    entries.append((dist_info + "/METADATA", (
        "Metadata-Version: 2.1\nName: stbvh\nVersion: %s\n"
        "Summary: Spatial-temporal BVH and path tracer of the STBVH Blender add-on\n" % version).encode()))
    entries.append((dist_info + "/WHEEL", (
        "Wheel-Version: 1.0\nGenerator: stbvh addon/build_extension.py\nRoot-Is-Purelib: false\nTag: %s\n"
        % tag).encode()))
    record = io.StringIO()
    for path, data in entries:
        record.write("%s,%s,%d\n" % (path, _record_hash(data), len(data)))
    record.write("%s/RECORD,,\n" % dist_info)
    entries.append((dist_info + "/RECORD", record.getvalue().encode()))
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, name)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for arc, data in entries:
            info = zipfile.ZipInfo(arc, date_time=(2026, 1, 1, 0, 0, 0))
            info.external_attr = (0o755 if arc.endswith(".so") else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)
    return path


def addon_files():
    """(absolute path, path in the zip) of the add-on's Python files, without the legacy zip's bundled stbvh/."""
    out = []
    for base, dirs, files in os.walk(ADDON):
        dirs[:] = sorted(d for d in dirs if d not in ("__pycache__", "stbvh"))
        for f in sorted(files):
            if f.endswith(".py"):
                full = os.path.join(base, f)
                out.append((full, os.path.relpath(full, ADDON)))
    return out


def build_extension(build_dir, out=None, wheel_dir=None):
    """Write the extension zip for the module in BUILD_DIR/python/stbvh; returns (zip path, wheel path).
    The wheel is also left in wheel_dir (default BUILD_DIR/wheels)."""
    version = addon_version()
    package_dir = os.path.join(os.path.abspath(build_dir), "python", "stbvh")
    if not os.path.isdir(package_dir):
        raise ValueError("%s not found (build first)" % package_dir)
    wheel = build_wheel(package_dir, version, wheel_dir or os.path.join(os.path.abspath(build_dir), "wheels"))
    wheel_arc = "wheels/" + os.path.basename(wheel)
    out = os.path.abspath(out or os.path.join(ROOT, "stbvh_render-%s.zip" % version))
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("blender_manifest.toml", manifest_text(version, ["./" + wheel_arc]))
        for full, arc in addon_files():
            z.write(full, arc)
        z.write(wheel, wheel_arc)
    return out, wheel


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("build", nargs="?", default=os.path.join(ROOT, "build-ext"))
    ap.add_argument("--out", help="the zip to write (default <repo>/stbvh_render-<version>.zip)")
    args = ap.parse_args(argv)
    try:
        out, wheel = build_extension(args.build, args.out)
    except ValueError as e:
        print("build_extension: %s" % e, file=sys.stderr)
        return 1
    print("build_extension: wrote %s (%d bytes) with %s" % (out, os.path.getsize(out), os.path.basename(wheel)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
