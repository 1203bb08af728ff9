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

Auto steps: the object is sampled at ``auto_max_steps`` dense times; the
chosen count is the fewest n whose n equidistant samples (a subset of the
dense grid) give a piecewise-linear path within the tolerance of every dense
sample, for every vertex (for rigid motion the corners of the object-space
bounding box bound every vertex, since the error is affine in the point).
Where the renderer interpolates transforms instead (instances: decomposed,
slerped rotation; transform_fit.py), the fit measured is that interpolation
of the n samples, not chords: a wheel at constant angular speed needs 2.
A split mesh chooses both levels so: the transform on the box corners of all
its vertex steps, the vertex steps on the object-space path scaled by each
time's matrix (so a walker that travels along an arc needs few vertex steps;
the arc's chords are paid in transform samples of 64 bytes).

Particle hair (hair.py) becomes one more Track per hair system of an instance, keyed by the instance key
plus the system's name: its strands in the object's space are read again at every step, found even when
the emitter itself is hidden (``show_particles`` without ``show_self``). Strands equal to the centre's up to
``co_hair``'s rounding (hair riding on its emitter) leave the track rigid, so it becomes an instance of one
curve prototype with transform motion; hair that moves in the object's space is deforming.

No per-vertex or per-object Python loops where Blender offers arrays: vertices
come through ``foreach_get`` (export.py), the world matrices of all objects
that are no instances through one ``foreach_get`` per time, and everything
else is numpy.
"""

import math
import time

import numpy as np

from . import compat, export, hair, transform_fit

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
    """Shutter position START/CENTER/END (:func:`compat.shutter_position`)."""
    return compat.shutter_position(scene)


def shutter_from_scene(scene, view_layer=None):
    """The :class:`Shutter` of Blender's own motion blur settings."""
    enabled = bool(scene.render.use_motion_blur)
    enabled = enabled and compat.view_layer_motion_blur(view_layer)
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


_STEP_TIMES = {}


def step_times(n):
    """The n equidistant shutter times of an object with n steps (a fresh array; the grids are cached)."""
    n = max(1, int(n))
    times = _STEP_TIMES.get(n)
    if times is None:
        times = _STEP_TIMES[n] = np.array([0.5]) if n == 1 else np.linspace(0.0, 1.0, n)
    return times.copy()


def time_key(tau):
    return round(float(tau), TIME_DECIMALS)


_TIME_KEYS = {}


def step_time_keys(n):
    """[time_key(t) for t in step_times(n)] (cached; a fresh list)."""
    n = max(1, int(n))
    keys = _TIME_KEYS.get(n)
    if keys is None:
        keys = _TIME_KEYS[n] = [time_key(t) for t in step_times(n)]
    return list(keys)


def matrix_facts(tracks_matrices):
    """For each list of 4x4 matrices: (invertible, constant): whether all are finite with a linear part far
    from singular (usable instance transforms), and whether all equal the first. One array pass for all."""
    counts = [len(ms) for ms in tracks_matrices]
    if not sum(counts):
        return [(True, True)] * len(counts)
    m = np.array([x for ms in tracks_matrices for x in ms], np.float64)
    lin = m[:, :3, :3]
    scale = np.maximum(np.abs(lin).max(axis=(1, 2)), 1e-30) ** 3
    ok = np.isfinite(m).all(axis=(1, 2)) & (np.abs(np.linalg.det(np.nan_to_num(lin))) > 1e-12 * scale)
    bounds = np.cumsum([0] + counts)
    first = np.repeat(bounds[:-1], counts)
    same = (m == m[first]).all(axis=(1, 2))
    return [(bool(ok[a:b].all()), bool(same[a:b].all())) for a, b in zip(bounds[:-1], bounds[1:])]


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


def scene_steps(scene):
    """(default steps, override steps) of the scene's settings (3, 0 without the add-on's settings)."""
    scene_settings = getattr(scene, "stbvh", None)
    return getattr(scene_settings, "default_steps", 3), getattr(scene_settings, "override_steps", 0)


