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
frame at the end. Each object records only the times it owns: its world
matrix per step and, with deformation blur, its object-space vertices per
step. Both are kept apart until :meth:`Track.bake` combines them into
world-space positions [steps, V, 3] (a later two-level tree can carry rigid
motion as transforms instead).

Auto steps: the object is sampled at ``auto_max_steps`` dense times; the
chosen count is the fewest n whose n equidistant samples (a subset of the
dense grid) give a piecewise-linear path within the tolerance of every dense
sample, for every vertex (for rigid motion the corners of the object-space
bounding box bound every vertex, since the error is affine in the point).

Particle hair (hair.py) becomes one more Track per hair system of an instance, keyed by the instance key
plus the system's name: its strands in the object's space are read again at every step, found even when
the emitter itself is hidden (``show_particles`` without ``show_self``). Strands equal to the centre's up to
``co_hair``'s rounding (hair riding on its emitter) leave the track rigid, so it becomes an instance of one
curve prototype with transform motion; hair that moves in the object's space is deforming.

No per-vertex Python loops: vertices come through ``foreach_get`` (export.py)
and everything else is numpy.
"""

import math

import numpy as np

from . import export, hair

#: Sample times are compared after rounding to this many decimals.
TIME_DECIMALS = 9
#: Most bytes of object-space vertices that Auto's dense samples of deforming objects may hold at once;
#: above it the dense sample counts are lowered (with a warning) so that sampling memory stays bounded.
AUTO_DENSE_BUDGET = 2 << 30
#: Object types whose geometry is exported as triangles.
GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES"}


# ---------------------------------------------------------------------------
# Shutter and time mapping
# ---------------------------------------------------------------------------

class Shutter:
    """Maps shutter time tau in [0, 1] to a Blender frame.

    ``enabled`` False means a sharp image at ``frame`` (every object 1 step).
    """

    def __init__(self, frame, shutter=0.5, position="CENTER", enabled=True):
        self.frame = float(frame)
        self.shutter = float(shutter)
        self.position = position
        self.enabled = bool(enabled) and self.shutter > 0.0

    @property
    def delta(self):
        """Offset of the shutter centre from the current frame."""
        if not self.enabled:
            return 0.0
        return {"START": 0.5 * self.shutter, "END": -0.5 * self.shutter}.get(self.position, 0.0)

    def frame_of(self, tau):
        """Blender frame (float) of shutter time ``tau``."""
        if not self.enabled:
            return self.frame
        return self.frame + self.delta + (2.0 * float(tau) - 1.0) * 0.5 * self.shutter

    def __repr__(self):
        return "Shutter(frame=%g, shutter=%g, position=%s, enabled=%s)" % (
            self.frame, self.shutter, self.position, self.enabled)


def shutter_position(scene):
    """Shutter position START/CENTER/END: ``render`` in 4.x, ``scene.cycles`` in 3.4."""
    pos = getattr(scene.render, "motion_blur_position", None)
    if pos is None:
        cycles = getattr(scene, "cycles", None)
        pos = getattr(cycles, "motion_blur_position", None) if cycles is not None else None
    return pos or "CENTER"


def shutter_from_scene(scene, view_layer=None):
    """The :class:`Shutter` of Blender's own motion blur settings."""
    enabled = bool(scene.render.use_motion_blur)
    if view_layer is not None and hasattr(view_layer, "use_motion_blur"):
        enabled = enabled and bool(view_layer.use_motion_blur)
    frame = scene.frame_current + scene.frame_subframe
    return Shutter(frame, scene.render.motion_blur_shutter, shutter_position(scene), enabled)


def rolling_shutter_owner(scene):
    """Where the rolling-shutter settings live: ``scene.cycles`` with the Cycles add-on, else ``scene.stbvh``."""
    cycles = getattr(scene, "cycles", None)
    if cycles is not None and hasattr(cycles, "rolling_shutter_type"):
        return cycles
    return scene.stbvh


def rolling_shutter(scene):
    """(type "NONE" | "TOP", duration) of the scene's rolling shutter."""
    owner = rolling_shutter_owner(scene)
    return str(owner.rolling_shutter_type), float(owner.rolling_shutter_duration)


def split_frame(frame):
    """(integer frame, subframe in [0, 1)) as ``frame_set`` wants them."""
    base = math.floor(frame)
    sub = frame - base
    if sub >= 1.0:  # rounding
        base, sub = base + 1, 0.0
    return int(base), float(max(0.0, sub))


