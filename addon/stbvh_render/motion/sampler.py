"""Motion sampling: every object at its own step count, in one pass over time.

Shutter time tau in [0, 1] maps to the frame

    frame(tau) = f + delta + (2 tau - 1) * shutter / 2

with f the current frame (plus subframe), ``shutter`` Blender's
``render.motion_blur_shutter`` in frames and delta = +shutter/2 (START),
0 (CENTER), -shutter/2 (END), exactly as Cycles' ``BlenderSync::sync_motion``.
An object with n >= 2 steps owns the times tau_k = k / (n - 1); n = 1 is the
shutter centre tau = 0.5.

The sampler first evaluates the shutter centre (topology, materials, lights,
instances), then visits the sorted union of every object's and the camera's
times, calling ``frame_set(floor, fraction)`` once per time (Blender clamps a
negative subframe, so the split is floor and fraction), and restores the
frame at the end (the centre needs no frame_set when the depsgraph is at it
already, the shutter centred on the current frame: three evaluations for
three steps, as Cycles). Each object records only the times it owns: its world
matrix per step and, with deformation blur, its object-space vertices per
step. Rigid meshes become instances with these matrices as transform samples.
A deforming triangle mesh is split (:class:`SplitMotion`, as Cycles does):
object-space vertex steps (its prototype) and transform samples on top, each
level with its own count; :meth:`Track.bake` combines both into world-space
positions [steps, V, 3] where a mesh is baked instead.

Auto steps: the object is sampled on a probe grid of its ``auto_max_steps``
dense times (9 of 33 first, refined where the choice needs it, up to every
dense time: motion/auto.py, in extra passes over the times the refined
objects alone own); the chosen count is the fewest n whose n equidistant
samples (a subset of the probe grid) give a piecewise-linear path within the
tolerance of every probe sample, for every vertex (for rigid motion the corners of the object-space
bounding box bound every vertex, since the error is affine in the point).
Where the renderer interpolates transforms instead (instances: decomposed,
slerped rotation; motion/transform_fit.py), the fit measured is that interpolation
of the n samples, not chords: a wheel at constant angular speed needs 2.
A split mesh chooses both levels so: the transform on the box corners of all
its vertex steps, the vertex steps on the object-space path scaled by each
time's matrix (so a walker that travels along an arc needs few vertex steps;
the arc's chords are paid in transform samples of 64 bytes).

Particle hair (sync/hair.py) becomes one more Track per hair system of an instance, keyed by the instance key
plus the system's name: its strands in the object's space are read again at every step, found even when
the emitter itself is hidden (``show_particles`` without ``show_self``). Strands equal to the centre's up to
``co_hair``'s rounding (hair riding on its emitter) leave the track rigid, so it becomes an instance of one
curve prototype with transform motion; hair that moves in the object's space is deforming.

No per-vertex or per-object Python loops where Blender offers arrays: vertices
come through ``foreach_get`` (sync/mesh.py), the world matrices of all objects
that are no instances through one ``foreach_get`` per time, and everything
else is numpy.
"""

import time

import numpy as np

from .. import compat
from ..sync import hair
from ..sync import mesh as mesh_sync
from . import auto as motion_auto
from . import plan as motion_plan
from . import times as motion_times
from . import tracks as motion_tracks


#: Object types whose geometry is exported as triangles.
GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES"}


def instance_key(inst):
    """Stable key of a depsgraph object instance (parent, persistent id, object)."""
    ob = inst.object
    if inst.is_instance:
        parent = inst.parent.original.name_full if inst.parent is not None else ""
        return (parent, tuple(inst.persistent_id), ob.original.name_full)
    return ("", (), ob.original.name_full)


def _matrix(m):
    return np.array(m, dtype=np.float64).reshape(4, 4)


def object_names(depsgraph):
    """The names of the depsgraph's evaluated objects, in its order (the index of :func:`object_matrices`)."""
    return [o.name_full for o in depsgraph.objects]


def object_matrices(depsgraph, names):
    """World matrices float64 [N, 4, 4] of every evaluated object, read at once with ``foreach_get`` (no
    per-object Python), in the order of ``names``; None if the depsgraph's objects are no longer those."""
    objects = depsgraph.objects
    if len(objects) != len(names) or object_names(depsgraph) != names:
        return None
    flat = np.empty(len(names) * 16, np.float32)
    objects.foreach_get("matrix_world", flat)
    return flat.reshape(-1, 4, 4).transpose(0, 2, 1).astype(np.float64)  # Blender stores columns


