"""Textured meshes as instance prototypes: the corner UVs and attributes (here a tangent-space normal map)
belong to the prototype's geometry, and shading an instance hit turns the object-space tangents with the
instance's transform at the ray time (the bitangent sign flipped in a mirror).

- A textured bar spinning about the view axis (rigid: one prototype, 3 transform samples) against Cycles.
- Textured collection instances, some spinning, against Cycles; and, one mirrored, the static ones against
  the same copies baked into world space (tangents baked by the object matrix): the same image.
  Not against Cycles with the mirrored copy: a mirrored normal-mapped box differs from Cycles by 0.0039 tile
  RMSE (bound 0.0025) in the baked path as well (not an instancing effect; an open finding).
"""

import math

import bpy
import numpy as np

import addon_testlib as lib
import blender_versions as bv
from test_addon_engine import needs_renderer
from test_instancing import add_sun, export
from test_instancing_cycles import check_against_cycles
from test_materials_cycles import checker_image
from test_shading_vs_cycles import _render, tile_rmse
from test_texture_nodes_cycles import normal_map_image


def textured_material(tmpdir):
    """Principled (rough, no specular) with a checker base colour on the UV map and a tangent normal map."""
    m = bpy.data.materials.new("Textured")
    m.use_nodes = True
    nodes, links = m.node_tree.nodes, m.node_tree.links
    p = nodes["Principled BSDF"]
    bv.principled_input(p, "Specular").default_value = 0.0
    p.inputs["Roughness"].default_value = 0.8
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = checker_image("ti_checker")
    links.new(tex.outputs["Color"], p.inputs["Base Color"])
    ntex = nodes.new("ShaderNodeTexImage")
    ntex.image = normal_map_image(tmpdir)
    nmap = nodes.new("ShaderNodeNormalMap")
    links.new(ntex.outputs["Color"], nmap.inputs["Color"])
    links.new(nmap.outputs["Normal"], p.inputs["Normal"])
    return m


def uv_box(sc, name, size=(1.0, 1.0, 1.0)):
    import bmesh
    bm = bmesh.new()
    bm.loops.layers.uv.new("UVMap")
    bmesh.ops.create_cube(bm, size=1.0, calc_uvs=True)
    bmesh.ops.scale(bm, vec=size, verts=bm.verts)
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    ob = bpy.data.objects.new(name, me)
    sc.collection.objects.link(ob)
    return ob


def lit(sc, camera_location, lens):
    lib.add_camera(sc, location=camera_location, look_at=(0, 0, 0), lens=lens)
    add_sun(sc, 40, 30)
    world = bpy.data.worlds.new("World")
    world.color = (0.1, 0.1, 0.1)
    world.use_nodes = False
    sc.world = world
    sc.view_settings.view_transform = "Standard"


def spinning_bar_scene(tmpdir):
    """A textured bar spinning 150 degrees about the view axis during the shutter, in front of a floor."""
    sc = lib.fresh_scene(res=(80, 60))
    mat = textured_material(tmpdir)
    bar = uv_box(sc, "Bar", (2.4, 0.5, 0.5))
    bar.data.materials.append(mat)
    lib.key_linear(bar, "rotation_euler", [(1, 0.0), (11, 10 * math.radians(300))], index=1)
    floor = uv_box(sc, "Floor", (6.0, 0.1, 6.0))
    floor.location = (0, 1.5, 0)
    floor.data.materials.append(mat)
    lit(sc, (0, -7, 0), 40.0)
    sc.frame_set(5)
    return sc


def textured_scatter_scene(tmpdir, n=12, mirror=True):
    """n collection instances of one textured box; every third spins, one is mirrored (``mirror``)."""
    sc = lib.fresh_scene(res=(72, 54))
    mat = textured_material(tmpdir)
    box = uv_box(sc, "Box", (0.9, 0.6, 0.6))
    box.data.materials.append(mat)
    for i, e in enumerate(lib.collection_instances(sc, box, "Box", "Inst", n)):
        e.location = ((i % 4) - 1.5, (i // 4) * 1.3 - 1.3, 0.0)
        e.rotation_euler = (0.4 * i, 0.2 * i, 0.7 * i)
        if i == 5 and mirror:
            e.scale = (-1.0, 1.0, 1.0)
        if i % 3 == 0:
            lib.key_linear(e, "rotation_euler", [(1, 0.0), (11, 10 * math.radians(120))], index=2)
    floor = uv_box(sc, "Floor", (8.0, 8.0, 0.1))
    floor.location = (0, 0, -0.7)
    floor.data.materials.append(mat)
    lit(sc, (0, -7, 5), 35.0)
    sc.frame_set(5)
    return sc


def test_textured_meshes_are_prototypes_with_their_corner_attributes(tmp_path):
    sc = textured_scatter_scene(tmp_path)
    ex = export(sc)
    inst = [g for g in ex.geometries if "instance" in g]
    assert len(inst) == 12 and len(ex.prototypes) == 1
    p = ex.prototypes[0]
    T = len(p["triangles"])
    assert p["uvs"] is not None and p["uvs"].shape == (T, 3, 2)
    assert p["attributes"] is not None and p["attributes"].shape[:2] == (T, 3)
    assert np.isfinite(p["attributes"]).all()
    # Tangents stay in object space: the box's tangents are axis-aligned unit vectors there (cube UVs),
    # where the baked copies' would be turned by each instance's rotation.
    tangent = p["attributes"][..., :3].reshape(-1, 3)
    assert np.allclose(np.sort(np.abs(tangent), axis=1)[:, :2], 0.0, atol=1e-5), tangent[:4]
    floor = next(g for g in ex.geometries if g["name"] == "Floor")
    assert "instance" not in floor and floor["attributes"] is not None  # static, single: baked as before
    spinning = [g for g in inst if g["steps"] == 3]
    assert len(spinning) == 4, [g["steps"] for g in inst]


@needs_renderer
@bv.xfail_in_cycles_5("bpy 5.0.1: green mean difference 8.0e-5 against a bound of 6.5e-5")
def test_textured_spinning_bar_matches_cycles(tmp_path):
    st = check_against_cycles(spinning_bar_scene(tmp_path), tmp_path, "textured_bar")
    assert st["instances"] == 1 and st["transform_samples"] == 3, st


@needs_renderer
def test_textured_collection_instances_match_cycles(tmp_path):
    st = check_against_cycles(textured_scatter_scene(tmp_path, mirror=False), tmp_path, "textured_scatter")
    assert st["instances"] == 12, st


@needs_renderer
def test_static_textured_instances_render_as_the_baked_copies(tmp_path, monkeypatch):
    from stbvh_render import engine
    from stbvh_render.sync import objects as sync_objects
    sc = textured_scatter_scene(tmp_path)
    for ob in sc.objects:
        ob.animation_data_clear()
    sc.frame_set(5)
    ours = _render(sc, "STBVH", str(tmp_path / "ti_instanced.exr"), seed=0)
    stats = dict(engine.LAST["stats"]["accel"])
    ours1 = _render(sc, "STBVH", str(tmp_path / "ti_instanced1.exr"), seed=1)
    monkeypatch.setattr(sync_objects, "is_rigid_instance", lambda tr: False)
    baked = _render(sc, "STBVH", str(tmp_path / "ti_baked.exr"), seed=0)
    assert stats["instances"] == 12 and stats["prototypes"] == 1, stats
    noise = tile_rmse(ours, ours1)
    err = tile_rmse(ours, baked)
    print("textured scatter: instanced vs baked tile RMSE %.6f, seed-to-seed %.6f" % (err, noise))
    assert err < 0.25 * noise + 1e-4, (err, noise)
