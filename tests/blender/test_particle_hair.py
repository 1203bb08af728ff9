"""Particle hair (hair particle systems) rendered as round curves, against Cycles' hair.

The exported strands (hair.py) are checked against ``co_hair`` and Cycles' radius rule; renders of a
patch of hair, standing and spinning (an instance of one curve prototype with transform motion), are
compared with Cycles 3.4 set to 3D curves (``scene.cycles_curves.shape = 'THICK'``; its
default in 3.4 is 'RIBBONS', camera-facing flat ribbons, which no round-curve renderer matches) with
the recipe and bound of test_materials_cycles.py: RMSE within 2x Cycles' seed-to-seed RMSE and each
channel mean within MEAN_SIGMAS (3) standard deviations of ours minus Cycles. Figures are printed.

The compared patch uses Blender's default radius shape (0, linear from root to tip) and closed tips; its
coverage (emission-only renders: hair red, plane blue, black world) agrees with Cycles' to 0.02% (0.27751
against 0.27745). With a tapered tip left open (tip radius 0.25 of the root, shape 0.3) the hair covers 0.5%
more (0.2996 against 0.2981): round linear segments end in a sphere where Cycles' cubic curves end flat, and
a linear radius between points lies above a convex shape curve; at 64 spp that variant's blue mean is at the
bound (0.00061 against 0.00063). A hair ball whose children roots hover over the surface shows the root
spheres too (+1.2% coverage).
"""

import math

import bpy
import numpy as np

import addon_testlib as lib
import blender_versions as bv
from test_addon_engine import needs_renderer


def diffuse(name, rgb):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.remove(nt.nodes["Principled BSDF"])
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (*rgb, 1.0)
    nt.links.new(d.outputs[0], nt.nodes["Material Output"].inputs["Surface"])
    return mat


def add_fur(ob, count, length, radius_scale, tip_radius, shape, close_tip):
    """Grey skin (slot 1) and a hair system "Fur" of red strands (slot 2, 9 points each) on a mesh object."""
    ob.data.materials.append(diffuse("Skin", (0.6, 0.6, 0.6)))
    ob.data.materials.append(diffuse("Fur", (0.8, 0.25, 0.1)))
    ps = ob.modifiers.new("Fur", "PARTICLE_SYSTEM").particle_system.settings
    ps.type, ps.count, ps.hair_length = "HAIR", count, length
    ps.render_step, ps.display_step = 3, 3
    ps.material_slot = "Fur"
    ps.radius_scale, ps.root_radius, ps.tip_radius, ps.shape = radius_scale, 1.0, tip_radius, shape
    ps.use_close_tip = close_tip
    return ps


def hair_ball(sc, children=True, count=160, length=0.45):
    """An icosphere with tapered open-tipped hair, simple children in the render."""
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=3, radius=0.5, location=(0, 0, 0.6))
    ball = bpy.context.active_object
    ball.name = "Ball"
    ps = add_fur(ball, count, length, radius_scale=0.04, tip_radius=0.25, shape=0.3, close_tip=False)
    if children:
        ps.child_type = "SIMPLE"
        bv.set_child_count(ps, 2, 2)
        ps.child_radius = 0.1
    return ball


def hair_patch(sc, count=220, length=0.5):
    """A plane with upright hair at Blender's default radius shape (linear to 0, closed tips) and
    interpolated children."""
    bpy.ops.mesh.primitive_plane_add(size=1.4, location=(0, 0, 0.01))
    patch = bpy.context.active_object
    patch.name = "Patch"
    ps = add_fur(patch, count, length, radius_scale=0.03, tip_radius=0.0, shape=0.0, close_tip=True)
    ps.child_type = "INTERPOLATED"
    bv.set_child_count(ps, 2, 2)
    return patch


