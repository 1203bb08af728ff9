"""The add-on's motion sampler and Auto steps, against analytic motion (inside blender -b)."""

import math

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import blender_versions as bv

FRAME = 10


@pytest.fixture
def scene():
    sc = lib.fresh_scene()
    lib.add_camera(sc)
    yield sc


# ---------------------------------------------------------------------------
# The sampler
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("position", ["START", "CENTER", "END"])
@pytest.mark.parametrize("shutter", [0.5, 1.0])
def test_keyframed_translation_at_step_times(scene, position, shutter):
    """x = 2 (frame - 1): each step's matrix and baked vertices are at the analytic frame."""
    lib.set_position(scene, position)
    scene.render.motion_blur_shutter = shutter
    cube = lib.add_cube(scene)
    lib.key_linear(cube, "location", [(1, (0, 0, 0)), (11, (20, 0, 0))])
    lib.fixed(cube, 5)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    tr = tracks["Cube"]
    assert tr.chosen_steps == 5
    np.testing.assert_allclose(tr.times, np.linspace(0, 1, 5))
    pos = tr.bake()
    local = tr.mesh.verts
    for k, tau in enumerate(tr.times):
        f = lib.expected_frame(FRAME, tau, shutter, position)
        x = 2.0 * (f - 1.0)
        np.testing.assert_allclose(tr.matrices[k][:3, 3], (x, 0, 0), atol=1e-5)
        np.testing.assert_allclose(pos[k], local + np.array([x, 0, 0], np.float32), atol=1e-4)
    # the frame is restored
    assert scene.frame_current == FRAME and scene.frame_subframe == 0.0


@pytest.mark.parametrize("position", ["START", "CENTER", "END"])
def test_parented_child_follows_rotating_parent(scene, position):
    """A child of a rotating parent blurs along the arc (matrices, not animation_data)."""
    lib.set_position(scene, position)
    scene.render.motion_blur_shutter = 1.0
    parent = bpy.data.objects.new("Pivot", None)
    scene.collection.objects.link(parent)
    lib.key_linear(parent, "rotation_euler", [(0, 0.0), (10, 1.0)], index=2)  # 0.1 rad / frame
    child = lib.add_cube(scene, "Child", size=0.2)
    child.parent = parent
    child.location = (2.0, 0, 0)
    lib.fixed(child, 9)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    tr = tracks["Child"]
    assert tr.chosen_steps == 9
    for k, tau in enumerate(tr.times):
        a = 0.1 * lib.expected_frame(FRAME, tau, 1.0, position)
        np.testing.assert_allclose(tr.matrices[k][:3, 3], (2 * math.cos(a), 2 * math.sin(a), 0), atol=1e-5)
        np.testing.assert_allclose(tr.matrices[k][:3, :3], lib.rotz(a), atol=1e-5)


def test_per_object_step_counts_and_one_pass(scene):
    """Objects keep only their own times; every time of the union is evaluated once."""
    a = lib.add_cube(scene, "A")
    b = lib.add_cube(scene, "B")
    c = lib.add_cube(scene, "C")
    for ob in (a, b, c):
        lib.key_linear(ob, "location", [(1, (0, 0, 0)), (11, (0, 0, 10))])
    lib.fixed(a, 3)
    lib.fixed(b, 4)
    lib.fixed(c, 17)
    lib.fixed(scene.camera, 2)
    lib.key_linear(scene.camera, "location", [(1, (0, -10, 0)), (11, (1, -10, 0))])
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    assert [tracks[n].chosen_steps for n in "ABC"] == [3, 4, 17]
    np.testing.assert_allclose(tracks["B"].times, [0, 1 / 3, 2 / 3, 1])
    for n in "ABC":
        tr = tracks[n]
        for k, tau in enumerate(tr.times):
            z = lib.expected_frame(FRAME, tau, 0.5, "CENTER") - 1.0
            assert abs(tr.matrices[k][2, 3] - z) < 1e-5, (n, k, tau)
    expected_union = sorted({round(t, 9) for n in (3, 4, 17, 2) for t in np.linspace(0, 1, n)})
    assert res.times == expected_union
    # centre first, then one evaluation per time except the reused centre
    assert len(res.frames) == 1 + len([t for t in expected_union if t != 0.5])
    assert res.camera.chosen_steps == 2
    np.testing.assert_allclose(res.camera.matrices[1][0, 3] - res.camera.matrices[0][0, 3], 0.05, atol=1e-5)