def camera_matrix(cam_ob, model_matrix=None):
    """Camera-to-world matrix with the scale removed (camera looks down -Z)."""
    m = None
    if model_matrix is not None:
        try:
            m = _matrix(model_matrix(cam_ob))
        except Exception:  # noqa: BLE001 - fall back to the object matrix
            m = None
    if m is None:
        m = _matrix(cam_ob.matrix_world)
    n = np.linalg.norm(m[:3, :3], axis=0)
    m[:3, :3] /= np.where(n > 0, n, 1.0)
    return m


def is_deforming(ob, scene):
    """Whether an evaluated object's mesh may change within the shutter."""
    if ob.type != "MESH":
        return True
    if any(m.show_render for m in ob.modifiers):
        return True
    data = ob.data
    if getattr(data, "shape_keys", None) is not None:
        return True
    try:
        return bool(ob.original.is_deform_modified(scene, "RENDER"))
    except Exception:  # noqa: BLE001
        return False


def mesh_cache_key(ob, scene, deforming=None):
    """Which evaluated objects give the same MeshArrays: objects without modifiers or shape keys that use
    one mesh datablock and the same materials share it (one to_mesh for all of them, and one prototype);
    anything else is keyed by the object itself. ``deforming``: :func:`is_deforming`, if known."""
    data = ob.data.as_pointer() if ob.data is not None else 0
    if deforming is None:
        deforming = is_deforming(ob, scene)
    if ob.type == "MESH" and not deforming:
        return ("mesh", data, tuple(s.material.as_pointer() if s.material else 0 for s in ob.material_slots))
    return (ob.name_full, data)


class SampleResult:
    """What the sampler hands to the exporter/engine."""

    def __init__(self):
        self.tracks = []          # [Track], finished
        self.camera = None        # CameraTrack or None
        self.times = []           # sorted union of sample times (tau)
        self.frames = []          # the frames evaluated, in order
        self.warnings = []
        self.cancelled = False
        self.centre = None        # whatever on_centre returned


def ray_visibility(ob):
    """The renderer's visibility mask of an evaluated object from Blender's ray visibility (3.0+):
    camera, shadow, and indirect (diffuse, glossy or transmission); 0 = seen by no ray."""
    def flag(name):
        return compat.object_ray_visibility(ob, name)
    mask = motion_tracks.VISIBLE_CAMERA if flag("visible_camera") else 0
    mask |= motion_tracks.VISIBLE_SHADOW if flag("visible_shadow") else 0
    if flag("visible_diffuse") or flag("visible_glossy") or flag("visible_transmission"):
        mask |= motion_tracks.VISIBLE_INDIRECT
    return mask


def add_hair_tracks(tracks, inst, scene, shutter, render):
    """Add a Track per hair particle system of an evaluated instance (hair.py): curves in the object's
    space at its own steps, deforming (every step reads the strands) unless deformation blur is off."""
    ob = inst.object
    visibility = ray_visibility(ob)  # the emitter's ray visibility, as Cycles
    if not visibility:
        return
    key = instance_key(inst)
    parent_orig = inst.parent.original if (inst.is_instance and inst.parent is not None) else None
    settings = getattr(ob.original, "stbvh", None)
    for name in hair.hair_systems(ob, render):
        hkey = key + (name,)
        if hkey in tracks:
            continue
        mesh = hair.hair_arrays(ob, name, render)
        if mesh is None:
            continue
        plan = motion_plan.plan_for(ob.original, scene, shutter, parent_orig)  # one plan per track: Auto may resize it
        deform = plan.sample_count > 1 and (settings is None or settings.use_deform_blur)
        label = "%s/%s" % (key[2] if not key[0] else "%s/%s" % (key[0], key[2]), name)
        tr = motion_tracks.Track(hkey, label, plan, mesh, _matrix(inst.matrix_world), deform)
        tr.visibility = visibility
        tr.hair = (name, render)
        tracks[hkey] = tr


def hair_owners(wanted):
    """{instance key: [(hair track, step index)]} of the hair tracks among the tracks sampled at a time."""
    out = {}
    for key, (tr, i) in wanted.items():
        if getattr(tr, "hair", None) is not None:
            out.setdefault(key[:3], []).append((tr, i))
    return out