def test_hair_exports_strands_radii_and_material_as_cycles():
    from stbvh_render.motion import sampler as motion_sampler
    from stbvh_render.sync import hair as sync_hair
    sc = lib.fresh_scene((32, 24))
    lib.add_camera(sc, location=(0, -4, 1), look_at=(0, 0, 0.6))
    ball = hair_ball(sc)
    sc.frame_set(1)
    res, tracks = lib.sample(sc)
    tr = tracks["Ball/Fur"]
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ball.evaluated_get(dg)
    psys = ev.particle_systems["Fur"]
    n_children = len(psys.child_particles)
    assert n_children == 2 * 160 and len(psys.particles) == 160
    # Only the children are rendered when there are any (as Blender and Cycles); 9 points each.
    assert tr.mesh.kind == "curves" and tr.mesh.verts.shape == (n_children * 9, 3)
    assert tr.mesh.triangles.shape == (n_children * 8, 2)
    # The points are co_hair's, in object space (the ball sits at z = 0.6).
    world = np.array([tuple(psys.co_hair(ev, particle_no=160 + 7, step=s)) for s in range(9)])
    np.testing.assert_allclose(tr.mesh.verts[7 * 9:8 * 9] + (0, 0, 0.6), world, atol=1e-5)
    # Radius: 0.02 at the root to 0.005 at the tip along the length, Cycles' shape 0.3 curve.
    r = tr.mesh.radii.reshape(-1, 9)
    np.testing.assert_allclose(r[:, 0], 0.5 * 0.04 * 1.0, rtol=1e-6)
    np.testing.assert_allclose(r[:, -1], 0.5 * 0.04 * 0.25, rtol=1e-6)
    seg = np.linalg.norm(np.diff(tr.mesh.verts.reshape(-1, 9, 3)[0], axis=0), axis=1)
    t = np.concatenate([[0], np.cumsum(seg)]) / seg.sum()
    np.testing.assert_allclose(r[0], (1 - t) ** (1 / 0.7) * 0.015 + 0.005, rtol=1e-5)
    # The hair's material is slot 2 ("Fur"), the ball's own faces slot 1.
    assert set(tr.mesh.material_index) == {1} and tr.mesh.slots[1].name == "Fur"
    assert "Ball" in tracks  # the emitter itself is still rendered
    assert not any("hair" in w for w in res.warnings)
    assert motion_sampler.GEOMETRY_TYPES and sync_hair.hair_systems(ev, render=False) == ["Fur"]


def test_hidden_emitter_keeps_its_hair_and_hair_moves_with_it():
    sc = lib.fresh_scene((32, 24))
    lib.add_camera(sc, location=(0, -4, 1), look_at=(0, 0, 0.6))
    ball = hair_ball(sc, children=False, count=20)
    ball.show_instancer_for_render = False
    ball.show_instancer_for_viewport = False
    lib.key_linear(ball, "location", [(1, (0, 0, 0.6)), (11, (1.0, 0, 0.6))])
    lib.fixed(ball, 3)
    sc.frame_set(5)
    res, tracks = lib.sample(sc)
    assert "Ball" not in tracks and "Ball/Fur" in tracks  # show_self off: no emitter, the hair stays
    tr = tracks["Ball/Fur"]
    assert tr.mesh.verts.shape == (20 * 9, 3) and tr.chosen_steps == 3
    pos = tr.bake()
    np.testing.assert_allclose(pos[2] - pos[0], np.broadcast_to((0.05, 0, 0), pos[0].shape), atol=1e-4)


def test_hair_motion_follows_the_strands_when_they_deform():
    """The ball swells (a shape key) and its hair roots ride on it: every step reads the strands again
    (hair is deforming geometry), while the object's matrix stays put."""
    sc = lib.fresh_scene((32, 24))
    lib.add_camera(sc, location=(0, -4, 1), look_at=(0, 0, 0.6))
    ball = hair_ball(sc, children=False, count=12)
    ball.shape_key_add(name="Basis")
    big = ball.shape_key_add(name="Big")
    for v in big.data:
        v.co = v.co * 2.0
    big.value = 0.0
    big.keyframe_insert("value", frame=1)
    big.value = 1.0
    big.keyframe_insert("value", frame=11)
    lib.fixed(ball, 3)
    sc.frame_set(6)
    res, tracks = lib.sample(sc)
    tr = tracks["Ball/Fur"]
    pos = tr.bake().reshape(3, 12, 9, 3)
    roots = np.linalg.norm(pos[:, :, 0] - (0, 0, 0.6), axis=2).mean(axis=1)  # mean root distance per step
    assert tr.chosen_steps == 3 and roots[0] < roots[1] < roots[2], roots


def _cycles_thick(sc):
    sc.cycles_curves.shape = "THICK"
    sc.cycles_curves.subdivisions = 2


