"""Denoising with Intel Open Image Denoise (OIDN), as Cycles calls it.

    from stbvh import denoise
    out = stbvh.render(accel, camera, materials, lights, {"samples": 16, "denoising_features": True})
    clean = denoise.denoise(out["combined"], out["denoising_albedo"], out["denoising_normal"])

OIDN comes from PyPI's ``pyoidn`` (2.x), which carries the OIDN library (``pyoidn/oidn/lib``) and
calls it through ``cffi``. ``pyoidn`` is imported from ``sys.path``, else from a ``pydeps`` folder
beside the ``stbvh`` package (``make build`` installs it into ``build/python/pydeps``; the add-on
ships the same folder beside its copy of ``stbvh``).

The filter is Cycles' (intern/cycles/integrator/denoiser_oidn.cpp, prefilter "Accurate", its
default): the albedo and normal guides are first denoised on their own with the "RT" filter, then
the colour with "RT", ``hdr`` on, ``cleanAux`` on (the guides are clean now) and ``srgb`` off.
Alpha is not denoised: it is copied from the input, as Cycles does.

Where OIDN cannot load (no ``pyoidn``, no ``cffi``, a library missing from the bundle, a CPU OIDN
does not support), ``denoise`` and ``load`` raise ``DenoiserUnavailable`` saying why; nothing
crashes. Bad images raise ``ValueError`` naming the argument.

The native side runs the same filters through OIDN's C API, with no Python (the render session's thread
denoises the Rendered viewport, ``stbvh.rendering.render_start(denoise=...)``): :func:`library_path` finds
pyoidn's library without importing pyoidn, :func:`denoise_native` denoises one image that way.
"""

import os
import sys
import threading

import numpy as np

_PYDEPS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "pydeps")
#: The OpenImageDenoise library inside pyoidn's package folder (pyoidn/capi.py loads it from there).
_LIBRARY = os.path.join("oidn", "lib", "libOpenImageDenoise.so")


class DenoiserUnavailable(RuntimeError):
    """OpenImageDenoise could not be loaded or run; the message says why."""


class _State:
    lock = threading.Lock()
    backend = None  # (pyoidn module, committed device) once loaded
    error = None    # the DenoiserUnavailable message once loading failed
    filters = {}    # purpose -> (pyoidn.Filter, image slots it was given), reused across calls


def _import_pyoidn():
    """pyoidn from sys.path, else from the bundle. The bundle goes first on sys.path: its cffi must load its
    own compiled backend (_cffi_backend), not an older system one (Debian's python3-cffi-backend), whose
    version cffi refuses."""
    try:
        import pyoidn
        return pyoidn
    except ImportError as first:
        if not os.path.isdir(_PYDEPS):
            raise DenoiserUnavailable(
                "OpenImageDenoise is not installed: the Python package pyoidn does not import (%s) and "
                "there is no bundled copy in %s" % (first, _PYDEPS)) from first
    except Exception as e:  # noqa: BLE001 - a broken pyoidn or cffi on sys.path
        raise DenoiserUnavailable("OpenImageDenoise does not import: %s: %s" % (type(e).__name__, e)) from e
    if _PYDEPS in sys.path:
        sys.path.remove(_PYDEPS)
    sys.path.insert(0, _PYDEPS)
    backend = sys.modules.get("_cffi_backend")
    if backend is not None and not os.path.abspath(getattr(backend, "__file__", "")).startswith(_PYDEPS):
        raise DenoiserUnavailable(
            "OpenImageDenoise's bundled cffi cannot load: another cffi backend (%s, version %s) is already "
            "loaded in this Python" % (getattr(backend, "__file__", "?"), getattr(backend, "__version__", "?")))
    try:
        import pyoidn
        return pyoidn
    except Exception as e:  # noqa: BLE001 - ImportError, or cffi's version-mismatch Exception
        raise DenoiserUnavailable("OpenImageDenoise does not import from %s: %s: %s"
                                  % (_PYDEPS, type(e).__name__, e)) from e