def record_hair(owned, inst):
    """Record one time sample of the hair tracks of an instance: its matrix and the strands' points."""
    for tr, i in owned:
        name, render = tr.hair
        matrix = _matrix(inst.matrix_world)
        verts = hair.hair_step(inst.object, name, render) if tr.deform and not tr.topology_changed else None
        if verts is not None and hair.same_strands(verts, tr.mesh.verts, matrix):
            verts = None  # the centre's strands: rigid so far
        tr.record(i, matrix, verts)


def time_owners(tracks, only_missing=False):
    """{time key: [(track, step index)]} of the tracks' grids (``only_missing``: the steps not recorded yet)."""
    owners = {}
    for tr in tracks:
        if tr.plan.sample_count <= 1:
            continue
        for i, k in enumerate(tr.time_keys()):
            if not only_missing or tr.matrices[i] is None:
                owners.setdefault(k, []).append((tr, i))
    return owners


def record_time(depsgraph, names, owned):
    """Record one evaluated time for the tracks that own it, ``owned`` [(track, step index)]: the matrices
    of objects of their own without vertex steps from one ``foreach_get``, the rest (instances, vertex
    steps, hair) through the depsgraph's instances."""
    by_matrix = [(tr, i) for tr, i in owned
                 if tr.object_index is not None and not (tr.deform and not tr.topology_changed)]
    matrices = object_matrices(depsgraph, names) if by_matrix else None
    if matrices is not None:
        for tr, i in by_matrix:
            tr.record(i, matrices[tr.object_index])
        done = {tr.key for tr, _ in by_matrix}
        wanted = {tr.key: (tr, i) for tr, i in owned if tr.key not in done}
    else:
        wanted = {tr.key: (tr, i) for tr, i in owned}
    hair_wanted = hair_owners(wanted)
    step_meshes = {}
    if not wanted:
        return
    for inst in depsgraph.object_instances:
        ob = inst.object
        if hair_wanted and inst.show_particles:
            record_hair(hair_wanted.get(instance_key(inst), ()), inst)
        if ob.type not in GEOMETRY_TYPES or not inst.show_self:
            continue
        key = instance_key(inst)
        hit = wanted.get(key)
        if hit is None:
            continue
        tr, i = hit
        step = (None, None)
        if tr.deform and not tr.topology_changed:
            ck = (ob.name_full, ob.data.as_pointer() if ob.data is not None else 0)
            step = step_meshes.get(ck)
            if step is None:
                step = mesh_sync.mesh_step(ob, depsgraph, normals=tr.wants_normals) or (None, None)
                step_meshes[ck] = step
        tr.record(i, _matrix(inst.matrix_world), *step)


def track_tolerance(tr, pixel_size):
    """An Auto track's tolerance in world units (None: its own, in world units already); PIXELS tolerances
    through ``pixel_size`` at the centre of its box."""
    if tr.plan.mode != "AUTO" or tr.plan.unit != "PIXELS" or pixel_size is None:
        return None
    centre = motion_tracks._apply(tr.centre_matrix, motion_tracks._box_corners(tr.mesh.verts)).mean(0) \
        if tr.mesh.verts.shape[0] else tr.centre_matrix[:3, 3]
    return tr.plan.tolerance * pixel_size(centre)


def refine_probe(tr, tolerance_world, instanced):
    """Whether an Auto track sampled at a probe grid needs a finer one (motion/auto.py); if so it is regridded
    to it (its recorded samples kept), and its new times are those with no matrix."""
    dense, grid = tr.plan.sample_count, len(tr.times)
    if grid >= dense:
        return False
    tr._fill()
    tr.invertible, tr.constant_matrices = motion_tracks.matrix_facts([tr.matrices])[0]
    tr.instanced = instanced
    choice = tr.auto_choice(tolerance_world, {})
    if choice is None or all(motion_auto.probe_verifies(dense, grid, steps) for steps, _ in choice):
        return False
    tr.regrid(motion_auto.refined_probe(dense, grid, max(steps for steps, _ in choice)))
    return True