def test_static_objects_collapse_to_one_step(scene):
    cube = lib.add_cube(scene)
    lib.fixed(cube, 9)
    mover = lib.add_cube(scene, "Mover")
    lib.key_linear(mover, "location", [(1, (0, 0, 0)), (11, (1, 0, 0))])
    lib.fixed(mover, 9)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    assert tracks["Cube"].chosen_steps == 1
    assert tracks["Cube"].bake().shape == (1, 8, 3)
    assert tracks["Mover"].chosen_steps == 9
    assert res.camera.chosen_steps == 1


def test_motion_blur_off_is_sharp_at_current_frame(scene):
    lib.set_position(scene, "START")
    scene.render.use_motion_blur = False
    cube = lib.add_cube(scene)
    lib.key_linear(cube, "location", [(1, (0, 0, 0)), (11, (10, 0, 0))])
    lib.fixed(cube, 9)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    tr = tracks["Cube"]
    assert tr.chosen_steps == 1
    np.testing.assert_allclose(tr.matrices[0][:3, 3], (9.0, 0, 0), atol=1e-5)
    assert res.frames == [FRAME]


def test_deformation_blur_and_its_switch(scene):
    """A Wave modifier deforms the mesh: steps differ in object space; off → the centre mesh."""
    grid = lib.add_grid(scene, "Flag", 8, 8)
    mod = grid.modifiers.new("Wave", "WAVE")
    mod.height, mod.width, mod.speed = 0.3, 0.5, 0.2
    lib.fixed(grid, 5)
    scene.frame_set(FRAME)
    _, tracks = lib.sample(scene)
    tr = tracks["Flag"]
    assert tr.chosen_steps == 5
    pos = tr.bake()
    assert np.abs(pos[0] - pos[-1]).max() > 0.01
    # the centre step equals the centre mesh
    np.testing.assert_allclose(pos[2], tr.mesh.verts, atol=1e-6)
    grid.stbvh.use_deform_blur = False
    _, tracks = lib.sample(scene)
    assert tracks["Flag"].chosen_steps == 1


def test_topology_change_falls_back_to_centre_mesh(scene):
    """An Array modifier whose count changes within the shutter: warning, centre mesh moved."""
    cube = lib.add_cube(scene, "Chain", size=0.5)
    arr = cube.modifiers.new("Array", "ARRAY")
    arr.count = 2
    arr.keyframe_insert("count", frame=FRAME)
    arr.count = 6
    arr.keyframe_insert("count", frame=FRAME + 1)
    lib.key_linear(cube, "location", [(1, (0, 0, 0)), (11, (10, 0, 0))])
    lib.fixed(cube, 5)
    scene.render.motion_blur_shutter = 1.0
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    tr = tracks["Chain"]
    assert tr.topology_changed
    assert any("topology" in w for w in res.warnings)
    pos = tr.bake()
    assert pos.shape == (5, tr.mesh.verts.shape[0], 3)
    # centre mesh moved by the transform of each step
    for k in range(5):
        np.testing.assert_allclose(pos[k] - tr.mesh.verts, np.broadcast_to(tr.matrices[k][:3, 3],
                                   pos[k].shape), atol=1e-4)
    assert abs(tr.matrices[-1][0, 3] - tr.matrices[0][0, 3] - 1.0) < 1e-5


