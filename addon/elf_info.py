"""What a compiled Python module asks of the system: its DT_NEEDED libraries, its dynamic exports and the glibc
symbol versions it binds to, read with binutils' ``readelf -d`` and ``objdump -T`` (issue 19).

Used by build_extension.py (to tag the wheel honestly) and by tests/python/test_self_contained.py.
"""
import re
import subprocess

#: Libraries every Linux that runs an official Blender has: glibc's parts, the C++ runtime and the unwinder.
SYSTEM_LIBS = {"libc.so.6", "libm.so.6", "libstdc++.so.6", "libgcc_s.so.1", "ld-linux-x86-64.so.2",
               "libpthread.so.0", "libdl.so.2", "librt.so.1"}

_NEEDED = re.compile(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]")
_VERSION = re.compile(r"\b(GLIBC|GLIBCXX|CXXABI|GCC)_([0-9]+(?:\.[0-9]+)*)\b")


def _run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise ValueError("%s failed: %s" % (" ".join(cmd), p.stderr.strip()[:500]))
    return p.stdout


def needed(path):
    """The DT_NEEDED entries of the ELF file ``path``, in order."""
    return _NEEDED.findall(_run(["readelf", "-d", "-W", path]))


def dynamic_symbols(path):
    """``objdump -T`` rows of ``path`` as (defined, version, name, weak): defined is False for imports (*UND*)."""
    rows = []
    for line in _run(["objdump", "-T", "-w", path]).splitlines():
        parts = line.split()
        if len(parts) < 4 or not re.match(r"^[0-9a-f]{8,}$", parts[0]):
            continue
        # address, flag characters, section, size, [version], name
        i = next((k for k in range(1, len(parts)) if parts[k].startswith((".", "*"))), None)
        rest = parts[i + 2:] if i is not None else []
        if not rest:
            continue
        name = rest[-1]
        version = rest[-2].strip("()") if len(rest) >= 2 else ""
        rows.append((parts[i] != "*UND*", version, name, "w" in "".join(parts[1:i])))
    return rows


def exports(path):
    """Names of the symbols ``path`` defines in its dynamic symbol table (what other objects can bind to)."""
    return sorted({name for defined, _v, name, _w in dynamic_symbols(path) if defined})


def unbound_imports(path, allowed_prefixes=("Py", "_Py")):
    """Imports of ``path`` that no versioned system library provides: strong, unversioned, undefined symbols
    outside the Python C API. Each would be looked up in whatever the process has loaded (Blender's
    libraries), or fail the import."""
    return sorted(name for defined, version, name, weak in dynamic_symbols(path)
                  if not defined and not weak and not version.startswith(("GLIBC", "GCC", "CXXABI"))
                  and not name.startswith(allowed_prefixes))


def required_versions(path, prefix="GLIBC"):
    """The ``prefix``_x.y versions (GLIBC, GLIBCXX, CXXABI, GCC) that the imports of ``path`` need, as sorted
    tuples of ints, each with the names bound to it: {(2, 14): ["memcpy"], ...}."""
    out = {}
    for defined, version, name, _weak in dynamic_symbols(path):
        m = _VERSION.search(version)
        if defined or not m or m.group(1) != prefix:
            continue
        key = tuple(int(x) for x in m.group(2).split("."))
        out.setdefault(key, []).append(name)
    return dict(sorted(out.items()))


def glibc_floor(paths):
    """The highest GLIBC_x.y any of ``paths`` needs (the oldest glibc that can load them all), as (x, y)."""
    floor = (2, 2)
    for p in paths:
        for v in required_versions(p, "GLIBC"):
            floor = max(floor, v[:2])
    return floor
