"""Viewport Denoise: the Rendered viewport's image denoised with OpenImageDenoise on the render thread.

Cycles' Render > Sampling > Viewport > Denoise (off by default, as Cycles') with its Start Sample: the noisy image is shown,
refining, until the first denoised one (made at the start sample) is ready, and denoised ones after. The
renderer hands its albedo and normal guides (Cycles' Denoising Data) out only at the end of a render, so the
viewport renders its samples in chunks (each with its own seed, an independent estimate) and keeps their
sample-weighted mean; each chunk's end carries the guides. The first chunk ends at the start sample; the
later ones are sized from the throughput so far to end about every :func:`interval` seconds, at least
:data:`MIN_INTERVAL`, and at least three times the last OIDN call, so that denoising never takes more than
about a quarter of the render thread (it runs there, never on Blender's main thread; ``RenderThread.stop``
does not wait for an OIDN call). The prefilter is Cycles' viewport default, Fast: the guides go to OIDN as
they are.

Where OIDN does not load, the thread shows the noisy image and says why (``RenderThread.denoise_error``, the
viewport's status); nothing raises into Blender.
"""

import time

import numpy as np

#: Seconds between denoised images at least.
MIN_INTERVAL = 1.0
#: Seed offset between chunks (any odd constant: the pixel hash mixes it).
SEED_STEP = 0x9E37


def interval(last_denoise_seconds):
    """Seconds of rendering between two denoised images."""
    return max(MIN_INTERVAL, 3.0 * float(last_denoise_seconds or 0.0))


def next_chunk(done, total, start_sample, samples_per_second, last_denoise_seconds):
    """Samples of the next chunk: up to the start sample first, then about :func:`interval` seconds' worth
    (at least one, at most what is left)."""
    left = total - done
    if left <= 0:
        return 0
    if done < start_sample:
        return min(left, start_sample - done)
    n = int(samples_per_second * interval(last_denoise_seconds)) if samples_per_second > 0 else done
    return max(1, min(left, n))


def render_denoised(thread, stbvh, camera, materials, lights, settings, normals, uvs, attributes):
    """Render ``settings["samples"]`` samples in chunks on ``thread`` (a viewport.RenderThread), publishing the
    noisy mean while below the start sample and the denoised mean after it."""
    total = int(settings["samples"])
    start = max(1, min(int(thread.denoise.get("start_sample", 1)), total))
    prefilter = bool(thread.denoise.get("prefilter", False))
    seed = int(settings.get("seed", 0))
    acc = albedo = normal = None
    done = 0
    k = 0
    rate = 0.0
    render_seconds = 0.0
    last_denoise = 0.0
    while done < total and not thread.stopped:
        n = next_chunk(done, total, start, rate, last_denoise)
        base = done

        def progress(fraction, partial=None, n=n, base=base):
            if partial is not None and thread.denoised == 0:  # noisy until the first denoised image
                p = np.asarray(partial, np.float32)
                mean = p if acc is None else (acc + p * (fraction * n)) / (base + fraction * n)
                thread.keep((base + fraction * n) / total, mean)
            return not thread.stopped
        s = dict(settings, samples=n, seed=(seed + k * SEED_STEP) & 0x7FFFFFFF, denoising_features=True)
        t0 = time.perf_counter()
        try:
            out = stbvh.rendering.render_full(thread.accel, camera, materials, lights, s, progress=progress,
                                              normals=normals, uvs=uvs, attributes=attributes)
        except stbvh.Cancelled:
            return
        if thread.stopped or out["stats"].get("cancelled"):
            return
        render_seconds += time.perf_counter() - t0
        k += 1
        c = np.asarray(out["combined"], np.float64) * n
        a = np.asarray(out["denoising_albedo"], np.float64) * n
        nr = np.asarray(out["denoising_normal"], np.float64) * n
        acc, albedo, normal = (c, a, nr) if acc is None else (acc + c, albedo + a, normal + nr)
        done += n
        thread.samples = done
        rate = done / max(render_seconds, 1e-6)
        mean = (acc / done).astype(np.float32)
        if done < start or thread.denoise_error is not None:
            if thread.denoised == 0:
                thread.keep(done / total, mean)
            continue
        t1 = time.perf_counter()
        thread.in_denoise = True  # before looking at the stop flag: stop() sets it before it reads this
        if thread.stopped:
            thread.in_denoise = False
            return
        try:
            clean = stbvh.denoise.denoise(mean, (albedo / done).astype(np.float32),
                                          (normal / done).astype(np.float32), prefilter=prefilter)
        except (stbvh.denoise.DenoiserUnavailable, ValueError) as e:
            thread.denoise_error = "Viewport Denoise is on, but the image is not denoised: %s" % e
            print("STBVH viewport WARNING: %s" % thread.denoise_error)
            thread.keep(done / total, mean)
            continue
        finally:
            thread.in_denoise = False
        last_denoise = time.perf_counter() - t1
        thread.denoise_seconds.append(last_denoise)
        if thread.stopped:
            return
        thread.denoised += 1
        thread.keep(done / total, clean)
