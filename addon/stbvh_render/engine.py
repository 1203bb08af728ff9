"""The RenderEngine glue: render() (sync, build, path trace, write the result), progress, cancel, errors.

Blender swallows exceptions raised inside ``RenderEngine.render()``, so every error is reported through
``RenderEngine.report`` and also recorded in :data:`LAST` (tests assert on it). The work is done by
``sync.scene`` (depsgraph -> exported scene) and ``native`` (exported scene -> native scene, render).
"""

import threading
import time
import traceback

import numpy as np

from . import compat
from .errors import RenderError  # noqa: F401 - raised by the sync, caught here; tests use engine.RenderError
from . import native
from .sync import camera as camera_sync
from .sync import scene as scene_sync


#: The last render's outcome: error (str or None), reports [(level, msg)],
#: steps {object: n}, stats dict, status ("finished", "cancelled", "error").
LAST = {}


def _reset_last():
    LAST.clear()
    LAST.update({"error": None, "reports": [], "steps": {}, "stats": {}, "status": None,
                 "times": [], "frames": [], "camera_steps": None, "size": None})


#: The last preview render's outcome, in LAST's form (previews leave LAST to the final renders).
LAST_PREVIEW = {}

#: Test seam: a callable returning True makes the render behave as if Esc was pressed.
TEST_BREAK = None


def _test_break(engine):
    if TEST_BREAK is not None and TEST_BREAK():
        return True
    return bool(engine.test_break())


def _report(engine, level, message):
    LAST["reports"].append((level, message))
    if engine is not None:
        try:
            engine.report({level}, message)
        except Exception:  # noqa: BLE001 - reporting must never fail a render
            print("STBVH %s: %s" % (level, message))
    else:
        print("STBVH %s: %s" % (level, message))


def _stats(engine, phase, info=""):
    LAST["stats"]["phase"] = phase
    if engine is not None:
        engine.update_stats(phase, info)


def export_frame(depsgraph, frame_set, report=None, camera_model_matrix=None, is_cancelled=None, stats=None,
                 progress=None, motion_blur=True):
    """:func:`sync.scene.export_frame` with the native module's image writer; the temporary image directory
    removed on a failure or cancel is recorded in :data:`LAST` (``temp_image_dir``). ``motion_blur`` False
    exports the frame sharp whatever the scene says (material previews)."""
    def on_cleanup(directory):
        LAST["temp_image_dir"] = directory
    return scene_sync.export_frame(depsgraph, frame_set, report=report, camera_model_matrix=camera_model_matrix,
                                   is_cancelled=is_cancelled, stats=stats, progress=progress,
                                   write_exr=native.write_exr, on_cleanup=on_cleanup, motion_blur=motion_blur)


def _write_passes(result, images):
    """Write bottom-up float32 images {pass name: [h, w, channels]} into the result.

    Combined alone: one ``passes.foreach_set("rect", flat)`` (the fast path of 3.4);
    with more passes, each pass's own ``rect.foreach_set`` (:func:`compat.write_pass_rect`).
    """
    passes = result.layers[0].passes
    if len(passes) == 1 and "Combined" in images:
        flat = np.ascontiguousarray(images["Combined"], dtype=np.float32).reshape(-1)
        if compat.write_combined_rect(passes, flat):
            return
    for p in passes:
        img = images.get(p.name)
        if img is None:
            continue
        arr = np.ascontiguousarray(img, dtype=np.float32).reshape(-1, p.channels)
        compat.write_pass_rect(p, arr)


def _pass_images(out, crop):
    """The renderer's output (array, or dict with AOVs) as cropped bottom-up pass images."""
    if isinstance(out, dict):
        images = {"Combined": crop(np.asarray(out["combined"], np.float32))}
        if out.get("depth") is not None:
            d = np.asarray(out["depth"], np.float32)
            d = np.where(np.isfinite(d), d, 1e10).astype(np.float32)  # Cycles' miss depth
            images["Depth"] = crop(d[..., None])
        if out.get("normal") is not None:
            images["Normal"] = crop(np.asarray(out["normal"], np.float32))
        if out.get("denoising_albedo") is not None:
            images["Denoising Albedo"] = crop(np.asarray(out["denoising_albedo"], np.float32))
            images["Denoising Normal"] = crop(np.asarray(out["denoising_normal"], np.float32))
        return images
    return {"Combined": crop(np.asarray(out, np.float32))}


def _fail_frame(engine, message):
    """Report a failed frame: the Info editor and console (report), and the render's own error
    (error_set), which ``blender -b`` prints and the render window shows."""
    _report(engine, "ERROR", message)
    try:
        compat.engine_error_set(engine, message)
    except Exception:  # noqa: BLE001 - reporting must never fail a render
        pass


#: Preview renders one at a time: Blender's icon job, the Properties preview job and a synchronous
#: wm.previews_ensure all render the one preview scene, and two exports of it at once free each other's
#: evaluated meshes (a crash, seen under Xvfb). The wait releases the GIL; PREVIEW_WAIT_SECONDS bounds it.
PREVIEW_LOCK = threading.Lock()
PREVIEW_WAIT_SECONDS = 120.0


