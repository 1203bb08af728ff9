"""Particle hair (hair particle systems rendered as paths) as round line segments, as Cycles exports it.

Cycles' ``ObtainCacheParticleData`` / ``ExportCurveSegments`` (``intern/cycles/blender/curves.cpp``) are
the model:

- the systems: PARTICLE_SYSTEM modifiers enabled for the depsgraph's mode (``show_render`` in a render,
  ``show_viewport`` otherwise) whose settings are ``type == 'HAIR'`` and ``render_type == 'PATH'``;
- the strands: the parents, then the children (``co_hair`` numbers children after the parents); when the
  system has children, only the children (Blender does not render the parents then);
- the points: ``2^steps + 1`` per strand (``render_step`` in a render, ``display_step`` otherwise; spiral
  kink adds ``kink_extra_steps``), read with ``ParticleSystem.co_hair`` in world space and moved to the
  object's space (the instance's transform and its motion go on top, as for meshes);
- the radius: ``radius_scale / 2`` times ``root_radius`` at the root to ``tip_radius`` at the tip, along
  the strand's length with Cycles' ``shaperadius`` (``shape`` in [-1, 1]); 0 at the last point with
  ``use_close_tip``;
- the material: slot ``settings.material`` (1-based), clamped to the object's slots.

Only ``co_hair`` reads points (one call per point: about 2 us each in Blender 3.4), so a strand set of
N points costs N calls per time sample. Out-of-range steps read as (0, 0, 0) in Python where Cycles keeps
the previous point; such points repeat the previous point here too.
"""

import numpy as np

from .mesh import MeshArrays


def hair_systems(ob, render):
    """Names of the hair particle systems of an evaluated mesh object that render as strands."""
    out = []
    for mod in getattr(ob, "modifiers", ()):
        if mod.type != "PARTICLE_SYSTEM" or not (mod.show_render if render else mod.show_viewport):
            continue
        psys = mod.particle_system
        st = psys.settings
        if st.type == "HAIR" and st.render_type == "PATH":
            out.append(psys.name)
    return out


def _psys(ob, name):
    return ob.particle_systems[name]


def points_per_strand(settings, render):
    """Points per strand: 2^steps + 1, plus the extra steps of a spiral kink (Cycles' ren_step)."""
    n = (1 << int(settings.render_step if render else settings.display_step)) + 1
    if settings.kink == "SPIRAL":
        n += int(settings.kink_extra_steps)
    return n


def strand_range(psys):
    """(first, count) of the strands ``co_hair`` is asked for: the children alone when there are any."""
    parents, children = len(psys.particles), len(psys.child_particles)
    if psys.settings.child_type != "NONE" and children > 0:
        return parents, children
    return 0, parents + children


def object_points(ob, psys, render):
    """Object-space points float32 [strands, points per strand, 3] of one system at the current evaluation."""
    first, count = strand_range(psys)
    k = points_per_strand(psys.settings, render)
    co = psys.co_hair
    flat = np.array([tuple(co(ob, particle_no=p, step=s)) for p in range(first, first + count)
                     for s in range(k)], dtype=np.float64).reshape(count, k, 3)
    # co_hair leaves out-of-range steps at zero, where Cycles keeps the previous point
    for s in range(1, k):
        missing = ~flat[:, s].any(axis=1)
        flat[missing, s] = flat[missing, s - 1]
    m = np.array(ob.matrix_world, dtype=np.float64).reshape(4, 4)
    inv = np.linalg.pinv(m)  # a zero-scale emitter has no inverse: its strands collapse with it, never raise
    local = flat @ inv[:3, :3].T + inv[:3, 3]
    return local.astype(np.float32)


def shape_radius(shape, root, tip, t):
    """Cycles' ``shaperadius``: the radius at the fraction ``t`` in [0, 1] of the strand's length."""
    r = 1.0 - np.asarray(t, np.float64)
    if shape < 0.0:
        r = r ** (1.0 + shape)
    elif shape > 0.0:
        r = r ** (1.0 / (1.0 - shape))
    return r * (root - tip) + tip


def strand_radii(points, settings):
    """Object-space radius per point float32 [strands, points]: Cycles' root/tip radius along the length."""
    seg = np.linalg.norm(np.diff(points.astype(np.float64), axis=1), axis=2)
    along = np.concatenate([np.zeros((len(points), 1)), np.cumsum(seg, axis=1)], axis=1)
    length = along[:, -1:]
    t = np.where(length > 0, along / np.where(length > 0, length, 1.0), 0.0)
    half = 0.5 * float(settings.radius_scale)
    radii = shape_radius(float(settings.shape), half * float(settings.root_radius),
                         half * float(settings.tip_radius), t)
    if settings.use_close_tip:
        radii[:, -1] = 0.0
    return radii.astype(np.float32)


def hair_arrays(ob, name, render):
    """MeshArrays (kind "curves") of one hair system of an evaluated object, in object space; None if it
    has no strands."""
    psys = _psys(ob, name)
    pts = object_points(ob, psys, render)
    strands, k = pts.shape[0], pts.shape[1]
    if strands == 0 or k < 2:
        return None
    start = (np.arange(strands)[:, None] * k + np.arange(k - 1)[None, :]).reshape(-1)
    segments = np.stack([start, start + 1], axis=1).astype(np.int32)
    slots = [s.material for s in ob.material_slots]
    slot = min(max(int(psys.settings.material) - 1, 0), max(len(slots) - 1, 0))
    return MeshArrays(pts.reshape(-1, 3), segments, np.full(len(segments), slot, np.int32), slots,
                      kind="curves", radii=strand_radii(pts, psys.settings).reshape(-1))


def hair_step(ob, name, render):
    """Object-space points float32 [V, 3] of one hair system at the current evaluation (a motion step)."""
    return object_points(ob, _psys(ob, name), render).reshape(-1, 3)


#: Relative size below which two readings of a system's object-space points count as the same strands.
SAME_STRANDS_TOLERANCE = 1e-5


def same_strands(points, centre, matrix):
    """Whether a step's object-space points [V, 3] are the centre's up to the rounding of reading them in
    world space (``co_hair``, float32) and moving them back: within SAME_STRANDS_TOLERANCE of the larger of
    the strands' extent and the object's distance from the origin. Hair that rides on a rigidly moving
    emitter is then rigid (an instance with transform motion), not deforming by rounding noise."""
    if points.shape != centre.shape:
        return False
    scale = max(float(np.abs(centre).max(initial=0.0)), float(np.abs(matrix[:3, 3]).max()))
    return float(np.abs(points - centre).max(initial=0.0)) <= SAME_STRANDS_TOLERANCE * max(scale, 1e-30)