def patch_scene():
    """(scene, patch): the hair patch on a grey floor in test_materials_cycles' scene (sun, sky world),
    seen from 30 degrees above, Cycles set to 3D curves."""
    from test_materials_cycles import _scene, add_floor, principled
    sc = _scene()
    add_floor(sc, principled("Floor", **{"Base Color": (0.5, 0.5, 0.5), "Roughness": 0.8, "Specular": 0.0}))
    patch = hair_patch(sc)
    for ob in [o for o in sc.objects if o.type == "CAMERA"]:
        bpy.data.objects.remove(ob, do_unlink=True)
    lib.add_camera(sc, location=(0.0, -2.4, 1.5), look_at=(0.0, 0.0, 0.2), lens=40)
    _cycles_thick(sc)
    return sc, patch


@needs_renderer
def test_hair_patch_matches_cycles_3d_curves(tmp_path):
    """Upright strands seen from 30 degrees above (no strand points at the camera)."""
    from test_materials_cycles import compare
    sc, _ = patch_scene()
    sc.frame_set(1)
    compare("hair_patch", sc, tmp_path)
    from stbvh_render import engine
    assert "Patch/Fur" in engine.LAST["steps"], engine.LAST["steps"]


def test_instanced_emitter_gives_each_copy_its_hair():
    """A collection instance of a furry ball: the copy's hair is the source's strands under the copy's
    transform (object-space points, the instance matrix on top)."""
    sc = lib.fresh_scene((32, 24))
    lib.add_camera(sc, location=(0, -4, 1), look_at=(0, 0, 0.6))
    ball = hair_ball(sc, children=False, count=10)
    coll = bpy.data.collections.new("Furry")
    sc.collection.objects.unlink(ball)
    coll.objects.link(ball)
    sc.collection.children.link(coll)
    e = bpy.data.objects.new("Copy", None)
    e.instance_type, e.instance_collection = "COLLECTION", coll
    e.location, e.scale = (3.0, 0.0, 0.0), (2.0, 2.0, 2.0)
    sc.collection.objects.link(e)
    sc.frame_set(1)
    res, tracks = lib.sample(sc)
    own, copy = tracks["Ball/Fur"], tracks["Copy/Ball/Fur"]
    np.testing.assert_array_equal(own.mesh.verts, copy.mesh.verts)
    np.testing.assert_allclose(copy.bake()[0], own.bake()[0] * 2.0 + (3.0, 0, 0), atol=1e-5)
    np.testing.assert_allclose(copy.world_radii(), own.world_radii() * 2.0, rtol=1e-5)


@needs_renderer
def test_spinning_hair_patch_matches_cycles_and_baked_chords_would_not(tmp_path, monkeypatch):
    """The patch on a turntable, 150 degrees during the shutter at all motion defaults: its hair does not
    deform in the object's space, so it is an instance of one curve prototype with 3 transform samples
    (arcs, as Cycles' transform motion); baked at 3 vertex steps it would follow chords and fail."""
    from test_addon_engine import load_pixels, render_exr
    from test_materials_cycles import compare
    from stbvh_render import engine
    from stbvh_render.sync import objects as sync_objects
    sc, patch = patch_scene()
    sc.render.use_motion_blur = True
    lib.key_linear(patch, "rotation_euler", [(1, 0.0), (11, 10 * math.radians(300))], index=2)
    sc.frame_set(5)
    figures = compare("hair_spin", sc, tmp_path)
    st = engine.LAST["stats"]["accel"]
    assert st["prototypes"] == 2 and st["instances"] == 2, st  # the patch and its hair
    monkeypatch.setattr(sync_objects, "is_rigid_instance", lambda tr: False)
    baked = render_exr(sc, str(tmp_path / "hair_spin_baked.exr"))[..., :3].astype(np.float64)
    ref = load_pixels(str(tmp_path / "hair_spin_cycles0.exr"))[..., :3].astype(np.float64)
    rmse_baked = float(np.sqrt(((baked - ref) ** 2).mean()))
    print("hair_spin: baked at 3 vertex steps RMSE %.5f against 2 x %.5f" % (rmse_baked, figures["rmse_seeds"]))
    assert rmse_baked > 2.0 * figures["rmse_seeds"], (rmse_baked, figures)


def test_zero_scale_emitter_does_not_raise():
    """An emitter scaled to zero has no inverse matrix: its strands collapse with it, sampling never raises."""
    sc = lib.fresh_scene((32, 24))
    lib.add_camera(sc, location=(0, -4, 1), look_at=(0, 0, 0.6))
    ball = hair_ball(sc, children=False, count=5)
    ball.scale = (0.0, 0.0, 0.0)
    sc.frame_set(1)
    res, tracks = lib.sample(sc)
    tr = tracks["Ball/Fur"]
    assert np.isfinite(tr.bake()).all()
