"""The Rendered viewport: ``view_update`` syncs on the main thread, native threads build and refine the image
progressively, ``view_draw`` advances the render and draws the latest image.

As Cycles' ``BlenderSession`` serves viewport renders with the same ``BlenderSync`` as final ones, the
viewport syncs through ``sync.scene.export_frame`` with the view's own camera
(``sync.camera.view_camera``). The render (:class:`viewport_render.ViewportRender`) holds no Blender data: the
exported scene is numpy arrays and dicts, so deleting objects, undo or a new file never leave it reading
freed memory. Its builds and samples run on native threads that never run Python; ``view_draw`` pumps it
(the next step when one is done, the newest image) on the main thread. ``view_draw`` compares the view (view
and window matrices, perspective, region size, render border) and restarts the render with the new camera
on the same native scene (no re-sync, no rebuild); it draws the scene-linear float image (RGBA32F, no clamp
to half float) with ``gpu_extras.presets.draw_texture_2d``; Blender applies the display transform. While a
render runs, ``view_draw`` tags the next redraw.

The render is stopped (its native threads joined) before a new sync replaces its scene, when the engine is
freed (``free``, from ``RenderEngine.__del__``) and when the add-on is unregistered. Nothing here raises into
Blender: errors are printed and shown as the viewport's status.

Viewport Motion Blur samples the shutter as a final render does. Sampling sets the scene's frame, which
must not happen inside ``view_update`` (Blender is drawing): the viewport first shows the shutter centre,
then a one-shot ``bpy.app.timers`` callback samples the shutter between redraws and restarts the render
with it; the depsgraph update its own frame changes cause is skipped.
"""

import atexit
import time
import traceback
import weakref

import numpy as np

from . import native
from . import viewport_border
from . import viewport_cache
from . import viewport_edits
from . import viewport_render
from .sync import camera as camera_sync
from .sync import light as light_sync
from .sync import scene as scene_sync
from .sync import world as world_sync

#: Edits that cost what they change (a material re-translated alone, transforms re-placing instances); False
#: syncs the whole scene on every edit instead (the measurements' "before").
FAST_EDITS = True

#: Every live viewport state, so that unregistering the add-on stops their renders.
_STATES = weakref.WeakSet()
#: id(engine) -> its ViewState. Kept here, not on the engine: in ``__del__`` Blender has already invalidated
#: the engine's RNA pointer, so its attributes raise ReferenceError; ``id()`` still works.
_BY_ENGINE = {}
#: Renders started and ended (viewport_render.COUNTS; tests compare them).
COUNTS = viewport_render.COUNTS


def _report(level, message):
    print("STBVH viewport %s: %s" % (level, message))


class ViewState:
    """What one viewport engine instance keeps: the exported scene, its render, the view it renders,
    the uploaded texture. Pure Python (timers may hold it, never the engine)."""

    def __init__(self):
        self.ex = None
        self.thread = None
        self.view_key = None
        self.view = None
        self.settings = None
        self.texture = None
        self.texture_version = None
        self.size = None
        self.error = None
        self.centre = None          # centre_signature() after a motion sync: our own frame changes' updates
        self.motion_pending = False
        self.last_sync = None       # "full", "motion", "materials" or "lights": what the last update did
        self.busy = False           # a sync is running: Blender may call view_update inside our frame_set
        self.syncs = 0              # full exports of the scene
        self.edits = {"transform": 0, "materials": 0, "lights": 0}  # updates applied without a full export
        self.prototypes = None      # the prototypes' built BVHs (native.build_accel), kept across edits
        self.kept = viewport_cache.KeptMeshes()  # unchanged objects' meshes, kept across full syncs
        self.index = None           # viewport_edits.geometry_index of ex
        self.rect = None            # the rendered rectangle of the region (x, y, w, h): the render border
        self.denoise = None         # ViewportRender's denoise argument (None: Viewport Denoise off)
        self.started_at = None      # time.perf_counter() of the last (re)start (the timing tours read it)
        _STATES.add(self)

    def stop(self):
        """Stop the render (its native threads joined: the scene it renders may go away after this)."""
        t, self.thread = self.thread, None
        if t is not None:
            t.stop()
        return t

    def __del__(self):
        t = self.thread
        if t is not None:
            t.stop()  # collected without free()

    def free(self):
        """Stop the render, remove the exported scene's temporary files, drop the texture."""
        self.stop()
        if self.ex is not None:
            try:
                self.ex.cleanup()
            except Exception:  # noqa: BLE001
                pass
        self.ex = None
        self.prototypes = None
        self.index = None
        self.texture = None
        self.kept.clear()

    def start(self, accel=None):
        """(Re)start the render of the exported scene with the current view (a running one stopped first);
        ``accel`` None builds the top level again on the kept prototypes."""
        self.stop()
        if self.ex is None or self.view is None:
            return
        cam = {k: v for k, v in native.renderer_inputs(_camera_only(self.ex, self.view))[0].items()}
        self.thread = viewport_render.ViewportRender(self.ex, cam, self.settings, accel, prototypes=self.prototypes,
                                                     denoise=self.denoise).start()
        self.started_at = time.perf_counter()


