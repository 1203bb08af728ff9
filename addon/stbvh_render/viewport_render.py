"""One progressive viewport render of one exported scene and camera: native threads do the work, Blender's
main thread drives it.

Blender's main thread runs Python inside some operators without holding the GIL (seen in Blender 3.4:
``ed.undo`` while another Python thread ran; ``PYTHONMALLOC=debug`` stops there with "Python memory allocator
called without holding the GIL", and without it the interpreter's heap is corrupted and Blender crashes).
So no Python runs on another thread while the viewport renders. The BVH builds run on native threads
(``Scene.build_async``), the samples too (``stbvh.rendering.render_start``); :meth:`ViewportRender.pump`,
called from ``view_draw`` on the main thread, starts the next step when one is done and publishes the newest
image. Viewport Denoise runs OIDN on the session's native thread too (:mod:`viewport_denoise`): the pump
only uploads.
"""

import time
import traceback
import weakref

import numpy as np

from . import native
from . import viewport_denoise

#: Seconds a render pass may take before the render thread looks at its stop flag (the restart latency).
PASS_SECONDS = 0.1
#: Seconds one pump (one redraw) may wait for a native build that finishes quickly (the top level after a
#: transform edit).
PUMP_SECONDS = 0.05
#: Seconds between looks at a native step inside a pump.
WAIT_SECONDS = 0.0005
#: Cycles' start resolution divider (``RenderScheduler``'s ``default_start_resolution_divider_``, 8 x the
#: pixel size; the pixel size is applied to the view already).
START_DIVIDER = 8
#: A coarse pass keeps at least this many pixels along its longer side.
MIN_COARSE_SIDE = 16

#: Renders started and ended (tests compare them: none may be left running).
COUNTS = {"started": 0, "ended": 0}
#: Every render not yet ended (unregistering the add-on and exiting stop them all).
RUNNING = weakref.WeakSet()


