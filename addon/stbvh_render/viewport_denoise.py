"""Viewport Denoise: the Rendered viewport's image denoised with OpenImageDenoise.

Cycles' Render > Sampling > Viewport > Denoise (off by default, as Cycles') with its Start Sample: the noisy
image is shown, refining, until the first denoised one (made at the start sample) is ready, and denoised ones
after. The native render session hands out the albedo and normal guides (Cycles' Denoising Data) with every
image. :meth:`viewport_render.ViewportRender.pump` asks :func:`due` for each new image and calls
:func:`denoise`; that runs on Blender's main thread (no Python may run on another thread beside Blender, see
:mod:`viewport_render`), so the denoised images are spaced :func:`interval` apart: at least
:data:`MIN_INTERVAL`, and at least three times the last OIDN call, so that denoising blocks the interface for
at most about a quarter of the time. The prefilter is Cycles' viewport default, Fast: the guides go to OIDN
as they are.

Where OIDN does not load, the render shows the noisy image and says why (``ViewportRender.denoise_error``, the
viewport's status); nothing raises into Blender.
"""

import time

import numpy as np

from . import native

#: Seconds between denoised images at least.
MIN_INTERVAL = 1.0


def interval(last_denoise_seconds):
    """Seconds of rendering between two denoised images."""
    return max(MIN_INTERVAL, 3.0 * float(last_denoise_seconds or 0.0))


def due(render, session):
    """Whether the newest image of ``session`` (the full-resolution one of ``render``, a
    viewport_render.ViewportRender) is to be denoised: at or past the start sample, OIDN usable, and the first
    one, the last one, or :func:`interval` after the previous one."""
    if render.denoise_error is not None:
        return False
    start = max(1, int(render.denoise.get("start_sample", 1)))
    if session.samples < min(start, int(render.settings.get("samples", start))):
        return False
    if render.last_denoise is None or session.done:
        return True
    last_time = render.last_denoise[0]
    last_seconds = render.denoise_seconds[-1] if render.denoise_seconds else 0.0
    return time.perf_counter() - last_time >= interval(last_seconds)


def denoise(render, session, image):
    """``image`` (the session's newest, float32 [H, W, 4]) denoised with its guides, or None (OIDN does not
    load: ``render.denoise_error`` says why, once)."""
    stbvh = native.import_stbvh()
    guides = session.features()
    if guides is None:
        return None
    t0 = time.perf_counter()
    try:
        clean = stbvh.denoise.denoise(np.asarray(image, np.float32), guides["albedo"], guides["normal"],
                                      prefilter=bool(render.denoise.get("prefilter", False)))
    except (stbvh.denoise.DenoiserUnavailable, ValueError) as e:
        render.denoise_error = "Viewport Denoise is on, but the image is not denoised: %s" % e
        print("STBVH viewport WARNING: %s" % render.denoise_error)
        return None
    render.denoise_seconds.append(time.perf_counter() - t0)
    render.last_denoise = (time.perf_counter(), session.samples)
    render.denoised += 1
    return clean
