"""Viewport Denoise: the Rendered viewport's image denoised with OpenImageDenoise on the render session's thread.

Cycles' Render > Sampling > Viewport > Denoise (off by default, as Cycles') with its Start Sample: the noisy
image is shown, refining, until the first denoised one (made at the start sample) is ready, and denoised ones
after. The native render session denoises itself (``stbvh.rendering.render_start(denoise=...)``): its thread
calls OIDN's C API from the library pyoidn ships, with the albedo and normal guides (Cycles' Denoising Data),
and no Python runs there (no Python may run on another thread beside Blender's main one, see
:mod:`viewport_render`). Blender's main thread only uploads the newest image. OIDN pauses the session's
samples while it runs, so the denoised images are spaced :func:`interval` apart: at least
:data:`MIN_INTERVAL` seconds of rendering, and at least :data:`INTERVAL_FACTOR` times the last OIDN call, so
that denoising takes at most a third of the render's time; the first one at the start sample, the last at the
last sample. The prefilter is Cycles' viewport default, Fast: the guides go to OIDN as they are.

Where OIDN does not load (no pyoidn, its library missing or not loading, an OIDN error), the render shows the
noisy image and says why (``ViewportRender.denoise_error``, the viewport's status, :func:`report`); nothing
raises into Blender.
"""

from . import native

#: Seconds of rendering between two denoised images at least.
MIN_INTERVAL = 0.5
#: ... and at least this many times the last OIDN call.
INTERVAL_FACTOR = 2.0
#: The viewport's status when Viewport Denoise is on and the image is not denoised.
REPORT = "Viewport Denoise is on, but the image is not denoised: %s"


def interval(last_denoise_seconds):
    """Seconds of rendering between two denoised images, after an OIDN call of ``last_denoise_seconds``."""
    return max(MIN_INTERVAL, INTERVAL_FACTOR * float(last_denoise_seconds or 0.0))


def session_options(denoise):
    """``render_start``'s ``denoise`` for a ViewportRender's (``{"start_sample", "prefilter"}``, and
    ``"library"`` for another OIDN library than pyoidn's): with the path of pyoidn's OIDN library (found without
    importing pyoidn) and the spacing of :func:`interval`. Raises ``stbvh.denoise.DenoiserUnavailable`` saying
    why there is no library."""
    stbvh = native.import_stbvh()
    return {"library": denoise.get("library") or stbvh.denoise.library_path(),
            "start_sample": max(1, int(denoise.get("start_sample", 1))),
            "prefilter": bool(denoise.get("prefilter", False)),
            "min_interval": MIN_INTERVAL, "interval_factor": INTERVAL_FACTOR}


def report(reason):
    """The status text for ``reason`` (why OIDN does not denoise), printed once as a warning."""
    message = REPORT % reason
    print("STBVH viewport WARNING: %s" % message)
    return message