def step_times(n):
    """The n equidistant shutter times of an object with n steps."""
    if n <= 1:
        return np.array([0.5])
    return np.linspace(0.0, 1.0, int(n))


def time_key(tau):
    return round(float(tau), TIME_DECIMALS)


# ---------------------------------------------------------------------------
# Step plans
# ---------------------------------------------------------------------------

class StepPlan:
    """How many steps an object gets: fixed n, or Auto over a dense grid."""

    def __init__(self, mode, steps, tolerance=0.0, unit="WORLD"):
        self.mode = mode          # "FIXED" or "AUTO"
        self.steps = max(1, int(steps))  # fixed count, or dense sample count for AUTO
        self.tolerance = float(tolerance)
        self.unit = unit

    @property
    def sample_count(self):
        return self.steps

    def __repr__(self):
        if self.mode == "AUTO":
            return "StepPlan(AUTO, dense=%d, tol=%g %s)" % (self.steps, self.tolerance, self.unit)
        return "StepPlan(FIXED, %d)" % self.steps


def plan_for(ob, scene, shutter, parent=None):
    """The :class:`StepPlan` of an (original) object under the scene settings.

    Instances use the instancer's settings when their own object is left at
    the scene default.
    """
    if not shutter.enabled:
        return StepPlan("FIXED", 1)
    scene_settings = getattr(scene, "stbvh", None)
    default = getattr(scene_settings, "default_steps", 3)
    override = getattr(scene_settings, "override_steps", 0)
    s = getattr(ob, "stbvh", None)
    if override > 0:
        return StepPlan("FIXED", override if (s is None or s.use_motion_blur) else 1)
    if (s is None or s.steps_mode == "DEFAULT") and parent is not None:
        ps = getattr(parent, "stbvh", None)
        if ps is not None and ps.steps_mode != "DEFAULT":
            s = ps
    if s is None:
        return StepPlan("FIXED", default)
    if not s.use_motion_blur:
        return StepPlan("FIXED", 1)
    if s.steps_mode == "FIXED":
        return StepPlan("FIXED", s.steps)
    if s.steps_mode == "AUTO":
        return StepPlan("AUTO", max(2, s.auto_max_steps), s.auto_tolerance, s.auto_tolerance_unit)
    return StepPlan("FIXED", default)


def auto_candidates(dense):
    """Step counts whose equidistant times are a subset of ``dense`` samples."""
    segs = dense - 1
    return [n for n in range(2, dense + 1) if segs % (n - 1) == 0]


def piecewise_error(dense, n, centre=None, chunk=65536):
    """Largest distance between the dense path and its n-step piecewise-linear fit.

    ``dense``: [D, P, 3] world positions at the D equidistant dense times.
    n = 1 compares with ``centre`` [P, 3] (the shutter centre sample). Points are
    processed ``chunk`` at a time, so temporaries stay small next to ``dense``.
    """
    D, P = dense.shape[0], dense.shape[1]
    worst = 0.0
    for a in range(0, max(P, 1), chunk):
        part = dense[:, a:a + chunk]
        if part.shape[1] == 0:
            break
        if n == 1:
            c = centre[a:a + chunk] if centre is not None else part[D // 2]
            diff = part - c[None]
        else:
            stride = (D - 1) // (n - 1)
            keys = part[::stride]
            j = np.arange(D)
            seg = np.minimum(j // stride, n - 2)
            f = ((j - seg * stride) / float(stride)).astype(part.dtype)[:, None, None]
            diff = keys[seg] * (1 - f) + keys[seg + 1] * f - part
        worst = max(worst, float(np.sqrt((diff * diff).sum(-1)).max()))
    return worst


def choose_auto_steps(dense, tolerance, centre=None):
    """(steps, error) with the fewest steps within ``tolerance``."""
    D = dense.shape[0]
    if D == 1:
        return 1, 0.0
    err = piecewise_error(dense, 1, centre)
    if err <= tolerance:
        return 1, err
    for n in auto_candidates(D):
        if n == D:
            break
        err = piecewise_error(dense, n)
        if err <= tolerance:
            return n, err
    return D, None  # every dense sample kept: the tolerance could not be verified


# ---------------------------------------------------------------------------
# Tracks: one per object instance
# ---------------------------------------------------------------------------

def _apply(matrix, points):
    """World positions of object-space ``points`` [P,3] under a 4x4 ``matrix``, in the points' precision
    (float32 vertices stay float32: no float64 copies of vertex arrays)."""
    dtype = points.dtype if points.dtype in (np.float32, np.float64) else np.float64
    return points @ matrix[:3, :3].T.astype(dtype) + matrix[:3, 3].astype(dtype)


def _apply_normals(matrix, normals):
    """World-space unit normals of object-space ``normals`` [..., 3] (inverse transpose of ``matrix``)."""
    inv = np.linalg.inv(matrix[:3, :3]).astype(np.float32)
    n = normals @ inv  # row vectors: n_world^T = n^T M^-1
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1), n).astype(np.float32)