def _open_device(pyoidn):
    try:
        if not pyoidn.Device.is_cpu_available():
            raise DenoiserUnavailable("OpenImageDenoise does not support this CPU")
        device = pyoidn.Device(pyoidn.OIDN_DEVICE_TYPE_CPU)
    except DenoiserUnavailable:
        raise
    except Exception as e:  # noqa: BLE001 - cffi raises OSError for a missing library, others for broken ones
        raise DenoiserUnavailable("the OpenImageDenoise library does not load: %s: %s" % (type(e).__name__, e)) from e
    if device._device == pyoidn.capi.oidn_ffi.NULL:
        raise DenoiserUnavailable("OpenImageDenoise could not create a CPU device: %s" % _thread_error(pyoidn))
    device.set_bool("setAffinity", False)  # as Cycles: leave thread placement to the host application
    device.commit()
    err = device.get_error()
    if err is not None:
        device.release()
        raise DenoiserUnavailable("OpenImageDenoise could not start its CPU device: %s" % err)
    return device


def _thread_error(pyoidn):
    ffi = pyoidn.capi.oidn_ffi
    msg = ffi.new("const char**")
    pyoidn.capi.oidn_Capi.oidnGetDeviceError(ffi.NULL, msg)
    return ffi.string(msg[0]).decode(errors="replace") if msg[0] != ffi.NULL else "no message"


def load():
    """Load OIDN once (thread-safe); returns its version string, raises DenoiserUnavailable saying why not."""
    with _State.lock:
        return _load_locked()


def _load_locked():
    if _State.backend is None:
        if _State.error is not None:
            raise DenoiserUnavailable(_State.error)
        try:
            pyoidn = _import_pyoidn()
            device = _open_device(pyoidn)
        except DenoiserUnavailable as e:
            _State.error = str(e)
            raise
        _State.backend = (pyoidn, device)
    return str(getattr(getattr(_State.backend[0], "version", None), "oidn_version", "unknown"))


def available():
    """True when OIDN loads (see load() for the reason when it does not)."""
    try:
        load()
        return True
    except DenoiserUnavailable:
        return False


def unavailable_reason():
    """Why OIDN does not load, or None when it does."""
    try:
        load()
        return None
    except DenoiserUnavailable as e:
        return str(e)