def sample_scene(depsgraph, frame_set, shutter, camera_object=None, on_centre=None,
                 camera_model_matrix=None, is_cancelled=None, pixel_size=None, progress=None, instanced=None,
                 kept=None):
    """Sample every geometry instance and the camera over the shutter.

    depsgraph: the (render) depsgraph; frame_set(frame:int, subframe:float)
    re-evaluates it (``RenderEngine.frame_set`` inside render(); a scene
    frame_set in tests). ``on_centre(depsgraph)`` runs at the shutter centre
    (export lights, world, materials) and its result is kept as ``centre``.
    ``pixel_size(world_point)`` converts Auto tolerances given in pixels.
    ``progress(fraction, info)`` is told how far sampling is (per object in the centre pass, per
    time sample after it); ``is_cancelled()`` is asked every 64 objects and between time samples.
    ``instanced(track)`` says whether a rigid track will be an instance with interpolated transforms
    (Auto then measures that interpolation; None: every rigid track is baked along chords).
    ``kept`` (the Rendered viewport's viewport_cache.KeptMeshes): ``kept.get(inst)`` gives an object's
    MeshArrays from an earlier sync if it is still valid (else None: it is read), ``kept.put(inst, arrays)``
    keeps what was read; without motion blur only (one evaluation, the current frame).
    The original frame is restored before returning.
    """
    scene = depsgraph.scene
    res = SampleResult()
    restore = (scene.frame_current, scene.frame_subframe)
    moved = [False]  # whether a frame_set left the frame to restore
    mesh_cache = {}
    report = progress or (lambda fraction, info: None)
    cancelled = is_cancelled or (lambda: False)
    try:
        # -- centre: what exists, its topology, lights and materials ---------
        centre_frame = shutter.frame_of(0.5)
        if motion_times.split_frame(centre_frame) != motion_times.split_frame(restore[0] + restore[1]):
            # (at the current frame the depsgraph is evaluated there already, as Cycles)
            frame_set(*motion_times.split_frame(centre_frame))
            moved[0] = True
        res.frames.append(centre_frame)
        tracks = {}
        render = getattr(depsgraph, "mode", "VIEWPORT") == "RENDER"
        names = object_names(depsgraph)
        index_of = {n: i for i, n in enumerate(names)}
        centre_matrices = object_matrices(depsgraph, names)
        last_report = [0.0]

        def report_rarely(fraction, info, *args):  # the stats line costs milliseconds: at most 10 times a second
            now = time.perf_counter()
            if now - last_report[0] > 0.1:
                last_report[0] = now
                report(fraction, info % args)
        steps = motion_plan.scene_steps(scene)
        seen = 0
        for inst in depsgraph.object_instances:
            ob = inst.object
            if inst.show_particles and ob.type == "MESH" and len(ob.particle_systems):
                add_hair_tracks(tracks, inst, scene, shutter, render)  # even when the emitter is hidden
            if ob.type not in GEOMETRY_TYPES or not inst.show_self:
                continue  # show_self: hidden instancers and particle emitters
            key = instance_key(inst)
            if key in tracks:
                continue
            seen += 1
            if seen % 64 == 0 and cancelled():  # test_break costs a call into Blender: not per object
                res.cancelled = True
                return res
            visibility = ray_visibility(ob)
            if not visibility:
                continue
            report_rarely(0.0, "Sampling motion: centre, %d objects", len(tracks))
            is_instance = inst.is_instance
            parent = inst.parent if is_instance else None
            parent_orig = parent.original if parent is not None else None
            original = ob.original
            plan = motion_plan.plan_for(original, scene, shutter, parent_orig, steps)
            deforming = is_deforming(ob, scene)
            cache_key = mesh_cache_key(ob, scene, deforming)
            mesh = mesh_cache.get(cache_key)
            if mesh is None:
                mesh = kept.get(inst) if kept is not None else None
                if mesh is None:
                    mesh = mesh_sync.mesh_arrays(ob, depsgraph)
                mesh_cache[cache_key] = mesh
            if mesh is None:
                continue
            if kept is not None:
                kept.put(inst, mesh)
            settings = getattr(original, "stbvh", None)
            deform = (plan.sample_count > 1 and (settings is None or settings.use_deform_blur) and deforming)
            name = key[2] if not key[0] else "%s/%s" % (key[0], key[2])
            # Objects of their own (not instances) read their matrices from one foreach_get per time.
            index = index_of.get(ob.name_full) if not is_instance and centre_matrices is not None else None
            matrix = centre_matrices[index] if index is not None else _matrix(inst.matrix_world)
            tr = tracks[key] = motion_tracks.Track(key, name, plan, mesh, matrix, deform)
            tr.visibility = visibility
            tr.object_index = index
        cam_track = None
        cam_orig = camera_object.original if camera_object is not None else None
        if cam_orig is not None:
            cam_eval = cam_orig.evaluated_get(depsgraph)
            cam_plan = motion_plan.plan_for(cam_orig, scene, shutter)
            cam_track = motion_tracks.CameraTrack(cam_orig.name_full, cam_plan,
                                                  camera_matrix(cam_eval, camera_model_matrix))
        if on_centre is not None:
            res.centre = on_centre(depsgraph)

        res.warnings.extend(motion_auto.bound_auto_samples(tracks.values(), motion_auto.AUTO_DENSE_BUDGET))

        # -- Auto's probes: a coarse grid first (motion/auto.py) -----------------
        probing = [tr for tr in tracks.values() if tr.plan.mode == "AUTO" and tr.plan.sample_count > 2]
        for tr in probing:
            tr.regrid(motion_auto.first_probe(tr.plan.sample_count))

        # -- the union of all sample times ----------------------------------
        owners = time_owners(tracks.values())
        cam_owned = {}
        if cam_track is not None and cam_track.plan.sample_count > 1:
            for i, k in enumerate(cam_track.time_keys()):
                cam_owned[k] = i
                owners.setdefault(k, [])
        res.times = sorted(owners)

        # -- one evaluation per time ----------------------------------------
        def visit(keys, owners, cam_owned, span=(0.0, 1.0)):
            """Evaluate each time of ``keys`` once and record its owners (progress within ``span``); False
            when cancelled."""
            for n_done, k in enumerate(keys):
                if cancelled():
                    return False
                report(span[0] + (span[1] - span[0]) * n_done / len(keys),
                       "Sampling motion: time %d of %d, %d objects" % (n_done + 1, len(keys), len(owners[k])))
                if k == motion_times.time_key(0.5):
                    # the centre was evaluated first: reuse it
                    for tr, i in owners[k]:
                        if tr.deform:
                            tr.record(i, tr.centre_matrix, tr.mesh.verts, tr.mesh.corner_normals)
                        else:
                            tr.record(i, tr.centre_matrix)
                    if k in cam_owned:
                        cam_track.matrices[cam_owned[k]] = cam_track.centre_matrix
                    continue
                frame = shutter.frame_of(k)
                frame_set(*motion_times.split_frame(frame))
                moved[0] = True
                res.frames.append(frame)
                record_time(depsgraph, names, owners[k])
                if k in cam_owned:
                    cam_eval = cam_orig.evaluated_get(depsgraph)
                    cam_track.matrices[cam_owned[k]] = camera_matrix(cam_eval, camera_model_matrix)
            return True

        # (with probes, each pass reports within the next half of what is left: progress never goes back)
        span = (0.0, 0.5 if probing else 1.0)
        if not visit(res.times, owners, cam_owned, span):
            res.cancelled = True
            return res

        # -- Auto's refinements: finer probe grids where a choice needs them -------
        while probing:
            probing = [tr for tr in probing if refine_probe(tr, track_tolerance(tr, pixel_size), instanced)]
            owners = time_owners(probing, only_missing=True)
            span = (span[1], (span[1] + 1.0) / 2)
            if not visit(sorted(owners), owners, {}, span):
                res.cancelled = True
                return res
            res.times = sorted(set(res.times) | set(owners))
    finally:
        if moved[0]:
            frame_set(int(restore[0]), float(restore[1]))

    # -- finish: fill, Auto, collapse ---------------------------------------
    finish_cache = {}
    for tr in tracks.values():
        tr._fill()
    for tr, facts in zip(tracks.values(), motion_tracks.matrix_facts([tr.matrices for tr in tracks.values()])):
        tr.invertible, tr.constant_matrices = facts
    for tr in tracks.values():
        tr.instanced = instanced
        tr.finish(track_tolerance(tr, pixel_size), finish_cache)
        res.warnings.extend(tr.warnings)
        res.tracks.append(tr)
    if cam_track is not None:
        cam_track.finish()
    res.camera = cam_track
    return res