def _box_corners(verts):
    lo = verts.min(axis=0).astype(np.float64)
    hi = verts.max(axis=0).astype(np.float64)
    idx = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=bool)
    return np.where(idx, hi, lo)


class Track:
    """Motion of one object instance: matrices and object-space meshes per step."""

    def __init__(self, key, name, plan, mesh, centre_matrix, deform):
        self.key = key
        self.name = name
        self.plan = plan
        self.mesh = mesh                  # export.MeshArrays at the shutter centre
        self.centre_matrix = centre_matrix
        self.deform = deform              # sample vertices at every step
        n = plan.sample_count
        self.times = step_times(n)
        self.matrices = [None] * n
        self.verts = [None] * n           # object-space [V,3] float32 per step, None = centre mesh
        self.normals = [None] * n         # object-space corner normals [T,3,3] per step, None = centre
        self.warnings = []
        self.topology_changed = False
        self.auto_error = None
        self.chosen_steps = None
        self.visibility = VISIBLE_CAMERA | VISIBLE_SHADOW | VISIBLE_INDIRECT  # ray kinds that see it

    def time_keys(self):
        return [time_key(t) for t in self.times]

    def resize(self, samples):
        """Sample at `samples` equidistant times instead (before anything was recorded)."""
        self.plan.steps_requested = getattr(self.plan, "steps_requested", self.plan.steps)
        self.plan.steps = int(samples)
        self.times = step_times(samples)
        self.matrices = [None] * samples
        self.verts = [None] * samples
        self.normals = [None] * samples

    @property
    def wants_normals(self):
        """Whether deformed steps need their own corner normals (smooth meshes)."""
        return self.mesh.corner_normals is not None

    def record(self, index, matrix, verts=None, normals=None):
        self.matrices[index] = matrix
        if verts is not None:
            if self.topology_changed:
                return
            if verts.shape != self.mesh.verts.shape or (
                    normals is not None and normals.shape != self.mesh.corner_normals.shape):
                self.topology_changed = True
                self.warnings.append(
                    "%s: topology changes during the shutter (%d vs %d vertices); "
                    "using the centre mesh moved by its transforms" %
                    (self.name, verts.shape[0], self.mesh.verts.shape[0]))
                self.verts = [None] * len(self.verts)
                self.normals = [None] * len(self.normals)
                return
            self.verts[index] = verts
            self.normals[index] = normals

    # -- finishing ----------------------------------------------------------

    def _fill(self):
        self.matrices = [m if m is not None else self.centre_matrix for m in self.matrices]
        if self.topology_changed or not self.deform:
            self.verts = [None] * len(self.matrices)
            self.normals = [None] * len(self.matrices)
        elif all(v is None or np.array_equal(v, self.mesh.verts) for v in self.verts):
            # modifiers that do not move vertices (subdivision, ...): rigid motion only
            self.verts = [None] * len(self.matrices)
            self.normals = [None] * len(self.matrices)

    def _subset(self, indices):
        self.times = self.times[indices]
        self.matrices = [self.matrices[i] for i in indices]
        self.verts = [self.verts[i] for i in indices]
        self.normals = [self.normals[i] for i in indices]

    def _verts_at(self, i):
        v = self.verts[i]
        return self.mesh.verts if v is None else v

    def _is_static(self):
        m0 = self.matrices[0]
        for m in self.matrices[1:]:
            if not np.array_equal(m, m0):
                return False
        v0 = self._verts_at(0)
        for i in range(1, len(self.verts)):
            if self.verts[i] is not None or self.verts[0] is not None:
                if not np.array_equal(self._verts_at(i), v0):
                    return False
        return True

    def _dense_world(self):
        """World positions at every sample: all vertices if deforming, else box corners."""
        if any(v is not None for v in self.verts):
            return np.stack([_apply(self.matrices[i], self._verts_at(i))
                             for i in range(len(self.matrices))])
        if self.mesh.verts.shape[0] == 0:
            return np.zeros((len(self.matrices), 0, 3))
        corners = _box_corners(self.mesh.verts)
        return np.stack([_apply(m, corners) for m in self.matrices])

    def finish(self, tolerance_world=None):
        """Fill missing samples, choose Auto steps, collapse identical samples."""
        self._fill()
        n = len(self.matrices)
        if self.plan.mode == "AUTO" and n > 1:
            dense = self._dense_world()
            if dense.shape[1] == 0:
                steps = 1
                self.auto_error = 0.0
            else:
                tol = self.plan.tolerance if tolerance_world is None else tolerance_world
                if any(v is not None for v in self.verts):
                    centre = _apply(self.centre_matrix, self.mesh.verts)
                else:
                    centre = _apply(self.centre_matrix, _box_corners(self.mesh.verts))
                steps, self.auto_error = choose_auto_steps(dense, tol, centre)
                if self.auto_error is None:
                    self.warnings.append(
                        "%s: Auto steps kept all %d dense samples; the tolerance %g may not hold "
                        "between them (raise Dense Samples)" % (self.name, n, tol))
            if steps == 1:
                self.times = np.array([0.5])
                self.matrices = [self.centre_matrix]
                self.verts = [None]
                self.normals = [None]
            else:
                stride = (n - 1) // (steps - 1)
                self._subset(list(range(0, n, stride)))
        elif n > 1 and self._is_static():
            mid = n // 2
            self._subset([mid])
            self.times = np.array([0.5])
        self.chosen_steps = len(self.matrices)

    def world_radii(self):
        """Curve radii in world units: object-space radii times the centre matrix's mean scale."""
        if self.mesh.radii is None:
            return None
        scale = abs(np.linalg.det(self.centre_matrix[:3, :3])) ** (1.0 / 3.0)
        return (self.mesh.radii * scale).astype(np.float32)

    def bake(self):
        """World-space positions float32 [steps, V, 3]."""
        return np.stack([_apply(self.matrices[i], self._verts_at(i)).astype(np.float32)
                         for i in range(len(self.matrices))])

    def bake_normals(self):
        """World-space corner normals float32 [steps, T, 3, 3] (the steps of :meth:`bake`), or None
        for a flat-shaded mesh."""
        if self.mesh.corner_normals is None:
            return None
        return np.stack([_apply_normals(self.matrices[i], self.normals[i] if self.normals[i] is not None
                                        else self.mesh.corner_normals)
                         for i in range(len(self.matrices))])

    def __repr__(self):
        return "Track(%r, plan=%r, steps=%s)" % (self.name, self.plan, self.chosen_steps)