def plan_for(ob, scene, shutter, parent=None, steps=None):
    """The :class:`StepPlan` of an (original) object under the scene settings (``steps``: the scene's
    :func:`scene_steps`, read once by callers that plan many objects).

    Instances use the instancer's settings when their own object is left at
    the scene default.
    """
    if not shutter.enabled:
        return StepPlan("FIXED", 1)
    default, override = scene_steps(scene) if steps is None else steps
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


def piecewise_error_per_time(dense, n, centre=None, chunk=65536):
    """Largest distance at each dense time [D] between the dense path and its n-step piecewise-linear fit.

    ``dense``: [D, P, 3] positions at the D equidistant dense times.
    n = 1 compares with ``centre`` [P, 3] (the shutter centre sample). Points are
    processed ``chunk`` at a time, so temporaries stay small next to ``dense``.
    """
    D, P = dense.shape[0], dense.shape[1]
    worst = np.zeros(D)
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
        worst = np.maximum(worst, np.sqrt((diff * diff).sum(-1)).max(axis=1))
    return worst


def piecewise_error(dense, n, centre=None, chunk=65536):
    """Largest distance between the dense path [D, P, 3] and its n-step piecewise-linear fit (n = 1: the
    distance to ``centre``); see :func:`piecewise_error_per_time`."""
    return float(piecewise_error_per_time(dense, n, centre, chunk).max())


def fewest_steps(dense_count, error_of, tolerance):
    """(steps, error) with the fewest steps n (1, then the counts of :func:`auto_candidates`) whose
    ``error_of(n)`` is within ``tolerance``; (dense_count, None) if only every dense sample is."""
    if dense_count == 1:
        return 1, 0.0
    for n in [1] + auto_candidates(dense_count):
        if n == dense_count:
            break
        err = error_of(n)
        if err <= tolerance:
            return n, err
    return dense_count, None  # every dense sample kept: the tolerance could not be verified


def choose_auto_steps(dense, tolerance, centre=None):
    """(steps, error) with the fewest steps within ``tolerance``."""
    return fewest_steps(dense.shape[0], lambda n: piecewise_error(dense, n, centre if n == 1 else None),
                        tolerance)


#: Deforming triangle meshes are split into object-space vertex steps (their prototype) and transform
#: samples on top (an instance). False bakes them into world-space steps as before (comparisons, tests).
SPLIT_DEFORMATION = True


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