def render(engine, depsgraph):
    """RenderEngine.render(): never raises; errors are reported and recorded in LAST."""
    if not bool(getattr(engine, "is_preview", False)):
        _render_guarded(engine, depsgraph)
        return
    if not PREVIEW_LOCK.acquire(timeout=PREVIEW_WAIT_SECONDS):
        LAST_PREVIEW.clear()
        LAST_PREVIEW.update(status="error", error="another preview render did not finish within %d s"
                            % PREVIEW_WAIT_SECONDS)
        _fail_frame(engine, "STBVH: " + LAST_PREVIEW["error"])
        return
    final = dict(LAST)  # a preview (the Material tab re-renders at any time) leaves the final render's record
    try:
        _render_guarded(engine, depsgraph)
    finally:
        LAST_PREVIEW.clear()
        LAST_PREVIEW.update(LAST)
        LAST.clear()
        LAST.update(final)
        PREVIEW_LOCK.release()


def _render_guarded(engine, depsgraph):
    """render() of one frame: errors reported and recorded in LAST."""
    _reset_last()
    try:
        _render(engine, depsgraph)
        if LAST["status"] is None:
            LAST["status"] = "finished"
    except RenderError as e:
        LAST["error"] = str(e)
        LAST["status"] = "error"
        _fail_frame(engine, str(e))
    except Exception as e:  # noqa: BLE001 - a bug must not kill Blender
        LAST["error"] = "%s: %s" % (type(e).__name__, e)
        LAST["status"] = "error"
        LAST["traceback"] = traceback.format_exc()
        traceback.print_exc()
        _fail_frame(engine, "STBVH render failed: %s: %s" % (type(e).__name__, e))


def _render(engine, depsgraph):
    scene = depsgraph.scene
    view_layer = depsgraph.view_layer
    stbvh = native.import_stbvh()

    def stats(phase, info=""):
        _stats(engine, phase, info)

    preview = bool(getattr(engine, "is_preview", False))
    LAST["preview"] = preview
    ex = export_frame(
        depsgraph, engine.frame_set, report=lambda lv, m: _report(engine, lv, m),
        camera_model_matrix=lambda ob: engine.camera_model_matrix(ob, use_spherical_stereo=False),
        is_cancelled=lambda: _test_break(engine), stats=stats,
        progress=lambda f: engine.update_progress(0.1 * float(f)), motion_blur=not preview)
    if ex is None:
        LAST["status"] = "cancelled"
        return
    try:
        _render_exported(engine, depsgraph, ex, stats)
    finally:
        LAST["temp_image_dir"] = ex.cleanup()  # packed / generated images' files, removed


