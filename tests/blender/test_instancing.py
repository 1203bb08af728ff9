"""Rigid motion as transform motion, and shared prototypes, through the add-on.

- A fast-spinning wheel at all defaults (3 samples in both engines) against Cycles, within the engines'
  seed-to-seed noise measured in the test (the bound of test_shading_vs_cycles). Before instancing, STBVH's
  3 vertex steps cut the arcs into chords and the blur shrank toward the hub.
- Collection instances of one mesh export as one prototype with many instances; the instanced render equals
  the render with every copy baked into world space (instancing switched off), within noise.
"""

import math

import bpy
import numpy as np
import pytest

import addon_testlib as lib
from test_addon_engine import needs_renderer
from test_shading_vs_cycles import bound, compare_with_cycles, grey_everything, tile_rmse, _render


def add_sun(sc, tilt_deg, turn_deg):
    """A 3 W/m^2 sun tilted about x, then turned about z."""
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy = 3.0
    sob = bpy.data.objects.new("Sun", sun)
    sc.collection.objects.link(sob)
    sob.rotation_euler = (math.radians(tilt_deg), 0, math.radians(turn_deg))


def wheel_scene(turn_per_frame=math.radians(300), floor=True):
    """Six spokes spinning about the view axis: 150 degrees during the 0.5-frame shutter."""
    import bmesh
    sc = lib.fresh_scene(res=(96, 72))
    bm = bmesh.new()
    for k in range(6):
        a = 2 * math.pi * k / 6
        geom = bmesh.ops.create_cube(bm, size=1.0)
        verts = geom["verts"]
        bmesh.ops.scale(bm, vec=(1.3, 0.3, 0.3), verts=verts)  # separate spokes: no overlapping faces at the hub
        bmesh.ops.translate(bm, vec=(1.0, 0, 0), verts=verts)
        bmesh.ops.rotate(bm, cent=(0, 0, 0), matrix=__import__("mathutils").Matrix.Rotation(a, 3, "Y"), verts=verts)
    me = bpy.data.meshes.new("Wheel")
    bm.to_mesh(me)
    bm.free()
    wheel = bpy.data.objects.new("Wheel", me)
    sc.collection.objects.link(wheel)
    lib.key_linear(wheel, "rotation_euler", [(1, 0.0), (11, 10 * turn_per_frame)], index=1)
    if floor:
        plane = lib.add_grid(sc, "Floor", 2, 2, size=6.0)
        plane.location = (0, 1.5, 0)
        plane.rotation_euler = (math.radians(90), 0, 0)
    grey_everything(sc)
    lib.add_camera(sc, location=(0, -7, 0), look_at=(0, 0, 0), lens=40.0)
    add_sun(sc, 80, 20)
    world = bpy.data.worlds.new("World")
    world.color = (0.2, 0.2, 0.2)
    world.use_nodes = False
    sc.world = world
    sc.view_settings.view_transform = "Standard"
    sc.frame_set(5)
    return sc


def export(sc):
    from stbvh_render import engine
    from stbvh_render import dump as addon_dump
    return engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(sc))


def test_spinning_rigid_wheel_exports_as_one_instance_with_three_transform_samples():
    sc = wheel_scene()
    ex = export(sc)
    wheel = next(g for g in ex.geometries if g["name"] == "Wheel")
    assert "instance" in wheel and wheel["instance"]["matrices"].shape == (3, 4, 4)
    assert len(ex.prototypes) == 1 and ex.prototypes[0]["positions"].shape[0] == 1  # the mesh once
    floor = next(g for g in ex.geometries if g["name"] == "Floor")
    assert "instance" not in floor  # static and not shared: baked as before
    # World positions are still available on demand (dumps, tools): the transforms at the 3 sample times.
    assert wheel["positions"].shape == (3, len(ex.prototypes[0]["positions"][0]), 3)


def test_instance_rigid_off_bakes_the_wheel_at_its_vertex_steps():
    sc = wheel_scene()
    inst = next(g for g in export(sc).geometries if g["name"] == "Wheel")
    sc.stbvh.instance_rigid = False
    try:
        ex = export(sc)
    finally:
        sc.stbvh.instance_rigid = True
    wheel = next(g for g in ex.geometries if g["name"] == "Wheel")
    assert "instance" not in wheel and not ex.prototypes
    # the same 3 samples, now as world-space vertex steps: the instance's transforms applied to its mesh
    assert wheel["positions"].shape == inst["positions"].shape
    np.testing.assert_allclose(wheel["positions"], inst["positions"], atol=1e-5)


@needs_renderer
def test_spinning_wheel_at_defaults_matches_cycles(tmp_path):
    sc = wheel_scene()
    err, noise, ours, ref = compare_with_cycles(sc, tmp_path, "spinning_wheel")
    # The blur reaches the spoke tips: the outer ring of the wheel is as bright as in Cycles.
    assert err <= bound(noise), (err, noise)


