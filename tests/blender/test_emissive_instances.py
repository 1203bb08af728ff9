"""Emissive meshes become instance prototypes too (the light set holds their triangles per instance): glowing
collection instances light a floor as the same copies baked into world space do (static, within the
seed-to-seed noise, and no noisier), and, some spinning, as Cycles does."""

import math

import bpy

import addon_testlib as lib
from test_addon_engine import needs_renderer
from test_instancing import export
from test_instancing_cycles import check_against_cycles
from test_shading_vs_cycles import _render, bound, grey_everything, tile_rmse


def glowing_scatter_scene(n=6):
    """n collection instances of one small emissive cube above a grey floor, every other one spinning; a dim
    world and no other light, so the floor is lit by the instances alone."""
    sc = lib.fresh_scene(res=(64, 48))
    lib.add_grid(sc, "Floor", 2, 2, size=8.0).location = (0, 0, -0.6)
    grey_everything(sc)
    glow = bpy.data.materials.new("Glow")
    glow.use_nodes = True
    nodes = glow.node_tree.nodes
    nodes.remove(nodes["Principled BSDF"])
    em = nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 4.0
    glow.node_tree.links.new(em.outputs[0], nodes["Material Output"].inputs["Surface"])
    cube = lib.add_cube(sc, "LampCube", size=0.4)
    cube.data.materials.append(glow)
    for i, e in enumerate(lib.collection_instances(sc, cube, "Lamp", "Lamp", n)):
        e.location = ((i % 3) * 2.0 - 2.0, (i // 3) * 2.0 - 1.0, 0.3)
        e.scale = (1.0 + 0.5 * (i % 2), 1.0, 0.6)
        if i % 2:
            lib.key_linear(e, "rotation_euler", [(1, 0.0), (11, 10 * math.radians(200))], index=2)
    lib.add_camera(sc, location=(0, -7, 5), look_at=(0, 0, 0), lens=35.0)
    world = bpy.data.worlds.new("World")
    world.color = (0.02, 0.02, 0.02)
    world.use_nodes = False
    sc.world = world
    sc.view_settings.view_transform = "Standard"
    sc.frame_set(5)
    return sc


def test_emissive_copies_export_as_instances_of_one_prototype():
    ex = export(glowing_scatter_scene())
    inst = [g for g in ex.geometries if "instance" in g]
    assert len(inst) == 6 and len(ex.prototypes) == 1
    assert sorted(g["steps"] for g in inst) == [1, 1, 1, 3, 3, 3]


@needs_renderer
def test_emissive_instances_light_the_floor_as_the_baked_copies(tmp_path, monkeypatch):
    from stbvh_render import engine
    from stbvh_render.sync import objects as sync_objects
    sc = glowing_scatter_scene()
    for ob in sc.objects:  # static: baked copies at 3 vertex steps would cut the spinning ones' arcs
        ob.animation_data_clear()
    sc.frame_set(5)
    ours = _render(sc, "STBVH", str(tmp_path / "glow_instanced0.exr"), seed=0)
    stats = dict(engine.LAST["stats"]["accel"])
    ours1 = _render(sc, "STBVH", str(tmp_path / "glow_instanced1.exr"), seed=1)
    monkeypatch.setattr(sync_objects, "is_rigid_instance", lambda tr: False)
    baked = _render(sc, "STBVH", str(tmp_path / "glow_baked0.exr"), seed=0)
    baked1 = _render(sc, "STBVH", str(tmp_path / "glow_baked1.exr"), seed=1)
    assert stats["instances"] == 6 and stats["prototypes"] == 1, stats
    n_i, n_b = tile_rmse(ours, ours1), tile_rmse(baked, baked1)
    noise = math.sqrt((n_i ** 2 + n_b ** 2) / 2)
    err = tile_rmse(ours, baked)
    print("glowing scatter: instanced vs baked tile RMSE %.6f; seed-to-seed instanced %.6f, baked %.6f" % (
        err, n_i, n_b))
    assert n_i < 1.5 * n_b, (n_i, n_b)  # sampled as lights: no noisier than the baked emitters
    assert err <= bound(noise), (err, noise)


@needs_renderer
def test_emissive_instances_match_cycles(tmp_path):
    check_against_cycles(glowing_scatter_scene(), tmp_path, "glowing_scatter")
