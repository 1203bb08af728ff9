"""Deforming meshes as object-space vertex steps (a deforming prototype) with transform motion on top.

The scene: the skinned CesiumMan walking (../shared/scenes) while it also travels 1.2 radians along a circle
of radius 1 m during the shutter (its armature parented to a turning pivot), grey and flat-shaded (Cycles 3.4
shades a deforming *smooth* mesh differently as soon as deformation blur is on: test_shading_vs_cycles).

- The sampler splits the walker into vertex steps of the walk alone and transform samples of the travel;
  Auto then keeps fewer vertex steps than Auto in world space, where the chords of the arc need many.
- Auto renders as a dense baked reference (33 world-space steps) within the seed-to-seed noise; the
  defaults (3 vertex steps in object space, 3 transform samples) render as Cycles at its defaults, which
  splits deformation and transform the same way.
- Collection instances of the walker share one deforming prototype.
"""

import math

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import blender_versions as bv
from test_addon_engine import needs_renderer
from test_shading_vs_cycles import _render, bound, compare_with_cycles, tile_rmse

FRAME = 10
TURN = 2.4  # radians per frame of the pivot: 1.2 radians during the 0.5-frame shutter


def flat_shaded(ob):
    me = ob.data
    if me.has_custom_normals:
        me.normals_split_custom_set([(0.0, 0.0, 0.0)] * len(me.loops))
    bv.turn_off_auto_smooth(me)
    me.polygons.foreach_set("use_smooth", np.zeros(len(me.polygons), dtype=bool))
    me.update()


def travelling_walker(radius=1.0, turn=TURN):
    """CesiumMan (grey, flat) walking at frame 10 while its armature turns about a pivot `radius` m away."""
    from test_shading_vs_cycles import cesium_man
    sc = cesium_man()
    body = next(ob for ob in sc.objects if ob.type == "MESH")
    flat_shaded(body)
    arm = next(ob for ob in sc.objects if ob.type == "ARMATURE")
    pivot = bpy.data.objects.new("Pivot", None)
    sc.collection.objects.link(pivot)
    pivot.location = (-radius, 0.0, 0.0)
    arm.parent = pivot
    arm.location = (radius, 0.0, 0.0)  # relative to the pivot: the walker stays where it was at the frame
    lib.key_linear(pivot, "rotation_euler", [(FRAME, 0.0), (FRAME + 1, turn)], index=2)
    sc.frame_set(FRAME)
    return sc, body


def export(sc):
    from stbvh_render import engine
    from stbvh_render import dump as addon_dump
    return engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(sc))


def test_travelling_walker_is_a_deforming_prototype_with_transform_motion():
    sc, body = travelling_walker()
    ex = export(sc)
    g = next(g for g in ex.geometries if g["name"] == body.name)
    assert "instance" in g and g["instance"]["matrices"].shape == (3, 4, 4)
    proto = ex.prototypes[g["instance"]["prototype"]]
    assert proto["positions"].shape == (3, len(body.data.vertices), 3)  # object space, the walk alone
    # Object space: the steps stay within the walk's reach (the pivot's 1.2 m of travel is not in them).
    travel = np.linalg.norm(g["instance"]["matrices"][-1][:3, 3] - g["instance"]["matrices"][0][:3, 3])
    assert travel > 1.0
    assert np.abs(proto["positions"][-1] - proto["positions"][0]).max() < 0.1
    assert np.abs(proto["positions"][-1] - proto["positions"][0]).max() > 1e-3  # but the walk deforms it


def test_auto_needs_fewer_vertex_steps_split_than_baked(monkeypatch):
    from stbvh_render.motion import tracks as motion_tracks

    sc, body = travelling_walker()
    lib.auto(body, 0.005, dense=49)
    _, tracks = lib.sample(sc)
    split = tracks[body.name].split
    monkeypatch.setattr(motion_tracks, "SPLIT_DEFORMATION", False)
    _, tracks = lib.sample(sc)
    baked = tracks[body.name]
    assert baked.split is None
    print("Auto 5 mm: split %d vertex steps + %d transform samples; baked %d world-space steps" % (
        len(split.verts), len(split.matrices), baked.chosen_steps))
    assert len(split.verts) < baked.chosen_steps
    assert len(split.matrices) > 2  # the arc's chords need transform samples, which cost 64 bytes each