@needs_renderer
def test_vertex_baking_at_three_steps_would_not_match(tmp_path, monkeypatch):
    """The comparison above can fail: the same wheel baked at 3 vertex steps (chords) is far off Cycles."""
    from stbvh_render import engine
    from stbvh_render.sync import objects as sync_objects
    sc = wheel_scene()
    monkeypatch.setattr(sync_objects, "is_rigid_instance", lambda tr: False)
    err, noise, _, _ = compare_with_cycles(sc, tmp_path, "spinning_wheel_baked")
    assert err > 2 * bound(noise), (err, noise)


def scatter_scene(n=24):
    """n collection instances (empties) of one cube collection, static, on a floor."""
    sc = lib.fresh_scene(res=(64, 48))
    cube = lib.add_cube(sc, "TreeCube", size=0.6)
    for i, e in enumerate(lib.collection_instances(sc, cube, "Tree", "Inst", n)):
        e.location = ((i % 6) - 2.5, (i // 6) * 1.2 - 1.5, 0.0)
        e.rotation_euler = (0.3 * i, 0.1 * i, 0.7 * i)
    lib.add_grid(sc, "Floor", 2, 2, size=8.0).location = (0, 0, -0.6)
    grey_everything(sc)
    lib.add_camera(sc, location=(0, -9, 6), look_at=(0, 0, 0), lens=35.0)
    add_sun(sc, 40, 30)
    return sc


def test_collection_instances_share_one_prototype():
    sc = scatter_scene()
    ex = export(sc)
    inst = [g for g in ex.geometries if "instance" in g]
    assert len(inst) == 24 and len(ex.prototypes) == 1
    assert all(g["instance"]["prototype"] == 0 and g["steps"] == 1 for g in inst)


@needs_renderer
def test_collection_instances_render_as_the_baked_copies(tmp_path, monkeypatch):
    from stbvh_render import engine
    from stbvh_render.sync import objects as sync_objects
    sc = scatter_scene()
    ours = _render(sc, "STBVH", str(tmp_path / "scatter_instanced.exr"), seed=0)
    stats = dict(engine.LAST["stats"]["accel"])
    ours1 = _render(sc, "STBVH", str(tmp_path / "scatter_instanced1.exr"), seed=1)
    monkeypatch.setattr(sync_objects, "is_rigid_instance", lambda tr: False)
    baked = _render(sc, "STBVH", str(tmp_path / "scatter_baked.exr"), seed=0)
    assert stats["instances"] == 24 and stats["prototypes"] == 1
    noise = tile_rmse(ours, ours1)
    err = tile_rmse(ours, baked)
    print("scatter: instanced vs baked tile RMSE %.6f, seed-to-seed %.6f" % (err, noise))
    assert err < 0.25 * noise + 1e-4, (err, noise)  # the same sampling, the same surfaces up to float error


def particle_scene(count=30):
    """An emitter plane whose particles (all born at frame 1, static) instance one small cube object."""
    sc = lib.fresh_scene(res=(64, 48))
    cube = lib.add_cube(sc, "Pebble", size=0.3)
    cube.location = (0, 0, -50)  # the source object itself is out of view
    plane = lib.add_grid(sc, "Emitter", 4, 4, size=3.0)
    mod = plane.modifiers.new("Particles", "PARTICLE_SYSTEM")
    ps = mod.particle_system.settings
    ps.count, ps.frame_start, ps.frame_end, ps.lifetime = count, 1, 1, 500
    ps.physics_type = "NO"
    ps.render_type, ps.instance_object = "OBJECT", cube
    ps.particle_size = 1.0
    ps.use_rotations, ps.rotation_mode, ps.rotation_factor_random = True, "GLOB_X", 1.0
    grey_everything(sc)
    lib.add_camera(sc, location=(0, -7, 5), look_at=(0, 0, 0), lens=35.0)
    add_sun(sc, 40, 30)
    sc.frame_set(2)
    return sc


def test_particle_instances_share_one_prototype():
    ex = export(particle_scene())
    inst = [g for g in ex.geometries if "instance" in g]
    assert len(inst) >= 30, [g["name"] for g in ex.geometries]  # the particles (+ the source cube, same mesh)
    assert len({g["instance"]["prototype"] for g in inst}) == 1 and len(ex.prototypes) == 1


@needs_renderer
def test_particle_instances_render_as_the_baked_copies(tmp_path, monkeypatch):
    from stbvh_render import engine
    from stbvh_render.sync import objects as sync_objects
    sc = particle_scene()
    ours = _render(sc, "STBVH", str(tmp_path / "particles_instanced.exr"), seed=0)
    ours1 = _render(sc, "STBVH", str(tmp_path / "particles_instanced1.exr"), seed=1)
    monkeypatch.setattr(sync_objects, "is_rigid_instance", lambda tr: False)
    baked = _render(sc, "STBVH", str(tmp_path / "particles_baked.exr"), seed=0)
    noise, err = tile_rmse(ours, ours1), tile_rmse(ours, baked)
    print("particles: instanced vs baked tile RMSE %.6f, seed-to-seed %.6f" % (err, noise))
    assert ours[..., :3].std() > 0.01  # the pebbles are in view
    assert err < 0.25 * noise + 1e-4, (err, noise)