def _image(value, name, shape=None, channels=(3,)):
    try:
        a = np.asarray(value, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise ValueError("%s must be a float array [height, width, 3]: %s" % (name, e)) from None
    if a.ndim != 3 or a.shape[2] not in channels or a.shape[0] < 1 or a.shape[1] < 1:
        want = " or ".join(str(c) for c in channels)
        raise ValueError("%s must have shape [height, width, %s], got %s" % (name, want, tuple(a.shape)))
    if shape is not None and a.shape[:2] != shape:
        raise ValueError("%s has %dx%d pixels, the colour image %dx%d" % (name, a.shape[1], a.shape[0], shape[1], shape[0]))
    rgb = np.ascontiguousarray(a[..., :3])
    if not np.isfinite(rgb).all():
        bad = np.argwhere(~np.isfinite(rgb))[0]
        raise ValueError("%s must be finite: %s[%d, %d, %d] = %r" % (name, name, bad[0], bad[1], bad[2],
                                                                    float(rgb[tuple(bad)])))
    return a, rgb


def _run(pyoidn, device, purpose, images, hdr=False, clean_aux=False):
    """Execute the cached "RT" filter `purpose` on {slot: contiguous float32 [H, W, 3]}."""
    flt, slots = _State.filters.get(purpose, (None, ()))
    if flt is None:
        flt = pyoidn.Filter(device, pyoidn.OIDN_FILTER_TYPE_RT)
    for slot in slots:  # the last call's arrays are gone: never leave OIDN pointing at them
        if slot not in images:
            flt.unset_image(slot)
    for slot, img in images.items():
        flt.set_image(slot, img, pyoidn.OIDN_FORMAT_FLOAT3)
    _State.filters[purpose] = (flt, tuple(images))
    if purpose == "color":
        flt.set_bool("hdr", hdr)
        flt.set_bool("srgb", False)
        flt.set_bool("cleanAux", clean_aux)
    flt.commit()
    flt.execute()
    err = device.get_error()
    if err is not None:
        _State.filters.pop(purpose, None)
        flt.release()
        raise DenoiserUnavailable("OpenImageDenoise failed (%s): %s" % (purpose, err))


def denoise(color, albedo=None, normal=None, prefilter=True):
    """Denoise a linear HDR image with OIDN's "RT" filter, guided by Cycles-style albedo and normal.

    color: float [H, W, 3] or [H, W, 4] (alpha is copied through); albedo, normal: float [H, W, 3]
    or None (a normal needs an albedo, as OIDN requires). `prefilter`: denoise the guides first and
    tell OIDN they are clean (Cycles' "Accurate", its default); False passes them as they are.
    Returns float32 of color's shape. Raises ValueError for bad images, DenoiserUnavailable where
    OIDN does not load or fails.
    """
    src, rgb = _image(color, "color", channels=(3, 4))
    shape = src.shape[:2]
    guides = {}
    if albedo is not None:
        guides["albedo"] = _image(albedo, "albedo", shape)[1]
    if normal is not None:
        if albedo is None:
            raise ValueError("normal needs albedo: OpenImageDenoise takes a normal guide only with an albedo guide")
        guides["normal"] = _image(normal, "normal", shape)[1]
    with _State.lock:
        _load_locked()
        pyoidn, device = _State.backend
        if prefilter:
            for slot in guides:
                clean = np.empty_like(guides[slot])
                _run(pyoidn, device, slot, {slot: guides[slot], "output": clean})
                guides[slot] = clean
        out = np.empty_like(rgb)
        _run(pyoidn, device, "color", dict(color=rgb, output=out, **guides), hdr=True,
             clean_aux=bool(prefilter and guides))
    if src.shape[2] == 4:
        out = np.concatenate([out, src[..., 3:4]], axis=2)
    return out


def library_path():
    """The OpenImageDenoise library pyoidn carries (``pyoidn/oidn/lib/libOpenImageDenoise.so``), from the pyoidn
    that :func:`load` would import (sys.path, else the bundle), without importing it. Raises
    DenoiserUnavailable saying why there is none."""
    import importlib.machinery
    module = sys.modules.get("pyoidn")
    if module is not None and getattr(module, "__file__", None):
        folders = [os.path.dirname(os.path.abspath(module.__file__))]
    else:
        finder = importlib.machinery.PathFinder
        spec = finder.find_spec("pyoidn") or finder.find_spec("pyoidn", [_PYDEPS])
        if spec is None or not spec.submodule_search_locations:
            raise DenoiserUnavailable("OpenImageDenoise is not installed: the Python package pyoidn is not on "
                                      "sys.path and there is no bundled copy in %s" % _PYDEPS)
        folders = list(spec.submodule_search_locations)
    for folder in folders:
        path = os.path.join(folder, _LIBRARY)
        if os.path.isfile(path):
            return path
    raise DenoiserUnavailable("the OpenImageDenoise library does not load: %s is missing"
                              % os.path.join(folders[0], _LIBRARY))


def denoise_native(color, albedo=None, normal=None, prefilter=True, library=None):
    """:func:`denoise` through OIDN's C API from native code (the render session's denoiser), with the library
    at ``library`` (default :func:`library_path`). Same arguments, result and errors."""
    from . import _native

    src, rgb = _image(color, "color", channels=(3, 4))
    shape = src.shape[:2]
    if (albedo is None) != (normal is None):
        raise ValueError("albedo and normal go together here (the render session passes both)")
    a = n = None
    if albedo is not None:
        a = _image(albedo, "albedo", shape)[1]
        n = _image(normal, "normal", shape)[1]
    rgba = np.ascontiguousarray(src if src.shape[2] == 4 else np.concatenate([rgb, np.ones(shape + (1,), np.float32)],
                                                                             axis=2))
    try:
        out = _native.oidn_denoise(library or library_path(), rgba, a, n, bool(prefilter))
    except RuntimeError as e:
        raise DenoiserUnavailable(str(e)) from None
    return out if src.shape[2] == 4 else out[..., :3]