def test_instances_have_their_own_motion(scene):
    """Collection instances of a moving object: one track per instance, each moving."""
    coll = bpy.data.collections.new("Proto")
    cube = lib.add_cube(scene, "Protocube", size=0.3)
    scene.collection.objects.unlink(cube)
    coll.objects.link(cube)
    lib.key_linear(cube, "location", [(1, (0, 0, 0)), (11, (0, 5, 0))])
    lib.fixed(cube, 3)
    for i in range(3):
        inst = bpy.data.objects.new("Inst%d" % i, None)
        inst.instance_type = "COLLECTION"
        inst.instance_collection = coll
        inst.location = (i * 2.0, 0, 0)
        scene.collection.objects.link(inst)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    inst_tracks = [t for t in res.tracks if t.key[0].startswith("Inst")]
    assert len(inst_tracks) == 3
    for t in inst_tracks:
        assert t.chosen_steps == 3
        np.testing.assert_allclose(t.matrices[2][1, 3] - t.matrices[0][1, 3], 0.25, atol=1e-5)
    xs = sorted(round(t.matrices[0][0, 3], 4) for t in inst_tracks)
    assert xs == [0.0, 2.0, 4.0]


# ---------------------------------------------------------------------------
# Auto steps
# ---------------------------------------------------------------------------

def test_auto_linear_motion_gets_two_steps(scene):
    cube = lib.add_cube(scene)
    lib.key_linear(cube, "location", [(1, (0, 0, 0)), (11, (10, 3, 1))])
    lib.auto(cube, 1e-3)
    scene.frame_set(FRAME)
    _, tracks = lib.sample(scene)
    assert tracks["Cube"].chosen_steps == 2
    np.testing.assert_allclose(tracks["Cube"].times, [0, 1])


def test_auto_static_gets_one_step(scene):
    cube = lib.add_cube(scene)
    lib.auto(cube, 1e-3)
    scene.frame_set(FRAME)
    _, tracks = lib.sample(scene)
    assert tracks["Cube"].chosen_steps == 1


