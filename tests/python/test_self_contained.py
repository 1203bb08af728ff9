"""The self-contained module of the Blender extension (issue 19), read as ELF files (readelf -d, objdump -T):

* DT_NEEDED holds only glibc's parts, libstdc++ and libgcc_s (addon/elf_info.SYSTEM_LIBS);
* the dynamic symbol table defines only PyInit_* (OIIO, OpenEXR, TBB, libpng... are hidden: Blender cannot bind
  to our copies) and imports only the Python C API and versioned glibc/libgcc symbols (nothing of ours can bind
  to Blender's OIIO, OpenEXR, TBB or Embree);
* no import needs a glibc newer than the stated floor (GLIBC_FLOOR below, the README's figure).

The modules checked: STBVH_EXTENSION_BUILD/python/stbvh (default <repo>/build-ext, which `make build-ext` builds).
Without that build the tests skip, saying so.
"""
import glob
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "addon"))
import elf_info  # noqa: E402

#: The oldest glibc the extension's module loads with (README, "In Blender"); raising it is a decision, not a drift.
GLIBC_FLOOR = (2, 18)
BUILD = os.path.abspath(os.environ.get("STBVH_EXTENSION_BUILD", os.path.join(ROOT, "build-ext")))
MODULES = sorted(glob.glob(os.path.join(BUILD, "python", "stbvh", "*.so")))

needs_build = pytest.mark.skipif(
    not any(os.path.basename(m).startswith("_native") for m in MODULES),
    reason="no self-contained module in %s (make build-ext)" % BUILD)


@needs_build
@pytest.mark.parametrize("path", MODULES or ["none"], ids=os.path.basename)
def test_needs_only_system_libraries(path):
    extra = set(elf_info.needed(path)) - elf_info.SYSTEM_LIBS
    assert not extra, "%s needs %s" % (os.path.basename(path), sorted(extra))


@needs_build
@pytest.mark.parametrize("path", MODULES or ["none"], ids=os.path.basename)
def test_exports_only_pyinit(path):
    exported = elf_info.exports(path)
    others = [s for s in exported if not s.startswith("PyInit_")]
    assert exported and not others, "%s exports %d other symbols: %s" % (
        os.path.basename(path), len(others), others[:20])


@needs_build
@pytest.mark.parametrize("path", MODULES or ["none"], ids=os.path.basename)
def test_imports_only_python_and_versioned_system_symbols(path):
    unbound = elf_info.unbound_imports(path)
    assert not unbound, "%s imports %d symbols from whatever the process has loaded: %s" % (
        os.path.basename(path), len(unbound), unbound[:20])


@needs_build
@pytest.mark.parametrize("path", MODULES or ["none"], ids=os.path.basename)
def test_glibc_floor(path):
    too_new = {v: names for v, names in elf_info.required_versions(path, "GLIBC").items() if v[:2] > GLIBC_FLOOR}
    assert not too_new, "%s needs glibc newer than %d.%d: %s" % (
        os.path.basename(path), GLIBC_FLOOR[0], GLIBC_FLOOR[1],
        {".".join(map(str, v)): names[:8] for v, names in too_new.items()})


def test_checks_catch_a_shared_library():
    """Each check fails on Debian's libOpenImageIO (which `make deps` installs): it needs OpenEXR, libtiff...,
    exports thousands of symbols and needs a newer glibc than the floor."""
    found = sorted(glob.glob("/usr/lib/x86_64-linux-gnu/libOpenImageIO.so.*"))
    if not found:
        pytest.skip("no Debian libOpenImageIO to check against")
    lib = found[0]
    assert set(elf_info.needed(lib)) - elf_info.SYSTEM_LIBS
    assert len([s for s in elf_info.exports(lib) if not s.startswith("PyInit_")]) > 1000
    assert max(elf_info.required_versions(lib, "GLIBC"))[:2] > GLIBC_FLOOR
