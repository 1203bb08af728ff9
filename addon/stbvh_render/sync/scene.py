"""One frame of the depsgraph -> an :class:`ExportedScene` (the neutral exported scene: numpy arrays and
plain dicts in Blender's conventions), the way Cycles' ``BlenderSync::sync_data`` syncs a whole scene.

Data flows one way: depsgraph -> motion tracks (``motion.sampler``) -> arrays (``sync.objects``,
``sync.mesh``, ``sync.light``, ``sync.camera``, ``sync.world``, ``sync.material``) -> the native scene
(``native``) -> the image (``engine``). Nothing here imports ``stbvh``, the engine or the UI.
"""

import contextlib
import gc
import time

import numpy as np

from .. import compat, errors
from ..motion import sampler as motion_sampler
from ..motion import times as motion_times
from . import camera as camera_sync
from . import light as light_sync
from . import material
from . import world as world_sync
from . import objects


class ExportedScene:
    """Everything one frame needs, in numpy arrays and plain dicts."""

    def __init__(self):
        self.cleanup = lambda: None  # removes the temporary image files (sync.scene.export_frame)
        self.geometries = []   # dicts: name, positions [S,V,3] f32, triangles [T,3] i32, materials [T] i32, steps
        #                        (rigid meshes: objects.InstanceGeometry with "instance": prototype, matrices)
        self.prototypes = []   # object-space meshes shared by instances: positions [1,V,3], triangles, normals,
        #                        materials
        self.prototype_keys = []  # each prototype's key (sync.objects.sync_tracks): what makes meshes one
        self.materials = []    # material.MaterialTable entries (name, closures, base_color, emission),
        #                        index = global id
        self.lights = []
        self.world = (0.0, 0.0, 0.0)
        self.camera = None     # camera_params dict + "matrices" [S,4,4] camera-to-world, "times"
        self.settings = {}
        self.steps = {}        # object name -> steps chosen
        self.warnings = []
        self.textures = []     # the renderer's texture dicts (material.ImageTable)
        self.environment = None  # the world's environment dict (world_sync.world_light)
        self.material_table = None  # the material.MaterialTable the materials came from


def film_settings(scene):
    """Pixel filter, transparent film and the shutter curve (None when flat) of the scene."""
    r = scene.render
    out = {"filter_width": float(r.filter_size), "film_transparent": bool(r.film_transparent),
           "shutter_curve": None}
    try:
        cm = r.motion_blur_shutter_curve
        cm.initialize()
        xs = np.linspace(0.0, 1.0, 33)
        ys = np.array([cm.evaluate(cm.curves[0], float(x)) for x in xs])
        if np.ptp(ys) > 1e-4 and ys.max() > 0:
            out["shutter_curve"] = [float(y) for y in np.clip(ys, 0.0, None)]
    except Exception:  # noqa: BLE001 - the curve is optional
        pass
    return out