def _chord_error(radius_pts, angles, n):
    """Analytic piecewise-linear error of points (radius r, angle phi) rotating about Z."""
    dense = np.stack([np.stack([r * np.cos(p + angles), r * np.sin(p + angles)], -1)
                      for r, p in radius_pts], 1)   # [D, P, 2]
    D = len(angles)
    stride = (D - 1) // (n - 1)
    j = np.arange(D)
    seg = np.minimum(j // stride, n - 2)
    f = ((j - seg * stride) / stride)[:, None, None]
    keys = dense[::stride]
    interp = keys[seg] * (1 - f) + keys[seg + 1] * f
    return np.sqrt(((interp - dense) ** 2).sum(-1)).max()


@pytest.mark.parametrize("tol", [0.05, 0.02])
def test_auto_two_turn_rotation_stays_within_tolerance(scene, tol):
    """Two full turns within the shutter: the chosen count is within tolerance, the next smaller is not."""
    scene.render.motion_blur_shutter = 1.0
    cube = lib.add_cube(scene, size=2.0)        # corners at radius sqrt(2) in XY
    lib.key_linear(cube, "rotation_euler", [(0, 0.0), (1, 4 * math.pi)], index=2)  # 2 turns per frame
    lib.auto(cube, tol, dense=97)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    tr = tracks["Cube"]
    n = tr.chosen_steps
    assert not res.warnings
    # analytic check on the box corners (the vertices here)
    angles = 4 * math.pi * (np.linspace(0, 1, 97) - 0.5 + FRAME)
    pts = [(math.sqrt(2), math.pi / 4 + k * math.pi / 2) for k in range(4)]
    assert _chord_error(pts, angles, n) <= tol + 1e-6
    smaller = [m for m in range(2, n) if 96 % (m - 1) == 0]
    if smaller:
        assert _chord_error(pts, angles, smaller[-1]) > tol
    # the sagitta bound r (1 - cos(dphi / 2)) <= tol gives a lower bound on the segments
    min_segs = 4 * math.pi / (2 * math.acos(1 - tol / math.sqrt(2)))
    assert n - 1 >= min_segs / 2
    assert 8 <= n < 97


def test_auto_decides_on_a_coarse_probe_grid(scene):
    """Linear motion at 33 dense samples: the 9-sample probe verifies 2 steps, so only 9 times are evaluated
    (the centre and 8 frame changes) instead of 33."""
    cube = lib.add_cube(scene)
    lib.key_linear(cube, "location", [(1, (0, 0, 0)), (11, (10, 3, 1))])
    lib.auto(cube, 1e-3, dense=33)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    assert tracks["Cube"].chosen_steps == 2
    assert len(res.times) == 9 and len(res.frames) == 9


@pytest.mark.parametrize("tol, dense", [(0.3, 65), (0.1, 65), (0.05, 65), (0.005, 65), (0.05, 33)])
def test_auto_probes_refine_to_the_dense_choice(scene, tol, dense):
    """One turn within the shutter: the probes refine until the choice has 4 samples per segment, and give
    the count the dense grid gives (the chord error of a uniform rotation peaks at each segment's middle,
    which every refined grid holds); fewer times are evaluated when that count is small."""
    scene.render.motion_blur_shutter = 1.0
    cube = lib.add_cube(scene, size=2.0)
    lib.key_linear(cube, "rotation_euler", [(0, 0.0), (1, 2 * math.pi)], index=2)
    lib.auto(cube, tol, dense=dense)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    angles = 2 * math.pi * (np.linspace(0, 1, dense) - 0.5 + FRAME)
    pts = [(math.sqrt(2), math.pi / 4 + k * math.pi / 2) for k in range(4)]
    want = next((n for n in range(2, dense + 1) if (dense - 1) % (n - 1) == 0 and _chord_error(pts, angles, n) <= tol),
                dense)
    n = tracks["Cube"].chosen_steps
    assert n == want
    assert len(res.times) >= min(dense, 4 * (n - 1) + 1)  # 4 samples per segment of the choice
    if 4 * (n - 1) <= (dense - 1) // 2:
        assert len(res.times) < dense


def test_auto_warns_when_dense_samples_are_not_enough(scene):
    scene.render.motion_blur_shutter = 1.0
    cube = lib.add_cube(scene, size=2.0)
    lib.key_linear(cube, "rotation_euler", [(0, 0.0), (1, 4 * math.pi)], index=2)
    lib.auto(cube, 1e-4, dense=9)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    assert tracks["Cube"].chosen_steps == 9
    assert any("dense" in w.lower() for w in res.warnings)


def test_auto_tolerance_in_pixels_scales_with_distance(scene):
    """The same motion needs fewer steps far from the camera when the tolerance is in pixels."""
    scene.render.resolution_x, scene.render.resolution_y = 200, 100
    scene.render.motion_blur_shutter = 1.0
    near = lib.add_cube(scene, "Near", location=(0, -7, 0))
    far = lib.add_cube(scene, "Far", location=(0, 200, 0))
    for ob in (near, far):
        lib.key_linear(ob, "rotation_euler", [(0, 0.0), (1, 1.0)], index=2)
        lib.auto(ob, 0.5)
        ob.stbvh.auto_tolerance_unit = "PIXELS"
    scene.frame_set(FRAME)
    from stbvh_render import engine
    from stbvh_render import dump as addon_dump
    ex = engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(scene))
    assert ex.steps["Near"] > ex.steps["Far"] >= 1


def test_hair_curves_move_as_line_segments(scene):
    hair = lib.hair_object(scene)
    hair.scale = (2.0, 2.0, 2.0)
    lib.key_linear(hair, "location", [(1, (0, 0, 0)), (11, (0, 0, 10))])
    lib.fixed(hair, 3)
    scene.frame_set(FRAME)
    res, tracks = lib.sample(scene)
    tr = tracks[hair.name]
    assert tr.mesh.kind == "curves"
    assert tr.mesh.triangles.shape == (10 * 4, 2)          # 10 strands of 5 points
    assert tr.chosen_steps == 3
    pos = tr.bake()
    np.testing.assert_allclose(pos[2] - pos[0], np.broadcast_to((0, 0, 0.5), pos[0].shape), atol=1e-4)
    np.testing.assert_allclose(tr.world_radii(), 0.01, rtol=1e-5)   # 0.005 default x scale 2


