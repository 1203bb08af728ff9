"""The add-on's model of instance transform interpolation (addon/stbvh_render/motion/transform_fit.py, which Auto
steps measure) against the renderer itself: a ray aimed at where the model puts an object-space point at
time t must hit the instanced triangle at that point's barycentrics. Plus the fits Auto relies on: uniform
rotation is exact with 2 samples, non-uniform rotation is not."""

import importlib.util
import math
import os

import numpy as np
import pytest

import stbvh

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location(
    "transform_fit", os.path.join(HERE, "..", "..", "addon", "stbvh_render", "motion", "transform_fit.py"))
tf = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tf)  # numpy only: no bpy needed

CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-0.2, 0.2)], float)


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def track(angles, axis=(0.3, 0.4, 1.0), scales=None, mirror=False):
    out = []
    for i, a in enumerate(angles):
        m = np.eye(4)
        s = np.diag(scales[i]) if scales is not None else np.eye(3)
        m[:3, :3] = rotation(axis, a) @ s @ (np.diag([-1.0, 1, 1]) if mirror else np.eye(3))
        m[:3, 3] = (0.5 * i, -0.2 * i, 0.1)
        out.append(m)
    return np.stack(out)


@pytest.mark.parametrize("mirror", [False, True])
def test_the_model_puts_points_where_the_renderer_interpolates_them(mirror):
    D, n = 9, 3
    angles = np.linspace(0, 4.0, D) ** 1.5  # non-uniform, up to 8 rad: over 170 degrees between kept samples
    scales = np.stack([np.linspace(1, 2, D), np.linspace(1, 0.6, D), np.ones(D)], 1)
    dense = track(angles, scales=scales, mirror=mirror)
    keys = dense[::(D - 1) // (n - 1)]
    proto = stbvh.Scene()
    proto.add_triangles(np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], np.float32), np.array([[0, 1, 2]]))
    sc = stbvh.Scene()
    sc.add_instance(proto.build(), keys.astype(np.float32), time_range=(0.0, 1.0))
    accel = sc.build()
    fit = tf.interpolated_matrices(tf.decompose(dense), n)  # [D, 3, 4]
    p = np.array([0.2, 0.3, 0.0])
    origins, directions = [], []
    for F in fit:
        q = F[:, :3] @ p + F[:, 3]
        normal = np.linalg.inv(F[:, :3]).T @ np.array([0, 0, 1.0])
        normal /= np.linalg.norm(normal)
        origins.append(q + normal)
        directions.append(-normal)
    hits = accel.intersect(np.array(origins, np.float32), np.array(directions, np.float32),
                           np.linspace(0, 1, D).astype(np.float32))
    assert np.all(np.isfinite(hits["t"])), hits["t"]
    np.testing.assert_allclose(hits["u"], 0.2, atol=2e-4)
    np.testing.assert_allclose(hits["v"], 0.3, atol=2e-4)


def test_uniform_rotation_is_exact_with_two_samples_and_non_uniform_needs_more():
    D = 33
    t = np.linspace(0, 1, D)
    uniform = track(2.6 * t)  # 150 degrees at constant speed, translation linear
    assert tf.decomposed_error(uniform, 2, CORNERS) < 1e-9
    eased = track(2.6 * t * t)
    errors = [tf.decomposed_error(eased, n, CORNERS) for n in (2, 3, 5, 9, 17)]
    assert errors[0] > 0.5 and all(a > 3.5 * b for a, b in zip(errors, errors[1:]))  # O(h^2) convergence
    assert tf.decomposed_error(eased, D, CORNERS) < 1e-9  # every sample kept: exact at the samples


def test_more_than_half_a_turn_between_kept_samples_is_an_error_not_a_fit():
    D = 33
    two_turns = track(np.linspace(0, 4 * math.pi, D))
    assert tf.decomposed_error(two_turns, 2, CORNERS) > 1.0  # slerp takes the short way round
    assert tf.decomposed_error(two_turns, 9, CORNERS) < 1e-9  # 90 degrees per segment