@contextlib.contextmanager
def no_cyclic_gc():
    """Python's cyclic garbage collector paused: exports hold thousands of small tracks and arrays, which
    it would otherwise rescan again and again (nothing of them forms reference cycles)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def export_frame(depsgraph, frame_set, report=None, camera_model_matrix=None,
                 is_cancelled=None, stats=None, progress=None, write_exr=None, on_cleanup=None, view=None,
                 motion_blur=True, instance_all=False, kept=None):
    """Sample and export the current frame of ``depsgraph``: an :class:`ExportedScene`.

    frame_set(frame, subframe) re-evaluates the depsgraph (RenderEngine.frame_set
    inside render()); the frame is restored before returning. Returns None when
    cancelled. Raises RenderError for scenes that cannot be rendered.

    Packed and generated images are written to temporary files: ``ex.cleanup()`` removes them
    (the caller does, after the render); on errors and cancels they are removed here, and
    ``on_cleanup(directory)`` is told which directory was removed. ``write_exr(path, pixels)`` writes those
    files (the native module's ``write_image``; the sync does not import it).

    ``view`` (a :func:`sync.camera.view_camera` dict) renders a viewport's view instead of the scene
    camera (which then need not exist); ``motion_blur=False`` samples the shutter centre only;
    ``instance_all`` makes every rigid mesh an instance of its own prototype (the viewport's layout,
    :func:`sync.objects.sync_tracks`); ``kept``: the viewport's meshes kept between syncs
    (:func:`motion.sampler.sample_scene`; with ``motion_blur=False`` only).
    """
    if kept is not None and motion_blur:
        raise ValueError("kept meshes are for exports without motion blur (one evaluation)")
    with no_cyclic_gc():
        return _export_with_temp_images(depsgraph, frame_set, report, camera_model_matrix, is_cancelled, stats,
                                        progress, write_exr, on_cleanup or (lambda directory: None), view,
                                        motion_blur, instance_all, kept)


def _export_with_temp_images(depsgraph, frame_set, report, camera_model_matrix, is_cancelled, stats, progress,
                             write_exr, on_cleanup, view, motion_blur, instance_all=False, kept=None):
    """:func:`_export_frame` with the material table whose temporary image files are removed on failure."""
    report = report or (lambda level, msg: print("STBVH %s: %s" % (level, msg)))
    mats = material.MaterialTable(report, write_exr=write_exr)
    try:
        ex = _export_frame(depsgraph, frame_set, report, camera_model_matrix, is_cancelled, stats, progress, mats,
                           view, motion_blur, instance_all, kept)
    except BaseException:
        on_cleanup(mats.cleanup())
        raise
    if ex is None:
        on_cleanup(mats.cleanup())
        return None
    ex.cleanup = mats.cleanup
    return ex


def _export_frame(depsgraph, frame_set, report, camera_model_matrix, is_cancelled, stats, progress, mats,
                  view=None, motion_blur=True, instance_all=False, kept=None):
    scene = depsgraph.scene
    cam_ob = scene.camera
    if view is not None:
        cam_ob = None  # the viewport's own view (in camera view, the caller built it from the camera)
    elif cam_ob is None:
        raise errors.RenderError("Scene '%s' has no active camera" % scene.name)
    elif cam_ob.type != "CAMERA":
        raise errors.RenderError("Active camera '%s' is not a camera object" % cam_ob.name)
    shutter = motion_times.shutter_from_scene(scene, depsgraph.view_layer)
    if not motion_blur:
        shutter.enabled = False
    ex = ExportedScene()

    def on_centre(dg):
        sc = dg.scene
        if view is not None:
            ex.camera = {k: v for k, v in view.items() if k != "matrix"}
            ex.camera_centre_matrix = np.asarray(view["matrix"], dtype=np.float64)
            if "dof" in view:
                ex.camera["dof"] = view["dof"]
            ex.lights = light_sync.lights(dg, report)
            ex.world, ex.environment = world_sync.world_light(sc.world, report, mats.images)
            return None
        cam_eval = cam_ob.original.evaluated_get(dg)
        ex.camera = camera_sync.camera_params(sc, cam_eval)
        if ex.camera["type"] not in ("PERSP", "ORTHO"):
            raise errors.RenderError("Camera '%s' is panoramic; STBVH renders perspective and orthographic "
                              "cameras only (Camera properties > Lens > Type)" % cam_ob.name)
        ex.camera_centre_matrix = motion_sampler.camera_matrix(cam_eval, camera_model_matrix)
        ex.camera["dof"] = camera_sync.camera_dof(cam_eval, ex.camera_centre_matrix)
        ex.lights = light_sync.lights(dg, report)
        ex.world, ex.environment = world_sync.world_light(sc.world, report, mats.images)
        return None

    if stats:
        stats("Sampling motion", "")
    t0 = time.perf_counter()

    def pixel_size(point):
        # Auto tolerances in pixels: the camera is known after the centre pass
        return camera_sync.pixel_size_fn(ex.camera, ex.camera_centre_matrix)(point)

    def sampling_progress(fraction, info):
        if progress is not None:
            progress(fraction)
        if stats:
            stats("Sampling motion", info)

    instance_rigid = getattr(scene.stbvh, "instance_rigid", True)

    def instanced(tr):  # what the loop below decides for rigid tracks: Auto measures its interpolation
        return instance_rigid and objects.is_rigid_instance(tr)

    res = motion_sampler.sample_scene(depsgraph, frame_set, shutter, camera_object=cam_ob,
                                      on_centre=on_centre, camera_model_matrix=camera_model_matrix,
                                      is_cancelled=is_cancelled, pixel_size=pixel_size,
                                      progress=sampling_progress, instanced=instanced, kept=kept)
    if res.cancelled:
        return None
    for w in res.warnings:
        report("WARNING", w)
    ex.settings["sampling_seconds"] = time.perf_counter() - t0
    ex.settings["shutter"] = {"frame": shutter.frame, "shutter": shutter.shutter,
                              "position": shutter.position, "enabled": shutter.enabled}
    if shutter.enabled:
        ex.settings["rolling_shutter"], ex.settings["rolling_shutter_duration"] = motion_times.rolling_shutter(scene)
    ex.sample_times = list(res.times)
    ex.frames = list(res.frames)
    ex.settings["shadow_terminator_geometry_offset"] = objects.terminator_offset(depsgraph, report)

    objects.sync_tracks(ex, res.tracks, mats, report, instance_rigid, instance_all)
    ex.materials = mats.params
    ex.textures = mats.textures
    ex.material_table = mats  # the viewport re-translates one edited material through it
    cam = res.camera
    if cam is None:  # a viewport's view: one matrix over the shutter
        ex.camera["matrices"] = ex.camera_centre_matrix[None].astype(np.float64)
        ex.camera["times"] = np.array([0.5], dtype=np.float64)
        ex.camera_steps = 1
        return ex
    ex.camera["matrices"] = np.stack(cam.matrices).astype(np.float64)
    ex.camera["times"] = np.asarray(cam.times, dtype=np.float64)
    ex.camera_steps = cam.chosen_steps
    return ex


def steps_summary(ex, limit=8):
    """The stats line: steps per object and vertex memory versus one fixed count for all."""
    if not ex.geometries:
        return "no geometry"
    items = sorted(ex.steps.items(), key=lambda kv: -kv[1])
    parts = ["%s %d" % kv for kv in items[:limit]]
    if len(items) > limit:
        parts.append("+%d more" % (len(items) - limit))
    fixed = max(ex.steps.values())
    baked = [g for g in ex.geometries if "instance" not in g]
    used = sum(g["positions"].nbytes for g in baked) + sum(p["positions"].nbytes for p in ex.prototypes)
    full = sum(g["num_vertices"] * 12 * fixed for g in ex.geometries)
    line = "Steps: %s | vertices %.2f MB (fixed %d steps: %.2f MB, saved %.2f MB)" % (
        ", ".join(parts), used / 2**20, fixed, full / 2**20, (full - used) / 2**20)
    instances = len(ex.geometries) - len(baked)
    if instances:
        samples = sum(g["steps"] for g in ex.geometries if "instance" in g)
        line += " | %d prototypes, %d instances, %d transform samples" % (len(ex.prototypes), instances, samples)
    return line


#: The per-class bounce limits the integrator honours: (renderer setting, Cycles' scene.cycles property).
#: Cycles' Volume Bounces is not among them (no volumes).
BOUNCE_LIMITS = (("diffuse_bounces", "diffuse_bounces"), ("glossy_bounces", "glossy_bounces"),
                 ("transmission_bounces", "transmission_bounces"),
                 ("transparent_bounces", "transparent_max_bounces"))
#: Cycles' defaults for them (3.4 and 4.5 alike), used when the Cycles add-on is disabled.
CYCLES_BOUNCE_DEFAULTS = {"diffuse_bounces": 4, "glossy_bounces": 4, "transmission_bounces": 12,
                          "transparent_max_bounces": 8}


#: Cycles' Light Paths settings the integrator honours: (renderer setting, Cycles' scene.cycles property,
#: Cycles' default, used when the Cycles add-on is disabled; 3.4 and 4.5 alike). The light threshold goes
#: through compat.light_sampling_threshold (4.x's light tree turns it off).
LIGHT_PATHS = (("filter_glossy", "blur_glossy", 1.0), ("caustics_reflective", "caustics_reflective", True),
               ("caustics_refractive", "caustics_refractive", True),
               ("light_threshold", "light_sampling_threshold", 0.01),
               ("clamp_direct", "sample_clamp_direct", 0.0), ("clamp_indirect", "sample_clamp_indirect", 10.0))


def light_path_settings(cy):
    """The renderer's Light Paths settings (LIGHT_PATHS) from the scene's Cycles settings ``cy``, or Cycles'
    defaults where ``cy`` is None or lacks one (Cycles' add-on disabled)."""
    out = {}
    for ours, theirs, default in LIGHT_PATHS:
        if ours == "light_threshold":
            out[ours] = compat.light_sampling_threshold(cy)
        elif cy is None or not hasattr(cy, theirs):
            out[ours] = default
        else:
            out[ours] = type(default)(getattr(cy, theirs))
    return out


def render_settings(scene, view_layer=None):
    """The render settings of the scene (STBVH's, Cycles' bounce limits, the film) for the renderer.

    ``view_layer``: the final render's layer (its passes; adaptive sampling and the time limit apply to final
    renders only). None (the Rendered viewport) keeps a fixed sample count and no time limit: viewport
    adaptive sampling, Cycles' separate viewport settings, is not built yet."""
    s = scene.stbvh
    out = {"samples": int(s.samples), "max_bounces": int(s.max_bounces), "seed": int(s.seed),
           "threads": int(s.threads), "texture_differentials": bool(s.texture_differentials)}
    if view_layer is not None:
        out.update(adaptive_settings(s))
    cy = getattr(scene, "cycles", None)  # Cycles' per-class bounce limits, when its add-on is enabled
    for ours, theirs in BOUNCE_LIMITS:
        if cy is not None and hasattr(cy, theirs):
            out[ours] = int(getattr(cy, theirs))
        else:  # without the Cycles add-on: Cycles' defaults
            out[ours] = CYCLES_BOUNCE_DEFAULTS[theirs]
    out.update(light_path_settings(cy))
    out.update(film_settings(scene))
    out["tilt_diffuse_normals"] = compat.tilts_diffuse_normals()
    out["microfacet_bump_shadowing"] = compat.microfacet_bump_shadowing()
    if view_layer is not None:
        out["aovs"] = bool(view_layer.use_pass_z or view_layer.use_pass_normal)
        out["denoising_features"] = bool(getattr(s, "use_denoising", False) or denoising_passes(view_layer))
    return out


def adaptive_settings(s):
    """Cycles' adaptive sampling and time limit from ``scene.stbvh`` (the renderer's settings keys).

    As Cycles' ``Integrator::get_adaptive_sampling``: a Noise Threshold of 0 is automatic,
    max(0.001, 1 / samples); Min Samples 0 is automatic (the renderer computes it from the threshold).
    """
    out = {"adaptive_threshold": 0.0, "adaptive_min_samples": 0,
           "adaptive_bright_linear": compat.adaptive_bright_linear(),
           "time_limit": float(getattr(s, "time_limit", 0.0))}
    if getattr(s, "use_adaptive_sampling", False):
        threshold = float(s.adaptive_threshold)
        if threshold <= 0.0:
            threshold = max(0.001, 1.0 / max(int(s.samples), 1))
        out["adaptive_threshold"] = threshold
        out["adaptive_min_samples"] = int(s.adaptive_min_samples)
    return out


#: Samples of material, world and light previews. Blender's preview scene is its own (preview.blend), so
#: the artist's scene.stbvh settings do not reach it; Cycles' preview renders also take theirs from it.
PREVIEW_SAMPLES = 16
#: Previews are denoised when OIDN loads, as Cycles' previews are.
PREVIEW_DENOISE = True


def preview_settings(settings):
    """The render settings of an ``is_preview`` render: PREVIEW_SAMPLES samples, the Cycles bounces, the
    denoising guides when PREVIEW_DENOISE, short progressive passes so a cancel (Blender restarting the
    preview after an edit) stops the render quickly."""
    return {"samples": PREVIEW_SAMPLES, "max_bounces": min(int(settings.get("max_bounces", 12)), 12),
            "denoising_features": PREVIEW_DENOISE, "pass_seconds": 0.05}


def denoising_passes(view_layer):
    """True when the view layer asks for Cycles' Denoising Data passes (its own switch, when Cycles is enabled)."""
    cy = getattr(view_layer, "cycles", None)
    return bool(cy is not None and getattr(cy, "denoising_store_passes", False))


def sample_count_pass(view_layer):
    """True when the view layer asks for Cycles' Debug Sample Count pass (samples per pixel / max samples)."""
    cy = getattr(view_layer, "cycles", None)
    return bool(cy is not None and getattr(cy, "pass_debug_sample_count", False))