def _render_exported(engine, depsgraph, ex, stats):
    scene = depsgraph.scene
    view_layer = depsgraph.view_layer
    stbvh = native.import_stbvh()
    LAST["steps"] = dict(ex.steps)
    LAST["camera_steps"] = ex.camera_steps
    LAST["times"] = ex.sample_times
    LAST["frames"] = ex.frames
    summary = scene_sync.steps_summary(ex)
    LAST["stats"]["steps_summary"] = summary
    if _test_break(engine):
        LAST["status"] = "cancelled"
        return

    # -- build ----------------------------------------------------------------
    s = scene.stbvh
    stats("Building BVH", summary)

    def build_progress(fraction):
        engine.update_progress(0.1 + 0.1 * float(fraction))
        engine.update_stats("Building BVH", "%d%% | %s" % (int(100 * fraction), summary))
        return not _test_break(engine)

    memory_limit = native.memory_limit_bytes(int(getattr(s, "memory_limit", 50)))
    try:
        accel = native.build_accel(stbvh, ex, method=s.bvh_method, width=int(s.bvh_width), threads=int(s.threads),
                                   progress=build_progress, memory_limit=memory_limit, release=True)
    except stbvh.Cancelled:
        LAST["status"] = "cancelled"
        stats("Cancelled", summary)
        return
    st = dict(accel.stats)
    LAST["stats"]["accel"] = st
    bvh_info = "BVH %.2f MB, %s nodes (%s temporal), built in %.2fs" % (
        st.get("bytes", 0) / 2**20, st.get("nodes", "?"), st.get("temporal_nodes", "?"),
        st.get("build_seconds", 0.0))
    if st.get("instances"):
        bvh_info += " | %d prototypes %.2f MB, %d instances (%d transform samples) %.2f MB" % (
            st["prototypes"], st["prototype_bytes"] / 2**20, st["instances"], st["transform_samples"],
            st["instance_bytes"] / 2**20)
    if _test_break(engine):
        LAST["status"] = "cancelled"
        return

    # -- render ---------------------------------------------------------------
    w, h = ex.camera["width"], ex.camera["height"]
    rx, ry, rw, rh = camera_sync.render_region(scene)
    LAST["size"] = (w, h)
    LAST["region"] = (rx, ry, rw, rh)
    ex.settings.update(scene_sync.render_settings(scene, view_layer))
    preview = LAST.get("preview", False)
    if preview:
        ex.settings.update(scene_sync.preview_settings(ex.settings))
    camera, materials, lights, settings = native.renderer_inputs(ex)
    settings["memory_limit"] = memory_limit  # the film counts too (scene + tree + film)
    LAST["stats"]["samples_target"] = settings["samples"]
    samples = settings["samples"]
    last_draw = [0.0]
    t_start = time.perf_counter()

    def crop(img):
        # renderer rows are top-down; Blender's rect is bottom-up
        return img[::-1][ry:ry + rh, rx:rx + rw]

    result = engine.begin_result(0, 0, rw, rh, layer=view_layer.name)

    def progress(fraction, partial=None):
        if _test_break(engine):
            return False
        engine.update_progress(0.2 + 0.8 * float(fraction))
        info = "Rendering %d%% of %d samples | %s | %s" % (
            int(100 * fraction), samples, bvh_info, summary)
        engine.update_stats("Rendering", info)
        now = time.perf_counter()
        if partial is not None and now - last_draw[0] > 0.5:
            last_draw[0] = now
            _write_passes(result, {"Combined": crop(np.asarray(partial, np.float32))})
            engine.update_result(result)
        return True

    cancelled = False
    try:
        stats("Rendering", "%s | %s" % (bvh_info, summary))
        out = stbvh.rendering.render_full(accel, camera, materials, lights, settings, progress=progress,
                                          normals=native.corner_normals(ex), uvs=native.corner_uvs(ex),
                                          attributes=native.corner_attributes(ex))
        cancelled = bool(out.get("stats", {}).get("cancelled", False)) or _test_break(engine)
        LAST["stats"]["render"] = dict(out.get("stats", {}))
        if (scene_sync.PREVIEW_DENOISE if preview else s.use_denoising) and not cancelled:
            out["combined"] = _denoised(engine, stbvh, out)
        images = _pass_images(out, crop)
        if not scene_sync.denoising_passes(view_layer):
            images.pop("Denoising Albedo", None)
            images.pop("Denoising Normal", None)
        if scene_sync.sample_count_pass(view_layer) and out.get("sample_count") is not None:
            # Cycles' Debug Sample Count: the samples each pixel got, divided by the maximum
            images["Debug Sample Count"] = crop(np.asarray(out["sample_count"], np.float32)[..., None] / samples)
        LAST["passes"] = sorted(images)
        if rw * rh <= 4096:  # small renders keep their pass images for tests
            LAST["pass_images"] = {k: v.copy() for k, v in images.items()}
        if images["Combined"].shape != (rh, rw, 4):
            raise RenderError("renderer returned an image of shape %s, expected %s" %
                              (images["Combined"].shape, (rh, rw, 4)))
        _write_passes(result, images)
    except BaseException:
        engine.end_result(result, cancel=True)
        raise
    engine.end_result(result, cancel=False)
    LAST["stats"]["render_seconds"] = time.perf_counter() - t_start
    if cancelled:
        LAST["status"] = "cancelled"
    stats("Finished" if not cancelled else "Cancelled", "%s | %s" % (bvh_info, summary))
    if s.use_stats_steps:
        _report(engine, "INFO", summary)


def _denoised(engine, stbvh, out):
    """The combined image denoised with OIDN (Render > Denoise); where OIDN cannot load or fails, a
    warning and the noisy image."""
    _stats(engine, "Denoising")
    t0 = time.perf_counter()
    try:
        image = stbvh.denoise.denoise(out["combined"], out.get("denoising_albedo"), out.get("denoising_normal"))
    except (stbvh.denoise.DenoiserUnavailable, ValueError) as e:
        _report(engine, "WARNING", "Denoise is on, but the image was not denoised: %s" % e)
        LAST["stats"]["denoised"] = False
        return out["combined"]
    LAST["stats"]["denoised"] = True
    LAST["stats"]["denoise_seconds"] = time.perf_counter() - t0
    return image


def update_render_passes(engine, scene, view_layer):
    """Declare the passes this engine writes: Combined, Depth/Normal, Cycles' Denoising Data and Debug Sample
    Count when the layer asks."""
    engine.register_pass(scene, view_layer, "Combined", 4, "RGBA", "COLOR")
    if view_layer.use_pass_z:
        engine.register_pass(scene, view_layer, "Depth", 1, "Z", "VALUE")
    if view_layer.use_pass_normal:
        engine.register_pass(scene, view_layer, "Normal", 3, "XYZ", "VECTOR")
    if scene_sync.denoising_passes(view_layer):
        engine.register_pass(scene, view_layer, "Denoising Normal", 3, "XYZ", "VECTOR")
        engine.register_pass(scene, view_layer, "Denoising Albedo", 3, "RGB", "COLOR")
    if scene_sync.sample_count_pass(view_layer):
        engine.register_pass(scene, view_layer, "Debug Sample Count", 1, "X", "VALUE")
