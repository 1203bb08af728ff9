"""Scene sync without per-object Python: the matrices of all objects read at once (motion_sampler.object_matrices)
are each object's matrix_world, and a sampled scene of many moving objects gets the same tracks as before."""

import math

import bpy
import numpy as np

import addon_testlib as lib


def test_object_matrices_are_the_objects_world_matrices():
    from stbvh_render.motion import sampler as motion_sampler
    sc = lib.fresh_scene()
    lib.add_camera(sc)
    for i in range(5):
        ob = lib.add_cube(sc, "C%d" % i, location=(i, 2 * i, -i))
        ob.rotation_euler = (0.3 * i, 0.7, -0.2 * i)
        ob.scale = (1.0 + i, 0.5, 2.0)
    dg = bpy.context.evaluated_depsgraph_get()
    names = motion_sampler.object_names(dg)
    mats = motion_sampler.object_matrices(dg, names)
    assert mats.shape == (len(names), 4, 4)
    for ob in dg.objects:
        np.testing.assert_array_equal(mats[names.index(ob.name_full)], np.array(ob.matrix_world))
    assert motion_sampler.object_matrices(dg, names[::-1]) is None  # another order: refused, not misread


def test_moving_objects_record_their_matrix_at_every_step():
    """Objects sampled through the batched matrices: each step's matrix is the analytic one."""
    sc = lib.fresh_scene()
    lib.add_camera(sc)
    for i in range(6):
        ob = lib.add_cube(sc, "M%d" % i, location=(i, 0, 0))
        lib.key_linear(ob, "location", [(1, (i, 0, 0)), (11, (i, 10.0 * (i + 1), 0))])
        lib.fixed(ob, 3)
    sc.frame_set(5)
    res, tracks = lib.sample(sc)
    for i in range(6):
        tr = tracks["M%d" % i]
        assert tr.object_index is not None  # read in the batch, not through the instances
        for k, tau in enumerate(tr.times):
            f = lib.expected_frame(5, tau, 0.5, "CENTER")
            np.testing.assert_allclose(tr.matrices[k][:3, 3], (i, (i + 1) * (f - 1.0), 0), atol=1e-5)
            assert math.isclose(tr.matrices[k][3, 3], 1.0)
