"""Auto's probe grids (addon/stbvh_render/motion/auto.py): they nest in the dense grid and in each other, a
refined probe holds 4 samples per segment of the choice it verifies, and deciding on probes never keeps more
steps than deciding on every dense sample (rejections on a probe hold on the dense grid)."""

import importlib.util
import math
import os

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location(
    "auto", os.path.join(HERE, "..", "..", "addon", "stbvh_render", "motion", "auto.py"))
auto = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(auto)  # numpy only: no bpy needed


@pytest.mark.parametrize("dense, first", [(33, 9), (49, 9), (65, 9), (129, 9), (97, 9), (9, 9), (5, 5), (20, 20),
                                          (2, 2)])
def test_first_probe(dense, first):
    assert auto.first_probe(dense) == first
    assert (dense - 1) % (first - 1) == 0


@pytest.mark.parametrize("dense", [33, 49, 65, 97, 129, 20, 3])
def test_refined_probes_nest_and_end_at_the_dense_grid(dense):
    for steps in range(1, dense + 1):
        grid = auto.first_probe(dense)
        while not auto.probe_verifies(dense, grid, steps):
            finer = auto.refined_probe(dense, grid, steps)
            assert finer > grid and (finer - 1) % (grid - 1) == 0 and (dense - 1) % (finer - 1) == 0
            grid = finer
        assert grid == dense or grid - 1 >= 4 * max(steps - 1, 1)


def probe_decision(path, tol):
    """Auto's choice as the sampler makes it: on the first probe, refined until the choice is verified."""
    dense = len(path)
    grid = auto.first_probe(dense)
    while True:
        sub = path[::(dense - 1) // (grid - 1)]
        steps, _ = auto.choose_auto_steps(sub, tol, path[dense // 2])
        if auto.probe_verifies(dense, grid, steps):
            return steps, grid
        grid = auto.refined_probe(dense, grid, steps)


@pytest.mark.parametrize("seed", range(20))
def test_probes_never_keep_more_steps_than_the_dense_grid(seed):
    rng = np.random.default_rng(seed)
    dense = int(rng.choice([33, 49, 65]))
    t = np.linspace(0, 1, dense)[:, None, None]
    freq, amp = rng.uniform(0.1, 3.0, size=(1, 4, 3)), rng.uniform(0.0, 1.0, size=(1, 4, 3))
    path = amp * np.sin(2 * math.pi * freq * t) + rng.normal(size=(1, 4, 3)) * t
    tol = float(rng.uniform(0.001, 0.2))
    full, _ = auto.choose_auto_steps(path, tol, path[dense // 2])
    probed, grid = probe_decision(path, tol)
    assert probed <= full
    if grid == dense:
        assert probed == full


@pytest.mark.parametrize("tol", [0.3, 0.1, 0.01, 0.001])
def test_probes_give_the_dense_choice_on_a_uniform_arc(tol):
    """Points on a circle at constant speed: each chord's error peaks at its middle, which the refined probe
    holds, so the probes choose what every dense sample would."""
    ang = np.linspace(0, 2 * math.pi, 65)
    path = np.stack([np.cos(ang), np.sin(ang), 0 * ang], -1)[:, None, :]
    full, _ = auto.choose_auto_steps(path, tol, path[32])
    assert probe_decision(path, tol)[0] == full
