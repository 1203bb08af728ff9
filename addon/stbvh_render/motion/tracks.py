"""Tracks: what the sampler records per object instance (world matrices and object-space vertex steps at
the times it owns), split into vertex steps and transform samples where a mesh deforms, and baked into
world-space positions where it is not instanced; the camera's own track.
"""

import math

import numpy as np

from . import transform_fit
from . import auto as motion_auto
from . import times as motion_times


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


#: Deforming triangle meshes are split into object-space vertex steps (their prototype) and transform
#: samples on top (an instance). False bakes them into world-space steps as before (comparisons, tests).
SPLIT_DEFORMATION = True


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
        self.mesh = mesh                  # mesh_sync.MeshArrays at the shutter centre
        self.centre_matrix = centre_matrix
        self.deform = deform              # sample vertices at every step
        n = plan.sample_count
        self.times = motion_times.step_times(n)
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
        return motion_times.step_time_keys(len(self.times))

    def regrid(self, samples):
        """Sample at ``samples`` equidistant times, keeping what was recorded at the times of the old grid
        (which must nest in the new one, or hold it: Auto's probe grids, motion/auto.py)."""
        old = len(self.times)
        if samples == old:
            return
        fields = (self.matrices, self.verts, self.normals)
        self.times = motion_times.step_times(samples)
        self.matrices, self.verts, self.normals = [None] * samples, [None] * samples, [None] * samples
        if samples > old:  # finer: the old samples land every `stride` slots
            stride = (samples - 1) // (old - 1) if old > 1 else 0
            pairs = [(i * stride, i) for i in range(old)] if old > 1 else [(samples // 2, 0)]
        else:  # coarser: every `stride`-th old sample
            stride = (old - 1) // (samples - 1)
            pairs = [(i, i * stride) for i in range(samples)]
        for new, src in pairs:
            self.matrices[new], self.verts[new], self.normals[new] = (f[src] for f in fields)

    def resize(self, samples):
        """Sample at `samples` equidistant times instead (before anything was recorded)."""
        self.plan.steps_requested = getattr(self.plan, "steps_requested", self.plan.steps)
        self.plan.steps = int(samples)
        self.times = motion_times.step_times(samples)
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
                return motion_auto.piecewise_error(np.stack([_apply(m, corners) for m in matrices]), 1,
                                                   _apply(self.centre_matrix, corners))
            return transform_fit.decomposed_error(matrices, n, corners, decomposed)
        return motion_auto.fewest_steps(len(matrices), error, tol)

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
                per_n[n] = motion_auto.piecewise_error_per_time(dense[0], n, self.mesh.verts if n == 1 else None)
            return float((per_n[n] * stretch).max())
        return motion_auto.fewest_steps(len(self.verts), error, tol)

    def auto_choice(self, tolerance_world=None, cache=None):
        """Auto's choice on the samples recorded so far, without changing the track: [(steps, error)] per
        level (a split mesh: transform samples, then vertex steps; else one level), error None where only
        every sample is within the tolerance; None when the track is no Auto track with samples to choose
        from. Call after :meth:`_fill` and with ``invertible``/``constant_matrices`` known (as
        :meth:`finish` and the sampler's probes do)."""
        n = len(self.matrices)
        if self.plan.mode != "AUTO" or n <= 1:
            return None
        cache = {} if cache is None else cache
        tol = self.plan.tolerance if tolerance_world is None else tolerance_world
        if self._can_split():
            return [self._auto_transform_steps(tol, cache), self._auto_vertex_steps(tol, cache)]
        if self._transform_interpolated() and self.mesh.verts.shape[0]:
            return [self._auto_decomposed_steps(_box_corners(self.mesh.verts), tol)]
        dense = self._dense_world()
        if dense.shape[1] == 0:
            return [(1, 0.0)]
        if any(v is not None for v in self.verts):
            centre = _apply(self.centre_matrix, self.mesh.verts)
        else:
            centre = _apply(self.centre_matrix, _box_corners(self.mesh.verts))
        return [motion_auto.choose_auto_steps(dense, tol, centre)]

    def _warn_unverified(self, choice, tolerance_world):
        """The warning when Auto kept every dense sample (the tolerance was not met below them)."""
        if any(err is None for _, err in choice):
            tol = self.plan.tolerance if tolerance_world is None else tolerance_world
            self.warnings.append(
                "%s: Auto steps kept all %d dense samples; the tolerance %g may not hold "
                "between them (raise Dense Samples)" % (self.name, len(self.matrices), tol))

    def _finish_split(self, choice):
        """Object-space vertex steps and transform samples, each with its own count (Auto: each the fewest
        within the tolerance, ``choice`` of :meth:`auto_choice`); the aligned lists keep the finest grid
        holding both, for :meth:`bake`."""
        n = len(self.matrices)
        if choice is not None:
            (t_steps, t_err), (v_steps, v_err) = choice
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
        choice = self.auto_choice(tolerance_world, cache)
        if choice is not None:
            self._warn_unverified(choice, tolerance_world)
        if self._can_split():
            self._finish_split(choice)
            return
        if choice is not None:
            steps, self.auto_error = choice[0]
            if steps == 1:
                self.times, self.matrices, self.verts, self.normals = (
                    np.array([0.5]), [self.centre_matrix], [None], [None])
            else:
                self._subset(list(range(0, n, (n - 1) // (steps - 1))))
        elif n > 1 and self._is_static():
            mid = n // 2
            self._subset([mid])
            self.times = np.array([0.5])
        self.chosen_steps = len(self.matrices)

    def share_steps(self, pairs):
        """Hold the views in ``pairs`` [(step array, equal view)] instead of those very step arrays (its
        deforming prototype's: the sync writes a mesh's vertex steps and normals into one array and points
        the tracks at it, so they are not held twice). Values are unchanged, so :meth:`bake` is too."""
        swap = {id(a): (a, v) for a, v in pairs}

        def swapped(items):
            out = []
            for x in items:
                hit = swap.get(id(x)) if x is not None else None
                out.append(hit[1] if hit is not None and hit[0] is x else x)
            return out
        self.verts, self.normals = swapped(self.verts), swapped(self.normals)
        if self.split is not None:
            self.split.verts, self.split.normals = swapped(self.split.verts), swapped(self.split.normals)

    def world_radii(self):
        """Curve radii in world units: object-space radii times the centre matrix's mean scale."""
        if self.mesh.radii is None:
            return None
        scale = abs(np.linalg.det(self.centre_matrix[:3, :3])) ** (1.0 / 3.0)
        return (self.mesh.radii * scale).astype(np.float32)

    def bake(self):
        """World-space positions float32 [steps, V, 3], each step written into the one array (no per-step
        list held beside a stacked copy)."""
        out = np.empty((len(self.matrices),) + self.mesh.verts.shape, np.float32)
        for i in range(len(self.matrices)):
            out[i] = _apply(self.matrices[i], self._verts_at(i))
        return out

    def bake_normals(self):
        """World-space corner normals float32 [steps, T, 3, 3] (the steps of :meth:`bake`), or None
        for a flat-shaded mesh; each step written into the one array."""
        if self.mesh.corner_normals is None:
            return None
        out = np.empty((len(self.matrices),) + self.mesh.corner_normals.shape, np.float32)
        for i in range(len(self.matrices)):
            out[i] = _apply_normals(self.matrices[i], self.normals[i] if self.normals[i] is not None
                                    else self.mesh.corner_normals)
        return out

    def __repr__(self):
        return "Track(%r, plan=%r, steps=%s)" % (self.name, self.plan, self.chosen_steps)


class CameraTrack:
    """Camera matrices (scale removed) at the camera's own steps."""

    def __init__(self, name, plan, centre_matrix):
        self.name = name
        self.plan = plan
        self.times = motion_times.step_times(plan.sample_count)
        self.matrices = [None] * plan.sample_count
        self.centre_matrix = centre_matrix
        self.chosen_steps = None

    def time_keys(self):
        return [motion_times.time_key(t) for t in self.times]

    def finish(self, tolerance_world=None):
        self.matrices = [m if m is not None else self.centre_matrix for m in self.matrices]
        n = len(self.matrices)
        # a unit box in front of the camera stands for what it sees
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (0, -2)], float)
        if self.plan.mode == "AUTO" and n > 1:
            dense = np.stack([_apply(m, corners) for m in self.matrices])
            steps, _ = motion_auto.choose_auto_steps(dense, self.plan.tolerance)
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


#: Ray kinds of the renderer (stbvh.VISIBLE_CAMERA, _SHADOW, _INDIRECT) as bits of a visibility mask.
VISIBLE_CAMERA, VISIBLE_SHADOW, VISIBLE_INDIRECT = 1, 2, 4