def coarse_sizes(width, height, start=START_DIVIDER):
    """The coarse passes before the full resolution, as Cycles' resolution divider: ``start`` (8), then halved
    down to 2 (the full size follows), skipping dividers that leave fewer than :data:`MIN_COARSE_SIDE` pixels
    along the longer side."""
    longest = max(int(width), int(height))
    out = []
    divider = int(start)
    while divider >= 2:
        if longest // divider >= MIN_COARSE_SIDE:
            out.append((max(1, int(width) // divider), max(1, int(height) // divider)))
        divider //= 2
    return out


class ViewportRender:
    """One progressive render of the exported scene ``ex`` with the camera entries ``camera``.

    ``accel`` reuses a native scene already built for the same exported scene (a camera change); None builds
    it, reusing the prototypes' BVHs in ``prototypes`` (a list filled in place, see ``native.build_requests``):
    after a transform edit only the top level is built. ``coarse``: the first passes at a lower resolution
    (Cycles' start resolution divider, :func:`coarse_sizes`), one sample each, then the full one, all on the
    session's native thread. ``denoise``
    (None or {"start_sample", "prefilter"}): the image denoised with OIDN from the start sample on, by the
    session's thread (:mod:`viewport_denoise`); ``denoise_error`` says why not where OIDN does not load.

    :meth:`latest` returns the newest image (float32 [H, W, 4], rows bottom-up as ``gpu`` textures want them),
    its version and the fraction of the samples done. Every method is for the main thread.
    """

    def __init__(self, ex, camera, settings, accel=None, prototypes=None, coarse=True, denoise=None):
        self.ex = ex
        self.camera = camera
        self.settings = settings
        self.accel = accel
        self.prototypes = prototypes
        self.coarse = coarse
        self.denoise = denoise
        self.error = None
        self.denoise_error = None
        self.finished = False
        self.build_seconds = None   # the BVH builds of this render (0 when the accel was reused)
        self.first_image_seconds = None
        self.denoised = 0           # denoised images the session made
        self.denoise_seconds = []   # each OIDN call of the session
        self.samples = 0            # samples done at full resolution
        self.session = None         # the native render of the current step (stbvh RenderSession)
        self._waiting = None        # the native job or session the steps wait for
        self._steps = None
        self._t0 = None
        self._image = None
        self._version = 0
        self._fraction = 0.0
        self._shown = None          # the session version last published

    def start(self):
        COUNTS["started"] += 1
        RUNNING.add(self)
        self._t0 = time.perf_counter()
        self._steps = self._run()
        self.pump()
        return self

    @property
    def running(self):
        return not self.finished

    def stop(self):
        """Stop the native build or render now (a render ends within a pass, a build at its next check) and
        end; True (nothing is left running)."""
        if self.finished:
            return True
        waiting, self._waiting = self._waiting, None
        try:
            if waiting is not None:
                (waiting.cancel if hasattr(waiting, "cancel") else waiting.stop)()
            if self._steps is not None:
                self._steps.close()
        finally:
            self._end()
        return True

    def latest(self):
        """(version, image or None, fraction of the samples done)."""
        return self._version, self._image, self._fraction

    def keep(self, fraction, image):
        """Publish a top-down float image (any size: ``view_draw`` stretches it over the view)."""
        self._image = np.ascontiguousarray(np.asarray(image, dtype=np.float32)[::-1])  # top-down -> bottom-up
        self._version += 1
        self._fraction = float(fraction)
        if self.first_image_seconds is None:
            self.first_image_seconds = time.perf_counter() - self._t0

    def pump(self, budget=PUMP_SECONDS):
        """Advance the render (``view_draw`` calls this on every redraw): take a finished build's result and
        start the next step, publish the newest image. A step that is not done yet is waited for up to
        ``budget`` seconds of this call in all (a scene of hundreds of objects makes as many small prototype
        builds, each done in a millisecond: one per redraw would take minutes), except the full-resolution
        render, which refines on its own (its coarse passes first). True while work is left."""
        if self.finished:
            return False
        deadline = time.perf_counter() + budget
        try:
            while True:
                if self._waiting is None or self._waiting.done:
                    self._publish()
                    self._waiting = next(self._steps)
                elif self._waiting is self.session or time.perf_counter() >= deadline:
                    break
                else:
                    time.sleep(WAIT_SECONDS)  # a native thread is working; no Python runs meanwhile
            self._publish()
        except StopIteration:
            self._end()
        except Exception as e:  # noqa: BLE001 - shown as the viewport's status, never raised into Blender
            self.error = "%s: %s" % (type(e).__name__, e)
            traceback.print_exc()
            self.stop()
        return not self.finished

    def wait(self, timeout=600.0, interval=0.02):
        """Pump until the render ends or ``timeout`` seconds pass (tests and scripts without redraws); True if
        it ended."""
        t0 = time.perf_counter()
        while self.pump() and time.perf_counter() - t0 < timeout:
            time.sleep(interval)
        return self.finished

    def _end(self):
        if not self.finished:
            self.finished = True
            COUNTS["ended"] += 1
            RUNNING.discard(self)
        self._waiting = None
        if self.session is not None:
            self.session.stop()

    def _publish(self):
        """The current session's newest image, when it has a new one (its newest denoised one once there is
        one: the session's thread denoises)."""
        s = self.session
        if s is None:
            return
        version, image, fraction = s.latest()
        if self.denoise is not None:
            self.denoise_seconds = s.denoise_seconds
            self.denoised = len(self.denoise_seconds)
            if self.denoise_error is None and s.denoise_error is not None:
                self.denoise_error = viewport_denoise.report(s.denoise_error)
        if image is None or version == self._shown:
            return
        self._shown = version
        if fraction > 0.0 or s.samples > 0:  # the full image (the coarse passes come first, with fraction 0)
            self.samples = s.samples
        self.keep(fraction, image)

    def _run(self):
        """The steps, as a generator yielding the native job or session each waits for."""
        stbvh = native.import_stbvh()
        if self.accel is None:
            t0 = time.perf_counter()
            requests = native.build_requests(stbvh, self.ex, self.prototypes)
            accels = None
            try:
                while True:  # the prototypes not built yet (one native job for all), then the top level
                    batch = requests.send(accels)
                    job = stbvh.build_batch_async([scene for scene, _ in batch], method="stbvh", width=8)
                    yield job
                    accels = job.result()
            except StopIteration as built:
                self.accel = built.value
            self.build_seconds = time.perf_counter() - t0
        else:
            self.build_seconds = 0.0
        camera, materials, lights, settings = native.renderer_inputs(self.ex)
        camera = dict(camera, **self.camera)
        settings.update(self.settings)
        settings["pass_seconds"] = PASS_SECONDS
        inputs = dict(normals=native.corner_normals(self.ex), uvs=native.corner_uvs(self.ex),
                      attributes=native.corner_attributes(self.ex))
        options = None
        if self.denoise is not None:
            try:
                options = viewport_denoise.session_options(self.denoise)
            except stbvh.denoise.DenoiserUnavailable as e:
                self.denoise_error = viewport_denoise.report(e)
        coarse = coarse_sizes(camera["width"], camera["height"]) if self.coarse else ()
        self.session = stbvh.rendering.render_start(
            self.accel, camera, materials, lights, dict(settings, aovs=False, denoising_features=False),
            coarse=coarse, denoise=options, **inputs)
        yield self.session
        if self.session.error is not None:
            self.error = "render: %s" % self.session.error
        self.samples = self.session.samples
