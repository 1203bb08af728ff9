"""Auto steps: the fewest equidistant samples whose piecewise-linear path stays within a tolerance of a
dense sampling, the probe grids that let Auto decide from fewer samples than the dense count, and the memory
bound on the dense samples of deforming Auto tracks.

Probing: every frame change evaluates the whole scene, so an Auto object does not sample all ``dense`` times
first. It samples a coarse probe grid (:func:`first_probe`: 9 of 33), chooses the fewest steps within the
tolerance there, and accepts them when the probe grid holds at least :data:`PROBE_SAMPLES_PER_SEGMENT`
samples per segment of that choice; otherwise it refines the grid (:func:`refined_probe`) where the choice
demands it, up to the full dense grid, where the choice is the one of every dense sample. Every probe grid
nests in the dense grid and in the finer probes, so refining never drops a sample. Counts rejected on a probe
grid are rejected on the dense grid too (a probe is a subset of it); a count accepted on a probe may miss an
error between its samples that the dense grid would have seen.
"""

import numpy as np


#: Most bytes of object-space vertices that Auto's dense samples of deforming objects may hold at once;
#: above it the dense sample counts are lowered (with a warning) so that sampling memory stays bounded.
AUTO_DENSE_BUDGET = 2 << 30


#: Samples per segment of a chosen step count that a probe grid must hold for Auto to accept the count
#: without refining (4: the fit is checked at each segment's quarter points, where a smooth path's chord
#: error is at least 3/4 of its largest).
PROBE_SAMPLES_PER_SEGMENT = 4


def probe_grids(dense):
    """Sample counts g whose equidistant times are a subset of ``dense`` samples (g - 1 divides dense - 1),
    ascending; ``dense`` itself is the last."""
    segs = dense - 1
    return [g for g in range(2, dense + 1) if segs % (g - 1) == 0]


def first_probe(dense):
    """The grid Auto samples first: the coarsest nesting grid holding PROBE_SAMPLES_PER_SEGMENT samples
    per segment of 3 steps (9 of 33 or 65), or ``dense`` where none does."""
    want = 2 * PROBE_SAMPLES_PER_SEGMENT
    return next((g for g in probe_grids(dense) if g - 1 >= want), dense)


def probe_verifies(dense, grid, steps):
    """Whether a choice of ``steps`` made on ``grid`` samples stands: the grid is the dense one, or holds
    PROBE_SAMPLES_PER_SEGMENT samples per segment of the choice (one step: as for two)."""
    return grid >= dense or grid - 1 >= PROBE_SAMPLES_PER_SEGMENT * max(steps - 1, 1)


def refined_probe(dense, grid, steps):
    """The next grid after ``grid`` for a choice of ``steps`` it cannot verify: the coarsest nesting grid
    that holds ``grid`` and PROBE_SAMPLES_PER_SEGMENT samples per segment of ``steps``, else ``dense``."""
    want = PROBE_SAMPLES_PER_SEGMENT * max(steps - 1, 1)
    return next((g for g in probe_grids(dense) if g > grid and (g - 1) % (grid - 1) == 0 and g - 1 >= want),
                dense)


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