class CameraTrack:
    """Camera matrices (scale removed) at the camera's own steps."""

    def __init__(self, name, plan, centre_matrix):
        self.name = name
        self.plan = plan
        self.times = step_times(plan.sample_count)
        self.matrices = [None] * plan.sample_count
        self.centre_matrix = centre_matrix
        self.chosen_steps = None

    def time_keys(self):
        return [time_key(t) for t in self.times]

    def finish(self, tolerance_world=None):
        self.matrices = [m if m is not None else self.centre_matrix for m in self.matrices]
        n = len(self.matrices)
        # a unit box in front of the camera stands for what it sees
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (0, -2)], float)
        if self.plan.mode == "AUTO" and n > 1:
            dense = np.stack([_apply(m, corners) for m in self.matrices])
            steps, _ = choose_auto_steps(dense, self.plan.tolerance)
            if steps == 1:
                self.matrices, self.times = [self.centre_matrix], np.array([0.5])
            else:
                stride = (n - 1) // (steps - 1)
                idx = list(range(0, n, stride))
                self.matrices = [self.matrices[i] for i in idx]
                self.times = self.times[idx]
        elif n > 1 and all(np.array_equal(m, self.matrices[0]) for m in self.matrices):
            self.matrices, self.times = [self.matrices[n // 2]], np.array([0.5])
        self.chosen_steps = len(self.matrices)


# ---------------------------------------------------------------------------
# The sampler
# ---------------------------------------------------------------------------

def instance_key(inst):
    """Stable key of a depsgraph object instance (parent, persistent id, object)."""
    ob = inst.object
    if inst.is_instance:
        parent = inst.parent.original.name_full if inst.parent is not None else ""
        return (parent, tuple(inst.persistent_id), ob.original.name_full)
    return ("", (), ob.original.name_full)


def _matrix(m):
    return np.array(m, dtype=np.float64).reshape(4, 4)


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


def mesh_cache_key(ob, scene):
    """Which evaluated objects give the same MeshArrays: objects without modifiers or shape keys that use
    one mesh datablock and the same materials share it (one to_mesh for all of them, and one prototype);
    anything else is keyed by the object itself."""
    data = ob.data.as_pointer() if ob.data is not None else 0
    if ob.type == "MESH" and not is_deforming(ob, scene):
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


#: Ray kinds of the renderer (stbvh.VISIBLE_CAMERA, _SHADOW, _INDIRECT) as bits of a visibility mask.
VISIBLE_CAMERA, VISIBLE_SHADOW, VISIBLE_INDIRECT = 1, 2, 4


def bound_auto_samples(tracks, budget):
    """Lower the dense sample counts of deforming Auto tracks until their vertex samples fit `budget`
    bytes (largest meshes first, each to the next count whose steps nest in the old grid); warnings."""
    auto = [t for t in tracks if t.plan.mode == "AUTO" and t.deform and t.plan.sample_count > 2]

    def held():
        return sum(t.mesh.verts.nbytes * t.plan.sample_count for t in auto)
    warnings = []
    for tr in sorted(auto, key=lambda t: -t.mesh.verts.nbytes):
        if held() <= budget:
            break
        dense = tr.plan.sample_count
        while dense > 2 and held() > budget:
            dense = (dense - 1) // 2 + 1  # halve the segments: the coarser grid is a subset
            tr.resize(dense)
        warnings.append("%s: Auto keeps %d dense samples instead of %d so that sampling fits %d MiB; "
                        "the tolerance is checked on that grid" % (tr.name, dense, tr.plan.steps_requested,
                                                                    budget >> 20))
    return warnings


def ray_visibility(ob):
    """The renderer's visibility mask of an evaluated object from Blender's ray visibility (3.0+):
    camera, shadow, and indirect (diffuse, glossy or transmission); 0 = seen by no ray."""
    def flag(name):
        return bool(getattr(ob, name, True))
    mask = VISIBLE_CAMERA if flag("visible_camera") else 0
    mask |= VISIBLE_SHADOW if flag("visible_shadow") else 0
    if flag("visible_diffuse") or flag("visible_glossy") or flag("visible_transmission"):
        mask |= VISIBLE_INDIRECT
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
        plan = plan_for(ob.original, scene, shutter, parent_orig)  # one plan per track: Auto may resize it
        deform = plan.sample_count > 1 and (settings is None or settings.use_deform_blur)
        label = "%s/%s" % (key[2] if not key[0] else "%s/%s" % (key[0], key[2]), name)
        tr = Track(hkey, label, plan, mesh, _matrix(inst.matrix_world), deform)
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


def sample_scene(depsgraph, frame_set, shutter, camera_object=None, on_centre=None,
                 camera_model_matrix=None, is_cancelled=None, pixel_size=None, progress=None):
    """Sample every geometry instance and the camera over the shutter.

    depsgraph: the (render) depsgraph; frame_set(frame:int, subframe:float)
    re-evaluates it (``RenderEngine.frame_set`` inside render(); a scene
    frame_set in tests). ``on_centre(depsgraph)`` runs at the shutter centre
    (export lights, world, materials) and its result is kept as ``centre``.
    ``pixel_size(world_point)`` converts Auto tolerances given in pixels.
    ``progress(fraction, info)`` is told how far sampling is (per object in the centre pass, per
    time sample after it); ``is_cancelled()`` is asked between objects and between time samples.
    The original frame is restored before returning.
    """
    scene = depsgraph.scene
    res = SampleResult()
    restore = (scene.frame_current, scene.frame_subframe)
    mesh_cache = {}
    report = progress or (lambda fraction, info: None)
    cancelled = is_cancelled or (lambda: False)
    try:
        # -- centre: what exists, its topology, lights and materials ---------
        centre_frame = shutter.frame_of(0.5)
        frame_set(*split_frame(centre_frame))
        res.frames.append(centre_frame)
        tracks = {}
        render = getattr(depsgraph, "mode", "VIEWPORT") == "RENDER"
        for inst in depsgraph.object_instances:
            ob = inst.object
            if inst.show_particles and ob.type == "MESH" and len(ob.particle_systems):
                add_hair_tracks(tracks, inst, scene, shutter, render)  # even when the emitter is hidden
            if ob.type not in GEOMETRY_TYPES or not inst.show_self:
                continue  # show_self: hidden instancers and particle emitters
            key = instance_key(inst)
            if key in tracks:
                continue
            if cancelled():
                res.cancelled = True
                return res
            visibility = ray_visibility(ob)
            if not visibility:
                continue
            if len(tracks) % 64 == 0:
                report(0.0, "Sampling motion: centre, %d objects" % len(tracks))
            parent_orig = inst.parent.original if (inst.is_instance and inst.parent is not None) else None
            plan = plan_for(ob.original, scene, shutter, parent_orig)
            cache_key = mesh_cache_key(ob, scene)
            mesh = mesh_cache.get(cache_key)
            if mesh is None:
                mesh = export.mesh_arrays(ob, depsgraph)
                mesh_cache[cache_key] = mesh
            if mesh is None:
                continue
            settings = getattr(ob.original, "stbvh", None)
            deform = (plan.sample_count > 1 and (settings is None or settings.use_deform_blur)
                      and is_deforming(ob, scene))
            name = key[2] if not key[0] else "%s/%s" % (key[0], key[2])
            tracks[key] = Track(key, name, plan, mesh, _matrix(inst.matrix_world), deform)
            tracks[key].visibility = visibility
        cam_track = None
        cam_orig = camera_object.original if camera_object is not None else None
        if cam_orig is not None:
            cam_eval = cam_orig.evaluated_get(depsgraph)
            cam_plan = plan_for(cam_orig, scene, shutter)
            cam_track = CameraTrack(cam_orig.name_full, cam_plan,
                                    camera_matrix(cam_eval, camera_model_matrix))
        if on_centre is not None:
            res.centre = on_centre(depsgraph)

        res.warnings.extend(bound_auto_samples(tracks.values(), AUTO_DENSE_BUDGET))

        # -- the union of all sample times ----------------------------------
        owners = {}
        for tr in tracks.values():
            if tr.plan.sample_count <= 1:
                continue
            for i, k in enumerate(tr.time_keys()):
                owners.setdefault(k, []).append((tr, i))
        cam_owned = {}
        if cam_track is not None and cam_track.plan.sample_count > 1:
            for i, k in enumerate(cam_track.time_keys()):
                cam_owned[k] = i
                owners.setdefault(k, [])
        res.times = sorted(owners)

        # -- one evaluation per time ----------------------------------------
        for n_done, k in enumerate(res.times):
            if cancelled():
                res.cancelled = True
                return res
            report(n_done / len(res.times), "Sampling motion: time %d of %d, %d objects" % (
                n_done + 1, len(res.times), len(owners[k])))
            if k == time_key(0.5):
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
            frame_set(*split_frame(frame))
            res.frames.append(frame)
            wanted = {tr.key: (tr, i) for tr, i in owners[k]}
            hair_wanted = hair_owners(wanted)
            step_meshes = {}
            if wanted:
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
                            step = export.mesh_step(ob, depsgraph, normals=tr.wants_normals) or (None, None)
                            step_meshes[ck] = step
                    tr.record(i, _matrix(inst.matrix_world), *step)
            if k in cam_owned:
                cam_eval = cam_orig.evaluated_get(depsgraph)
                cam_track.matrices[cam_owned[k]] = camera_matrix(cam_eval, camera_model_matrix)
    finally:
        frame_set(int(restore[0]), float(restore[1]))

    # -- finish: fill, Auto, collapse ---------------------------------------
    for tr in tracks.values():
        tol = None
        if tr.plan.mode == "AUTO" and tr.plan.unit == "PIXELS" and pixel_size is not None:
            centre = _apply(tr.centre_matrix, _box_corners(tr.mesh.verts)).mean(0) \
                if tr.mesh.verts.shape[0] else tr.centre_matrix[:3, 3]
            tol = tr.plan.tolerance * pixel_size(centre)
        tr.finish(tol)
        res.warnings.extend(tr.warnings)
        res.tracks.append(tr)
    if cam_track is not None:
        cam_track.finish()
    res.camera = cam_track
    return res
