"""Pick the compiled native module this CPU can run.

The module is built once per instruction set (``_native_baseline``: x86-64-v2 / SSE4.2, ``_native_avx2``:
x86-64-v3 / AVX2 + FMA), so a machine without the build machine's extensions never executes an instruction it
lacks. ``stbvh._cpu.level()`` (compiled for plain x86-64) says what the CPU and OS support. The environment
variable ``STBVH_KERNELS`` overrides the choice: ``auto`` (default), ``baseline`` or ``avx2``; asking for a
variant the CPU cannot run raises ImportError instead of crashing.
"""
import importlib
import os

VARIANTS = ("baseline", "avx2")  # slowest first


def _import(variant):
    return importlib.import_module("._native_" + variant, __package__)


def load():
    """Return (module, variant name) of the native module to use."""
    wanted = os.environ.get("STBVH_KERNELS", "auto").strip().lower() or "auto"
    if wanted not in ("auto",) + VARIANTS:
        raise ImportError("STBVH_KERNELS must be 'auto', 'baseline' or 'avx2', got %r" % wanted)
    try:
        from . import _cpu
        level = _cpu.level()
    except ImportError:
        level = "unknown"
    if level == "unknown":  # not x86-64: one module built for the host
        return _import("host"), "host"
    if level == "none":
        raise ImportError("stbvh needs an x86-64-v2 CPU (SSE4.2, POPCNT); this CPU lacks them")
    runnable = VARIANTS[: VARIANTS.index(level) + 1]
    if wanted == "auto":
        wanted = runnable[-1]
    elif wanted not in runnable:
        raise ImportError("STBVH_KERNELS=%s: this CPU supports only %s" % (wanted, ", ".join(runnable)))
    return _import(wanted), wanted