def test_geometry_nodes_instances_move_with_their_instancer(scene):
    """Instance on Points (geometry nodes): one track per instance, each on its own arc."""
    ng = bpy.data.node_groups.new("Scatter", "GeometryNodeTree")
    bv.add_group_socket(ng, "INPUT", "NodeSocketGeometry", "Geometry")
    bv.add_group_socket(ng, "OUTPUT", "NodeSocketGeometry", "Geometry")
    gin, gout = ng.nodes.new("NodeGroupInput"), ng.nodes.new("NodeGroupOutput")
    iop = ng.nodes.new("GeometryNodeInstanceOnPoints")
    cube = ng.nodes.new("GeometryNodeMeshCube")
    cube.inputs["Size"].default_value = (0.2, 0.2, 0.2)
    ng.links.new(gin.outputs[0], iop.inputs["Points"])
    ng.links.new(cube.outputs[0], iop.inputs["Instance"])
    ng.links.new(iop.outputs[0], gout.inputs[0])
    grid = lib.add_grid(scene, "Spinner", 1, 1, size=1.0)      # 4 points at (+-1, +-1, 0)
    grid.modifiers.new("GN", "NODES").node_group = ng
    lib.key_linear(grid, "rotation_euler", [(0, 0.0), (10, 1.0)], index=2)
    lib.fixed(grid, 5)
    scene.frame_set(FRAME)
    res, _ = lib.sample(scene)
    inst = [t for t in res.tracks if t.key[0] == "Spinner"]
    assert len(inst) == 4
    for t in inst:
        assert t.chosen_steps == 5
        for k, tau in enumerate(t.times):
            a = 0.1 * lib.expected_frame(FRAME, tau, 0.5, "CENTER")
            p = t.matrices[k][:3, 3]
            r = math.hypot(p[0], p[1])
            assert abs(r - math.sqrt(2)) < 1e-4
            ang0 = math.atan2(p[1], p[0]) - a      # each instance: its corner angle + the rotation
            assert min(abs(math.remainder(ang0 - q, 2 * math.pi))
                       for q in (math.pi / 4, 3 * math.pi / 4, -math.pi / 4, -3 * math.pi / 4)) < 1e-4


def test_auto_dense_samples_stay_within_the_memory_budget():
    """Deforming Auto objects hold every dense sample while sampling: over the budget, the dense grid is
    coarsened (largest mesh first) and the user is told."""
    from stbvh_render.motion import auto as motion_auto
    sc = lib.fresh_scene()
    lib.add_camera(sc)
    big = lib.add_grid(sc, "Big", x=60, y=60)
    small = lib.add_grid(sc, "Small", x=4, y=4)
    for ob in (big, small):
        ob.modifiers.new("wave", "WAVE")
        lib.auto(ob, 1e-6, dense=33)
    sc.frame_set(1)
    dg = bpy.context.evaluated_depsgraph_get()
    budget = big.data.vertices.__len__() * 12 * 10  # room for about 10 samples of the big mesh
    old = motion_auto.AUTO_DENSE_BUDGET
    motion_auto.AUTO_DENSE_BUDGET = budget
    try:
        res, tracks = lib.sample(sc)
    finally:
        motion_auto.AUTO_DENSE_BUDGET = old
    assert tracks["Big"].plan.steps == 9 and tracks["Small"].plan.steps == 33
    assert any("Big" in w and "dense samples" in w for w in res.warnings), res.warnings
    assert tracks["Big"].chosen_steps <= 9
    held = sum(t.mesh.verts.nbytes * t.plan.steps for t in tracks.values())
    assert held <= budget
    del dg