def _camera_only(ex, view):
    """A shallow copy of ``ex`` whose camera is the view's (for :func:`native.renderer_inputs`)."""
    class _Ex:
        pass
    out = _Ex()
    out.__dict__.update(ex.__dict__)
    out.camera = dict({k: v for k, v in view.items() if k != "matrix"},
                      matrices=np.asarray(view["matrix"], np.float64)[None], times=np.array([0.5]))
    return out


def state_of(engine):
    """The engine's :class:`ViewState` (made on first use)."""
    state = _BY_ENGINE.get(id(engine))
    if state is None:
        state = _BY_ENGINE[id(engine)] = ViewState()
    return state


# ---------------------------------------------------------------------------
# The view
# ---------------------------------------------------------------------------

def view_key(context):
    """What restarts the render when it changes: the view and window matrices, the perspective, the region
    size, the render border (navigation calls only ``view_draw``, which compares it)."""
    region, rv3d = context.region, context.region_data
    return (tuple(tuple(r) for r in rv3d.view_matrix), tuple(tuple(r) for r in rv3d.window_matrix),
            rv3d.view_perspective, region.width, region.height,
            viewport_border.border_key(context, context.scene))


def view_of(engine, context, scene):
    """(camera dict, rect): the camera (:func:`sync.camera.view_camera`) of the rendered rectangle ``rect``
    (x, y, w, h in region pixels: the render border, else the whole region) at the engine's preview pixel
    size."""
    region, rv3d, space = context.region, context.region_data, context.space_data
    rect = viewport_border.border_rect(context, scene)
    window = rv3d.window_matrix
    full = (0, 0, region.width, region.height)
    if rect is not None:
        window = viewport_border.sub_window(window, region.width, region.height, rect)
    x, y, rw, rh = rect or full
    px = max(1, int(engine.get_preview_pixel_size(scene)))
    w, h = max(1, rw // px), max(1, rh // px)
    if rv3d.view_perspective == "CAMERA" and scene.camera is not None and scene.camera.type == "CAMERA":
        cam = scene.camera.data
        view = camera_sync.view_camera(window, rv3d.view_matrix, w, h, cam.clip_start, cam.clip_end)
    elif rv3d.is_perspective:
        view = camera_sync.view_camera(window, rv3d.view_matrix, w, h, space.clip_start, space.clip_end)
    else:
        view = camera_sync.view_camera(window, rv3d.view_matrix, w, h, 0.0, space.clip_end,
                                       ortho_back=0.5 * space.clip_end)
    return view, rect or full


def denoise_of(scene):
    """ViewportRender's ``denoise`` argument: Viewport Denoise and its Start Sample, or None when off."""
    s = scene.stbvh
    if not getattr(s, "use_preview_denoising", False):
        return None
    return {"start_sample": int(getattr(s, "preview_denoising_start_sample", 1)), "prefilter": False}


def viewport_settings(scene):
    """The renderer settings of a viewport render: the scene's, Viewport Samples, short passes, no AOVs."""
    s = scene_sync.render_settings(scene, None)
    s["samples"] = int(scene.stbvh.viewport_samples)
    s["pass_seconds"] = viewport_render.PASS_SECONDS
    s["aovs"] = False
    s["memory_limit"] = native.memory_limit_bytes(int(scene.stbvh.memory_limit))
    return s


# ---------------------------------------------------------------------------
# view_update: what changed
# ---------------------------------------------------------------------------

#: ID types whose updates never change the image.
_IGNORED = {"Screen", "WindowManager", "WorkSpace", "Window", "Brush", "Palette", "Text"}


def needs_sync(depsgraph):
    """Whether ``depsgraph.updates`` holds a change that alters the image: geometry, transform or shading of
    an object, or any update of a material, world, light, image, node tree, collection or the scene."""
    for u in depsgraph.updates:
        kind = type(u.id).__name__
        if kind in _IGNORED:
            continue
        if kind == "Object" and not (u.is_updated_geometry or u.is_updated_transform or u.is_updated_shading):
            continue  # selection
        return True
    return False


def changed_materials(depsgraph, table):
    """The edited materials when an update changes nothing but materials the table holds (node trees and the
    shading of objects using them may be listed too); None when anything else changed."""
    if table is None:
        return None
    out = []
    for u in depsgraph.updates:
        kind = type(u.id).__name__
        if kind in _IGNORED or kind == "ShaderNodeTree":
            continue
        if kind == "Object" and not (u.is_updated_geometry or u.is_updated_transform):
            continue
        if kind == "Material" and u.id.original.name_full in table.index:
            out.append(u.id.original)
            continue
        return None
    return out or None


def resync_materials(state, materials):
    """Translate the edited materials again and restart on the same native scene; False if one of them
    changed its corner attributes (a full sync is needed)."""
    table = state.ex.material_table
    if not all(table.update(m) for m in materials):
        return False
    t = state.stop()
    state.ex.materials = table.params
    state.ex.textures = table.textures
    state.last_sync = "materials"
    state.edits["materials"] += 1
    state.start(accel=t.accel if t is not None else None)
    return True


def lights_only(depsgraph):
    """Whether the updates change nothing but lights and the world (their data, node trees, the light
    objects' transforms): the native scene stays, the lights are read again."""
    any_update = False
    for u in depsgraph.updates:
        kind = type(u.id).__name__
        if kind in _IGNORED or kind == "ShaderNodeTree":
            continue
        if kind in ("Light", "World") or (kind == "Object" and u.id.type == "LIGHT"):
            any_update = True
            continue
        if kind == "Object" and not (u.is_updated_geometry or u.is_updated_transform or u.is_updated_shading):
            continue
        if kind == "Scene" and not any(type(v.id).__name__ not in ("Light", "World", "Object", "Scene",
                                                                    "ShaderNodeTree") for v in depsgraph.updates):
            continue  # the scene is listed with its world
        return False
    return any_update


def resync_lights(state, depsgraph):
    """Read the lights and the world again and restart on the same native scene."""
    table = state.ex.material_table
    t = state.stop()
    state.ex.lights = light_sync.lights(depsgraph, _report)
    state.ex.world, state.ex.environment = world_sync.world_light(
        depsgraph.scene.world, _report, table.images if table is not None else None)
    if table is not None:
        state.ex.textures = table.textures
    state.last_sync = "lights"
    state.edits["lights"] += 1
    state.start(accel=t.accel if t is not None else None)


def replace_transforms(state, depsgraph):
    """A transform-only edit: the moved objects' instances re-placed (baked ones moved alone), the lights
    read again when one moved, and the render restarted on the kept prototypes (only the top level of the
    STBVH is built). False when the export cannot be moved in place (a full sync follows)."""
    t = state.stop()
    moved = viewport_edits.replace_transforms(state.ex, depsgraph, state.index)
    if moved is None:
        return False
    if any(type(u.id).__name__ == "Object" and u.id.type == "LIGHT" for u in depsgraph.updates):
        state.ex.lights = light_sync.lights(depsgraph, _report)
    elif moved == (0, 0):  # a camera, an empty: nothing in the image moved
        state.start(accel=t.accel if t is not None else None)
        return True
    state.last_sync = "transform"
    state.edits["transform"] += 1
    state.start()  # the top level is built again (natively), the prototypes are kept
    return True


def _no_frame_set(frame, subframe=0.0):
    raise RuntimeError("the viewport sync must not change the frame")


def sync(state, depsgraph, motion_blur=False, frame_set=_no_frame_set):
    """Export the depsgraph with the state's view (the render stopped first) and start the render.

    Without motion blur, the objects the updates leave unchanged keep their mesh arrays from the last sync and
    their prototypes' built BVHs (:mod:`viewport_cache`): an added object is read and built alone, a deleted
    one costs a top-level build."""
    old = state.stop()
    scene = depsgraph.scene
    kept = None
    if motion_blur or not FAST_EDITS:
        state.kept.clear()
    else:
        state.kept.invalidate(depsgraph)
        kept = state.kept
    state.busy = True
    try:
        ex = scene_sync.export_frame(depsgraph, frame_set, report=_report, write_exr=native.write_exr,
                                     view=state.view, motion_blur=motion_blur, instance_all=not motion_blur,
                                     kept=kept)
    finally:
        state.busy = False
    if kept is not None:
        kept.prune()
    old_keys = state.ex.prototype_keys if state.ex is not None and kept is not None else None
    if state.ex is not None:
        state.ex.cleanup()
    del old
    state.prototypes = viewport_cache.reused_prototypes(old_keys, state.prototypes, ex.prototype_keys)
    state.ex = ex
    state.index = viewport_edits.geometry_index(ex)
    state.settings = viewport_settings(scene)
    state.denoise = denoise_of(scene)
    state.error = None
    state.last_sync = "motion" if motion_blur else "full"
    state.centre = None
    state.syncs += 1
    state.start()


def view_update(engine, context, depsgraph):
    """RenderEngine.view_update: a full sync the first time and after changes that alter the image."""
    state = state_of(engine)
    if state.busy:
        return  # called from inside our own sync's frame_set (motion blur sampling): nothing to do
    try:
        scene = depsgraph.scene
        first = state.ex is None
        if not first and own_frame_changes(state, depsgraph):
            return  # the updates our own motion sampling caused: the centre is what was synced
        if not first and not needs_sync(depsgraph):
            return
        if not first:
            materials = changed_materials(depsgraph, state.ex.material_table) if FAST_EDITS else None
            if materials and resync_materials(state, materials):
                return
            motion = scene.stbvh.viewport_motion_blur and scene.render.use_motion_blur
            if lights_only(depsgraph) and not motion:
                resync_lights(state, depsgraph)  # (moving lights keep the full motion sync)
                return
            if FAST_EDITS and not motion and state.last_sync != "motion" and viewport_edits.transform_only(depsgraph) \
                    and replace_transforms(state, depsgraph):
                return
        state.view, state.rect = view_of(engine, context, scene)
        state.view_key = view_key(context)
        sync(state, depsgraph)
        if scene.stbvh.viewport_motion_blur and scene.render.use_motion_blur:
            _schedule_motion(state)
    except Exception as e:  # noqa: BLE001 - a viewport error must never reach Blender
        state.stop()
        state.error = "%s: %s" % (type(e).__name__, e)
        traceback.print_exc()


def _object_signature(ob):
    """What an evaluated object looks like at the current frame: its world matrix and, for meshes, the bytes of
    its vertex positions (a cheap digest)."""
    m = np.array(ob.matrix_world, dtype=np.float64).tobytes()
    verts = b""
    data = getattr(ob, "data", None)
    if ob.type == "MESH" and data is not None:
        co = np.empty(len(data.vertices) * 3, dtype=np.float32)
        data.vertices.foreach_get("co", co)
        verts = co.tobytes()
    return hash((m, verts))


def centre_signature(depsgraph):
    """(frame, {object name: signature}) of the depsgraph at the shutter centre, after a motion sync."""
    sc = depsgraph.scene
    return (sc.frame_current, sc.frame_subframe,
            {ob.name_full: _object_signature(ob) for ob in depsgraph.objects})


def own_frame_changes(state, depsgraph):
    """Whether the pending updates only replay the frame changes of our own motion sampling: the frame and
    every updated object are as they were synced (then nothing needs a sync). Anything else (a material, a
    world, an object that really changed) is not ours."""
    centre = state.centre
    if centre is None:
        return False
    sc = depsgraph.scene
    if (sc.frame_current, sc.frame_subframe) != centre[:2]:
        return False
    for u in depsgraph.updates:
        kind = type(u.id).__name__
        if kind in _IGNORED or kind in ("Scene", "Action"):
            continue
        if kind == "Object":
            ob = u.id
            if centre[2].get(ob.name_full) == _object_signature(ob):
                continue
        elif kind in ("Mesh", "Curve", "Armature") and not u.is_updated_shading:
            continue  # their objects are compared above
        return False
    return True


def _schedule_motion(state):
    """Sample the shutter between redraws (a one-shot timer), then restart the render with it."""
    import bpy
    if state.motion_pending:
        return
    state.motion_pending = True

    def run():
        state.motion_pending = False
        if state.view is None or state not in _STATES:
            return None
        try:
            scene = bpy.context.scene
            depsgraph = bpy.context.evaluated_depsgraph_get()
            before = scene.frame_current, scene.frame_subframe

            def frame_set(frame, subframe=0.0):
                scene.frame_set(int(frame), subframe=float(subframe))
            sync(state, depsgraph, motion_blur=True, frame_set=frame_set)
            if (scene.frame_current, scene.frame_subframe) != before:
                scene.frame_set(before[0], subframe=before[1])
            state.centre = centre_signature(depsgraph)
        except Exception as e:  # noqa: BLE001
            state.error = "%s: %s" % (type(e).__name__, e)
            traceback.print_exc()
        return None
    bpy.app.timers.register(run, first_interval=0.05)


# ---------------------------------------------------------------------------
# view_draw: restart on navigation, upload, draw
# ---------------------------------------------------------------------------

def view_draw(engine, context, depsgraph):
    """RenderEngine.view_draw: restart on a view change, draw the newest image, tag a redraw while it runs."""
    state = state_of(engine)
    try:
        key = view_key(context)
        if state.ex is not None and key != state.view_key and not state.busy:
            t = state.stop()
            state.view, state.rect = view_of(engine, context, depsgraph.scene)
            state.view_key = key
            state.start(accel=t.accel if t is not None else None)  # same scene: no rebuild
        t = state.thread
        if t is not None:
            t.pump()
        version, image = (None, None) if t is None else t.latest()[:2]
        _draw(state, context, (id(t), version), image)  # the previous image until the new render has one
        if t is not None:
            if t.error or t.denoise_error:
                state.error = t.error or t.denoise_error
            if t.running:
                engine.tag_redraw()
    except Exception as e:  # noqa: BLE001 - drop the image, never Blender
        state.error = "%s: %s" % (type(e).__name__, e)
        traceback.print_exc()


def _draw(state, context, version, image):
    """Upload ``image`` (when new) and draw the texture over the region; nothing before the first image."""
    import gpu
    from gpu_extras.presets import draw_texture_2d
    if image is not None and (state.texture is None or state.texture_version != version):
        h, w = image.shape[:2]
        buf = gpu.types.Buffer("FLOAT", w * h * 4, image.reshape(-1))
        state.texture = gpu.types.GPUTexture((w, h), format="RGBA32F", data=buf)
        state.texture_version = version
        state.size = (w, h)
    if state.texture is None:
        return
    x, y, w, h = state.rect or (0, 0, context.region.width, context.region.height)
    gpu.state.blend_set("ALPHA_PREMULT")
    draw_texture_2d(state.texture, (x, y), w, h)
    gpu.state.blend_set("NONE")


def free(engine):
    """RenderEngine.__del__: stop the render (its native threads joined), drop the scene (by ``id``: the engine's own
    attributes raise ReferenceError by now)."""
    state = _BY_ENGINE.pop(id(engine), None)
    if state is not None:
        state.free()


def free_all():
    """Stop every viewport render (unregistering the add-on, and at exit: a native thread still inside the
    native renderer when Python finalizes would abort Blender)."""
    for state in list(_STATES):
        state.free()
    _BY_ENGINE.clear()
    for t in list(viewport_render.RUNNING):
        t.stop()


def register():
    """Watch undo and redo (:func:`viewport_cache.on_undo`: the kept meshes are stale after them), in every
    file (a persistent handler)."""
    import bpy
    bpy.app.handlers.persistent(viewport_cache.on_undo)
    for handlers in (bpy.app.handlers.undo_post, bpy.app.handlers.redo_post):
        if viewport_cache.on_undo not in handlers:
            handlers.append(viewport_cache.on_undo)


def unregister():
    import bpy
    for handlers in (bpy.app.handlers.undo_post, bpy.app.handlers.redo_post):
        while viewport_cache.on_undo in handlers:
            handlers.remove(viewport_cache.on_undo)


atexit.register(free_all)