@needs_renderer
def test_travelling_walker_at_auto_renders_as_the_dense_baked_reference(tmp_path, monkeypatch):
    """Auto (5 mm) keeps 2 vertex steps and 7 transform samples (measured as the renderer interpolates them; 9
    when Auto measured chords): the image of 33 world-space steps. Three
    samples (vertex baking, or transform motion, whose decomposed interpolation lerps the translation: the
    chord of the pivot's arc, as in Cycles) are far off it."""
    from stbvh_render import engine
    from stbvh_render.motion import tracks as motion_tracks
    sc, body = travelling_walker()
    lib.auto(body, 0.005, dense=49)
    ours = _render(sc, "STBVH", str(tmp_path / "walker_auto.exr"), seed=0)
    summary = engine.LAST["stats"]["steps_summary"]
    st = engine.LAST["stats"]["accel"]  # both levels in the stats: the prototype holds the 2 vertex steps
    assert (st["prototypes"], st["instances"]) == (1, 1) and 3 < st["transform_samples"] <= 9, st
    assert st["prototype_bytes"] > 2 * len(body.data.vertices) * 12 and st["instance_bytes"] > 4 * 48, st
    ours1 = _render(sc, "STBVH", str(tmp_path / "walker_auto1.exr"), seed=1)
    monkeypatch.setattr(motion_tracks, "SPLIT_DEFORMATION", False)
    lib.fixed(body, 3)
    baked3 = _render(sc, "STBVH", str(tmp_path / "walker_baked3.exr"), seed=0)
    lib.fixed(body, 33)
    ref = _render(sc, "STBVH", str(tmp_path / "walker_baked33.exr"), seed=0)
    noise = tile_rmse(ours, ours1)
    err, err3 = tile_rmse(ours, ref), tile_rmse(baked3, ref)
    print("walker: Auto split vs 33 baked steps %.5f, 3 baked steps vs 33 %.5f, seed-to-seed %.5f; %s" % (
        err, err3, noise, summary))
    assert "Cesium_Man 2 " in summary and "%d transform samples" % st["transform_samples"] in summary, summary
    assert err <= bound(noise), (err, noise)
    assert err3 > 2 * bound(noise), (err3, noise)


@needs_renderer
def test_travelling_walker_at_defaults_matches_cycles(tmp_path):
    """Both engines at their defaults: 3 object-space vertex steps and 3 decomposed transform samples."""
    sc, _ = travelling_walker()
    err, noise, _, _ = compare_with_cycles(sc, tmp_path, "travelling_walker")
    assert err <= bound(noise), (err, noise)


def walker_crowd(n=6):
    """n collection instances (empties) of the walker's collection (armature + mesh), half of them moving."""
    from test_shading_vs_cycles import cesium_man
    sc = cesium_man()
    # 4.x's glTF importer adds a bone-shape mesh ("Icosphere", the bones' custom_shape, in a hidden
    # collection): a display helper, not part of the walker.
    shapes = {b.custom_shape for a in sc.objects if a.type == "ARMATURE" for b in a.pose.bones}
    body = next(ob for ob in sc.objects if ob.type == "MESH" and ob not in shapes)
    coll = bpy.data.collections.new("Walker")
    for ob in [o for o in sc.objects if o.type in ("MESH", "ARMATURE") and o not in shapes]:
        for c in ob.users_collection:  # the glTF importer's collection (4.x) or the scene's
            c.objects.unlink(ob)
        coll.objects.link(ob)
    for i in range(n):
        e = bpy.data.objects.new("Copy%d" % i, None)
        e.instance_type, e.instance_collection = "COLLECTION", coll
        sc.collection.objects.link(e)
        e.location = (1.0 * i - 0.5 * n, 2.0 * (i % 2), 0.0)
        if i % 2:
            lib.key_linear(e, "location", [(FRAME, e.location[1]), (FRAME + 1, e.location[1] + 1.0)], index=1)
    sc.frame_set(FRAME)
    return sc, body


def test_collection_instances_of_a_walker_share_one_deforming_prototype():
    sc, body = walker_crowd(6)
    ex = export(sc)
    copies = [g for g in ex.geometries if g["name"].endswith(body.name)]
    assert len(copies) == 6 and all("instance" in g for g in copies), [g["name"] for g in ex.geometries]
    assert len(ex.prototypes) == 1 and ex.prototypes[0]["positions"].shape[0] == 3  # one walk, 3 steps
    assert {g["instance"]["prototype"] for g in copies} == {0}
    assert sorted(g["steps"] for g in copies) == [1, 1, 1, 3, 3, 3]  # the moving half has transform samples
    from stbvh_render import engine
    from stbvh_render.sync import scene as sync_scene
    assert "1 prototypes, 6 instances, 12 transform samples" in sync_scene.steps_summary(ex)


@needs_renderer
def test_textured_collection_instances_share_one_prototype(tmp_path):
    """Textured copies are instances of one prototype holding the corner UVs (test_textured_instances.py
    compares them with baked copies and Cycles), and the texture reaches the image."""
    from test_instancing import scatter_scene
    from test_materials_cycles import checker_image, textured
    sc = scatter_scene()
    cube = bpy.data.objects["TreeCube"]
    cube.data.uv_layers.new(name="UVMap")  # a new layer maps every face onto the unit square
    cube.data.materials.clear()
    cube.data.materials.append(textured("Checker", checker_image("scatter_tex")))
    ex = export(sc)
    copies = [g for g in ex.geometries if "instance" in g]
    assert len(ex.prototypes) == 1 and len(copies) == 24
    assert ex.prototypes[0]["uvs"].shape == (12, 3, 2)
    ours = _render(sc, "STBVH", str(tmp_path / "tex_baked.exr"), seed=0)
    assert np.isfinite(ours).all() and ours[..., :3].std() > 0.0
