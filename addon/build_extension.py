#!/usr/bin/env python3
"""Write the Blender 4.2+ extension ``stbvh_render-<version>.zip`` (issue 19).

    python3 addon/build_extension.py [BUILD_DIR] [--out FILE]    # default: build-ext, <repo>/stbvh_render-<v>.zip

The zip holds, at its root:

* ``blender_manifest.toml`` (made here from the add-on's ``bl_info`` version and the fields below);
* the add-on's Python (addon/stbvh_render, without the ``stbvh/`` copy that install_module.py bundles for the
  legacy zip);
* ``wheels/stbvh-<version>-<python>-<abi>-<platform>.whl``: the ``stbvh`` package of BUILD_DIR/python/stbvh with its
  compiled modules, listed in the manifest's ``wheels``;
* ``wheels/pyoidn-*.whl``, ``cffi-*.whl``, ``pycparser-*.whl``: OpenImageDenoise for Render > Denoise (issue 20),
  PyPI's binary wheels pinned in native/python/requirements-denoise.txt (cp311, manylinux), fetched with
  ``pip download --only-binary=:all: --no-deps`` into BUILD_DIR/denoise-wheels once. The pyoidn wheel is
  repacked without its GPU back ends and duplicate library copies (the files ``make pydeps`` removes: the
  87.6 MB wheel becomes 48.8 MB, 56 MB unpacked, most of it the CPU core with its trained weights), its RECORD
  rewritten; Blender installs all of them into the extensions'
  site-packages, where ``stbvh.denoise`` imports pyoidn from ``sys.path`` (the legacy zip bundles the same
  packages in ``pydeps/`` instead).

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


REQUIREMENTS_DENOISE = os.path.join(ROOT, "native", "python", "requirements-denoise.txt")
#: pip download's target: the wheels Blender 4.2-5.0's Python 3.11 on Linux x86-64 installs.
PIP_TARGET = ["--python-version", "3.11", "--implementation", "cp", "--abi", "cp311",
              "--platform", "manylinux2014_x86_64", "--platform", "manylinux_2_17_x86_64",
              "--platform", "manylinux_2_28_x86_64"]
#: Files left out of the pyoidn wheel (fnmatch patterns on the path in the wheel), as the Makefile's pydeps:
#: the GPU back ends (CUDA, HIP, SYCL and their loaders), OIDN's command-line tools and CMake files, and the
#: library copies under names nothing loads (pyoidn opens libOpenImageDenoise.so, which needs the core by its
#: full version; the CPU device needs libtbb.so.12; tbbbind is TBB's optional NUMA helper).
PYOIDN_DROP = ("pyoidn/oidn/bin/*", "pyoidn/oidn/lib/cmake/*", "*/libOpenImageDenoise_device_cuda.*",
               "*/libOpenImageDenoise_device_hip.*", "*/libOpenImageDenoise_device_sycl.*", "*/libsycl.*",
               "*/libur_*", "*/libumf.*", "pyoidn/oidn/lib/libOpenImageDenoise.so.2",
               "pyoidn/oidn/lib/libOpenImageDenoise.so.2.5.1", "pyoidn/oidn/lib/libtbb.so",
               "pyoidn/oidn/lib/libtbb.so.12.19", "*/libtbbbind*")


def requirements(path=REQUIREMENTS_DENOISE):
    """The pinned ``name==version`` lines of a requirements file."""
    out = []
    for line in open(path, encoding="utf-8"):
        line = line.split("#", 1)[0].strip()
        if line:
            if "==" not in line:
                raise ValueError("%s: %r is not pinned (name==version)" % (path, line))
            out.append(line)
    return out


def download_denoise_wheels(dest):
    """The pinned denoise wheels in ``dest`` (downloaded with pip when missing); returns their paths."""
    import subprocess
    reqs = requirements()
    os.makedirs(dest, exist_ok=True)

    def have():
        found = []
        for r in reqs:
            name, version = r.split("==")
            hits = glob.glob(os.path.join(dest, "%s-%s-*.whl" % (name.replace("-", "_"), version)))
            if not hits:
                return None
            found.append(sorted(hits)[0])
        return found
    if have() is None:
        cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
               "--only-binary=:all:", "--no-deps", "-d", dest] + PIP_TARGET + reqs
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            raise ValueError("pip download of %s failed (%d): %s" % (" ".join(reqs), p.returncode,
                                                                    (p.stderr or p.stdout)[-2000:]))
    found = have()
    if found is None:
        raise ValueError("pip download left no wheels for %s in %s" % (" ".join(reqs), dest))
    return found


def strip_wheel(src, out_dir, drop):
    """Copy the wheel ``src`` into out_dir (same name) without the files matching ``drop``; RECORD rewritten."""
    import fnmatch
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, os.path.basename(src))
    with zipfile.ZipFile(src) as zin:
        names = [n for n in zin.namelist() if not any(fnmatch.fnmatch(n, d) for d in drop)]
        record_name = next((n for n in names if n.endswith(".dist-info/RECORD")), None)
        if record_name is None:
            raise ValueError("%s has no RECORD" % src)
        kept = [n for n in names if n != record_name]
        record = io.StringIO()
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zout:
            for n in kept:
                info = zin.getinfo(n)
                data = zin.read(n)
                zout.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED)
                record.write("%s,%s,%d\n" % (n, _record_hash(data), len(data)))
            record.write("%s,,\n" % record_name)
            zout.writestr(zin.getinfo(record_name), record.getvalue().encode(), compress_type=zipfile.ZIP_DEFLATED)
    return path


def denoise_wheels(build_dir, out_dir):
    """The denoise wheels to ship (pyoidn stripped, cffi and pycparser as downloaded) in out_dir."""
    out = []
    for w in download_denoise_wheels(os.path.join(os.path.abspath(build_dir), "denoise-wheels")):
        if os.path.basename(w).startswith("pyoidn-"):
            out.append(strip_wheel(w, out_dir, PYOIDN_DROP))
        else:
            out.append(strip_wheel(w, out_dir, ()))
    return out


def addon_files():
    """(absolute path, path in the zip) of the add-on's Python files, without the legacy zip's bundled stbvh/
    and pydeps/."""
    out = []
    for base, dirs, files in os.walk(ADDON):
        dirs[:] = sorted(d for d in dirs if d not in ("__pycache__", "stbvh", "pydeps"))
        for f in sorted(files):
            if f.endswith(".py"):
                full = os.path.join(base, f)
                out.append((full, os.path.relpath(full, ADDON)))
    return out


def build_extension(build_dir, out=None, wheel_dir=None, denoise=True):
    """Write the extension zip for the module in BUILD_DIR/python/stbvh; returns (zip path, wheel path).
    The wheels are also left in wheel_dir (default BUILD_DIR/wheels). ``denoise`` ships the OIDN wheels."""
    version = addon_version()
    package_dir = os.path.join(os.path.abspath(build_dir), "python", "stbvh")
    if not os.path.isdir(package_dir):
        raise ValueError("%s not found (build first)" % package_dir)
    wheel = build_wheel(package_dir, version, wheel_dir or os.path.join(os.path.abspath(build_dir), "wheels"))
    extra = denoise_wheels(build_dir, wheel_dir or os.path.join(os.path.abspath(build_dir), "wheels")) \
        if denoise else []
    arcs = [(w, "wheels/" + os.path.basename(w)) for w in [wheel] + extra]
    out = os.path.abspath(out or os.path.join(ROOT, "stbvh_render-%s.zip" % version))
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("blender_manifest.toml", manifest_text(version, ["./" + a for _, a in arcs]))
        for full, arc in addon_files():
            z.write(full, arc)
        for full, arc in arcs:
            z.write(full, arc, compress_type=zipfile.ZIP_STORED)  # wheels are compressed already
    return out, wheel


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("build", nargs="?", default=os.path.join(ROOT, "build-ext"))
    ap.add_argument("--out", help="the zip to write (default <repo>/stbvh_render-<version>.zip)")
    ap.add_argument("--no-denoise", action="store_true", help="leave out the OpenImageDenoise wheels")
    args = ap.parse_args(argv)
    try:
        out, wheel = build_extension(args.build, args.out, denoise=not args.no_denoise)
    except ValueError as e:
        print("build_extension: %s" % e, file=sys.stderr)
        return 1
    print("build_extension: wrote %s (%d bytes) with %s" % (out, os.path.getsize(out), os.path.basename(wheel)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
