"""Instanced scenes at all defaults against Cycles: collection instances (some moving), particle instances
and a geometry-nodes scatter (Instance on Points, not realized).

Each renders through the add-on with one prototype shared by every copy (the stats say so) and matches
Cycles within the engines' seed-to-seed noise, measured in the test (``compare_with_cycles`` and ``bound``
of test_shading_vs_cycles: tile RMSE within 1.5x the noise of two renders plus 0.0005), and the image
mean within MEAN_SIGMAS (3) standard deviations of ours minus Cycles, from the seed-to-seed differences of
8x8-tile means of both engines (the mean bound of test_materials_cycles).
Figures are printed. Motion blur is on (Blender's default 0.5-frame shutter) and both engines use their
default motion settings (Cycles: 3 transform samples; STBVH: 3 transform samples on instances).
"""

import math

import bpy
import numpy as np

import addon_testlib as lib
import blender_versions as bv
from test_addon_engine import needs_renderer
from test_instancing import add_sun, particle_scene, scatter_scene
from test_materials_cycles import MEAN_SIGMAS
from test_shading_vs_cycles import bound, compare_with_cycles, grey_everything


def mean_bound(ours, ref, tmp_path, name):
    """(|mean difference| per channel, MEAN_SIGMAS standard deviations of it) from the four renders
    compare_with_cycles wrote: each engine's two seeds averaged (one seed alone put a correct render at
    3.0 sigmas in 4.5 with a trial roulette: 6 seeds of each engine gave means 0.40053 and 0.40053, where seed 0
    of STBVH was 0.40022)."""
    from test_addon_engine import load_pixels
    a1 = load_pixels(str(tmp_path / ("%s_stbvh1.exr" % name)))
    r1 = load_pixels(str(tmp_path / ("%s_cycles1.exr" % name)))

    def tiles(x):
        x = x[..., :3].astype(np.float64)
        h, w = x.shape[0] // 8, x.shape[1] // 8
        return x[:h * 8, :w * 8].reshape(h, 8, w, 8, 3).mean(axis=(1, 3)).reshape(-1, 3)
    d, do = tiles(ref) - tiles(r1), tiles(ours) - tiles(a1)
    # the standard error of (ours - Cycles) with one render each (a seed-to-seed difference has the variance of
    # such a difference), then with two renders each averaged
    se = np.sqrt((d.std(axis=0, ddof=1) ** 2 + do.std(axis=0, ddof=1) ** 2) / 2.0) / math.sqrt(len(d))
    se /= math.sqrt(2.0)
    mean = lambda x: x[..., :3].reshape(-1, 3).astype(np.float64).mean(0)  # noqa: E731
    diff = np.abs((mean(ours) + mean(a1)) / 2.0 - (mean(ref) + mean(r1)) / 2.0)
    print("%s: |mean difference| %s, bound %s" % (name, diff, MEAN_SIGMAS * se))
    return diff, MEAN_SIGMAS * se


def check_against_cycles(sc, tmp_path, name, prototypes=1):
    from stbvh_render import engine
    err, noise, ours, ref = compare_with_cycles(sc, tmp_path, name)
    st = dict(engine.LAST["stats"]["accel"])
    # compare_with_cycles renders STBVH first (seeds 0, 1): LAST is still the second STBVH render's
    print("%s: %s prototypes, %s instances, %s transform samples" % (
        name, st.get("prototypes"), st.get("instances"), st.get("transform_samples")))
    assert st.get("prototypes") == prototypes, st
    assert err <= bound(noise), (err, noise)
    diff, mb = mean_bound(ours, ref, tmp_path, name)
    assert np.all(diff <= mb), (diff, mb)
    return st


@needs_renderer
@bv.xfail_in_cycles_5("bpy 5.0.1: tile RMSE 0.0045 against a bound of 0.0036 (Cycles seed-to-seed 0.0021)")
def test_collection_instances_some_moving_match_cycles(tmp_path):
    sc = scatter_scene(n=12)
    for i, e in enumerate(ob for ob in sc.objects if ob.name.startswith("Inst")):
        if i % 3 == 0:  # a third slide and turn during the shutter
            lib.key_linear(e, "location", [(1, tuple(e.location)), (11, tuple(e.location + __import__(
                "mathutils").Vector((3.0, 0.0, 0.0))))])
            lib.key_linear(e, "rotation_euler", [(1, e.rotation_euler[2]), (11, e.rotation_euler[2] + 4.0)],
                           index=2)
    sc.frame_set(5)
    st = check_against_cycles(sc, tmp_path, "collection_instances")
    assert st["instances"] == 12 and st["transform_samples"] == 8 + 4 * 3, st  # static 1, moving 3 each


@needs_renderer
def test_particle_instances_match_cycles(tmp_path):
    sc = particle_scene()
    st = check_against_cycles(sc, tmp_path, "particle_instances")
    assert st["instances"] >= 30, st


def scatter_nodes(material):
    """Instance on Points of a 0.25 cube (with `material`) on the points of the object's geometry, each
    turned by its index."""
    ng = bpy.data.node_groups.new("Scatter", "GeometryNodeTree")
    bv.add_group_socket(ng, "INPUT", "NodeSocketGeometry", "Geometry")
    bv.add_group_socket(ng, "OUTPUT", "NodeSocketGeometry", "Geometry")
    gin, gout = ng.nodes.new("NodeGroupInput"), ng.nodes.new("NodeGroupOutput")
    iop = ng.nodes.new("GeometryNodeInstanceOnPoints")
    cube = ng.nodes.new("GeometryNodeMeshCube")
    cube.inputs["Size"].default_value = (0.25, 0.25, 0.25)
    index = ng.nodes.new("GeometryNodeInputIndex")
    turn = ng.nodes.new("ShaderNodeCombineXYZ")
    ng.links.new(index.outputs[0], turn.inputs["Z"])
    ng.links.new(gin.outputs[0], iop.inputs["Points"])
    setmat = ng.nodes.new("GeometryNodeSetMaterial")
    setmat.inputs["Material"].default_value = material
    ng.links.new(cube.outputs[0], setmat.inputs["Geometry"])
    ng.links.new(setmat.outputs[0], iop.inputs["Instance"])
    ng.links.new(turn.outputs[0], iop.inputs["Rotation"])
    ng.links.new(iop.outputs[0], gout.inputs[0])
    return ng


@needs_renderer
def test_geometry_nodes_scatter_matches_cycles(tmp_path):
    sc = lib.fresh_scene(res=(64, 48))
    grid = lib.add_grid(sc, "Scatter", 5, 4, size=2.5)   # 6 x 5 points
    lib.add_grid(sc, "Floor", 2, 2, size=8.0).location = (0, 0, -0.2)
    grey_everything(sc)
    grid.modifiers.new("GN", "NODES").node_group = scatter_nodes(bpy.data.materials["Grey"])
    lib.add_camera(sc, location=(0, -7, 5), look_at=(0, 0, 0), lens=35.0)
    add_sun(sc, 40, 30)
    sc.frame_set(2)
    st = check_against_cycles(sc, tmp_path, "gn_scatter")
    assert st["instances"] == 30, st