class SplitMotion:
    """A deforming mesh's motion in two levels: object-space vertex steps (``verts``/``normals`` per step,
    None = the centre mesh's, at ``vertex_times``) and transform samples on top (``matrices`` at
    ``transform_times``); each level's times are equidistant over the shutter ([0.5] = one sample)."""

    def __init__(self, transform_times, matrices, vertex_times, verts, normals):
        self.transform_times, self.matrices = transform_times, matrices
        self.vertex_times, self.verts, self.normals = vertex_times, verts, normals

    def __repr__(self):
        return "SplitMotion(%d vertex steps, %d transform samples)" % (len(self.verts), len(self.matrices))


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
        self.split = None                 # SplitMotion of a deforming mesh after finish(), else None
        self.object_index = None          # index in the depsgraph's objects (objects that are no instances)
        self.invertible = None            # every matrix an invertible (instance) transform; set by finish()
        self.constant_matrices = None     # every matrix the same; set by finish()
        self.instanced = None             # track -> whether a rigid track becomes an instance (Auto measures
                                          # the decomposed interpolation then); None = baked along chords

    def time_keys(self):
        """The keys of the times it samples (before finish: the grid of its plan)."""
        return step_time_keys(len(self.times))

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
        if not self.constant_matrices:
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

    def _transform_interpolated(self):
        """Whether the renderer will interpolate this track's matrices as decomposed transforms (an instance
        of a rigid prototype, as ``self.instanced`` decides) rather than bake its vertices along chords."""
        return (self.instanced is not None and all(v is None for v in self.verts) and bool(self.invertible)
                and self.instanced(self))

    def _can_split(self):
        return (SPLIT_DEFORMATION and self.mesh.kind == "triangles" and any(v is not None for v in self.verts)
                and self.invertible)

    def _auto_transform_steps(self, tol, cache):
        """Auto on the transform alone: the corners of the object-space box of every vertex step."""
        corners = cache.get(("box",) + tuple(id(v) for v in self.verts))
        if corners is None:
            lo = np.min([self._verts_at(i).min(axis=0) for i in range(len(self.verts))], axis=0)
            hi = np.max([self._verts_at(i).max(axis=0) for i in range(len(self.verts))], axis=0)
            corners = cache[("box",) + tuple(id(v) for v in self.verts)] = _box_corners(np.stack([lo, hi]))
        return self._auto_decomposed_steps(corners, tol)

    def _auto_decomposed_steps(self, corners, tol):
        """(steps, error) of Auto on transform samples as the renderer interpolates them (decomposed:
        lerped translation and scale, slerped rotation), the error over the object-space box ``corners``."""
        matrices = np.stack(self.matrices)
        decomposed = transform_fit.decompose(matrices)

        def error(n):
            if n == 1:
                return piecewise_error(np.stack([_apply(m, corners) for m in matrices]), 1,
                                       _apply(self.centre_matrix, corners))
            return transform_fit.decomposed_error(matrices, n, corners, decomposed)
        return fewest_steps(len(matrices), error, tol)

    def _auto_vertex_steps(self, tol, cache):
        """Auto on the object-space vertex steps alone, the error in world units: at each dense time the
        largest object-space distance times the largest stretch of that time's matrix (exact for rigid
        transforms). The object-space errors are cached by the vertex arrays' identity, so the copies of one
        deforming mesh (collection instances of an animated character) compute them once."""
        per_n = cache.setdefault(("vertex_error",) + tuple(id(v) for v in self.verts), {})
        stretch = np.array([np.linalg.norm(np.asarray(m, np.float64)[:3, :3], 2) for m in self.matrices])
        dense = []

        def error(n):
            if n not in per_n:
                if not dense:
                    dense.append(np.stack([self._verts_at(i) for i in range(len(self.verts))]))
                per_n[n] = piecewise_error_per_time(dense[0], n, self.mesh.verts if n == 1 else None)
            return float((per_n[n] * stretch).max())
        return fewest_steps(len(self.verts), error, tol)

    def _finish_split(self, tolerance_world, cache):
        """Object-space vertex steps and transform samples, each with its own count (Auto: each the fewest
        within the tolerance); the aligned lists keep the finest grid holding both, for :meth:`bake`."""
        n = len(self.matrices)
        if self.plan.mode == "AUTO" and n > 1:
            tol = self.plan.tolerance if tolerance_world is None else tolerance_world
            t_steps, t_err = self._auto_transform_steps(tol, cache)
            v_steps, v_err = self._auto_vertex_steps(tol, cache)
            if t_err is None or v_err is None:
                self.warnings.append(
                    "%s: Auto steps kept all %d dense samples; the tolerance %g may not hold "
                    "between them (raise Dense Samples)" % (self.name, n, tol))
            self.auto_error = None if t_err is None or v_err is None else max(t_err, v_err)
        else:
            t_steps, v_steps = (1 if self.constant_matrices else n), n

        def grid(k):
            return list(range(0, n, (n - 1) // (k - 1))) if k > 1 else None
        t_idx, v_idx = grid(t_steps), grid(v_steps)
        self.split = SplitMotion(
            transform_times=self.times[t_idx] if t_idx else np.array([0.5]),
            matrices=[self.matrices[i] for i in t_idx] if t_idx else [self.centre_matrix],
            vertex_times=self.times[v_idx] if v_idx else np.array([0.5]),
            verts=[self.verts[i] for i in v_idx] if v_idx else [None],
            normals=[self.normals[i] for i in v_idx] if v_idx else [None])
        strides = [(n - 1) // (k - 1) for k in (t_steps, v_steps) if k > 1]
        if strides:
            self._subset(list(range(0, n, math.gcd(*strides))))
        else:
            self.times, self.matrices, self.verts, self.normals = np.array([0.5]), [self.centre_matrix], [None], [None]
        self.chosen_steps = len(self.matrices)

    def finish(self, tolerance_world=None, cache=None):
        """Fill missing samples, choose Auto steps, collapse identical samples. ``cache``: a dict shared by
        the tracks of one sampling (deforming copies of one mesh reuse their vertex errors)."""
        self._fill()
        if self.invertible is None:  # sample_scene finds it for all tracks at once
            self.invertible, self.constant_matrices = matrix_facts([self.matrices])[0]
        n = len(self.matrices)
        if self._can_split():
            self._finish_split(tolerance_world, {} if cache is None else cache)
            return
        if self.plan.mode == "AUTO" and n > 1 and self._transform_interpolated() and self.mesh.verts.shape[0]:
            tol = self.plan.tolerance if tolerance_world is None else tolerance_world
            steps, self.auto_error = self._auto_decomposed_steps(_box_corners(self.mesh.verts), tol)
            if self.auto_error is None:
                self.warnings.append(
                    "%s: Auto steps kept all %d dense samples; the tolerance %g may not hold "
                    "between them (raise Dense Samples)" % (self.name, n, tol))
            if steps == 1:
                self.times, self.matrices, self.verts, self.normals = (
                    np.array([0.5]), [self.centre_matrix], [None], [None])
            else:
                self._subset(list(range(0, n, (n - 1) // (steps - 1))))
        elif self.plan.mode == "AUTO" and n > 1:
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
        return compat.object_ray_visibility(ob, name)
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
                 camera_model_matrix=None, is_cancelled=None, pixel_size=None, progress=None, instanced=None):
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
        if split_frame(centre_frame) != split_frame(restore[0] + restore[1]):
            frame_set(*split_frame(centre_frame))  # else the depsgraph is evaluated there already (as Cycles)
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
        steps = scene_steps(scene)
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
            plan = plan_for(original, scene, shutter, parent_orig, steps)
            deforming = is_deforming(ob, scene)
            cache_key = mesh_cache_key(ob, scene, deforming)
            mesh = mesh_cache.get(cache_key)
            if mesh is None:
                mesh = export.mesh_arrays(ob, depsgraph)
                mesh_cache[cache_key] = mesh
            if mesh is None:
                continue
            settings = getattr(original, "stbvh", None)
            deform = (plan.sample_count > 1 and (settings is None or settings.use_deform_blur) and deforming)
            name = key[2] if not key[0] else "%s/%s" % (key[0], key[2])
            # Objects of their own (not instances) read their matrices from one foreach_get per time.
            index = index_of.get(ob.name_full) if not is_instance and centre_matrices is not None else None
            matrix = centre_matrices[index] if index is not None else _matrix(inst.matrix_world)
            tr = tracks[key] = Track(key, name, plan, mesh, matrix, deform)
            tr.visibility = visibility
            tr.object_index = index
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
            moved[0] = True
            res.frames.append(frame)
            # Objects of their own without vertex steps: all matrices at once; the rest through the instances.
            by_matrix = [(tr, i) for tr, i in owners[k]
                         if tr.object_index is not None and not (tr.deform and not tr.topology_changed)]
            matrices = object_matrices(depsgraph, names) if by_matrix else None
            if matrices is not None:
                for tr, i in by_matrix:
                    tr.record(i, matrices[tr.object_index])
                done = {tr.key for tr, _ in by_matrix}
                wanted = {tr.key: (tr, i) for tr, i in owners[k] if tr.key not in done}
            else:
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
        if moved[0]:
            frame_set(int(restore[0]), float(restore[1]))

    # -- finish: fill, Auto, collapse ---------------------------------------
    finish_cache = {}
    for tr in tracks.values():
        tr._fill()
    for tr, facts in zip(tracks.values(), matrix_facts([tr.matrices for tr in tracks.values()])):
        tr.invertible, tr.constant_matrices = facts
    for tr in tracks.values():
        tol = None
        if tr.plan.mode == "AUTO" and tr.plan.unit == "PIXELS" and pixel_size is not None:
            centre = _apply(tr.centre_matrix, _box_corners(tr.mesh.verts)).mean(0) \
                if tr.mesh.verts.shape[0] else tr.centre_matrix[:3, 3]
            tol = tr.plan.tolerance * pixel_size(centre)
        tr.instanced = instanced
        tr.finish(tol, finish_cache)
        res.warnings.extend(tr.warnings)
        res.tracks.append(tr)
    if cam_track is not None:
        cam_track.finish()
    res.camera = cam_track
    return res
