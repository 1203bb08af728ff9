"""The sampler on real animated glTF models (../shared/scenes): skinned deformation and rigid wheels."""

import math
import os

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import shared_scenes

SCENES = shared_scenes.scenes_dir()
FRAME = 10


def import_gltf(name):
    path = os.path.join(SCENES, name)
    if not os.path.exists(path):
        pytest.skip("%s not available" % path)
    # Debian's numpy 1.24 removed the aliases the bundled importer still uses (scenes/README.md)
    for alias, typ in (("bool", bool), ("int", int), ("float", float), ("object", object)):
        if alias not in np.__dict__:
            setattr(np, alias, typ)
    sc = lib.fresh_scene()
    assert bpy.ops.import_scene.gltf(filepath=path) == {"FINISHED"}
    lib.add_camera(sc, location=(0, -10, 2))
    return sc


def world_vertices(ob):
    """Independent read of an object's evaluated world-space vertices."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    me = ev.to_mesh()
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    m = np.array(ev.matrix_world)
    ev.to_mesh_clear()
    return co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]


@pytest.mark.parametrize("position", ["CENTER", "END"])
def test_skinned_fox_steps_match_independent_evaluation(position):
    sc = import_gltf("Fox.glb")
    lib.set_position(sc, position)
    fox = bpy.data.objects["fox"]
    lib.fixed(fox, 5)
    sc.frame_set(FRAME)
    res, tracks = lib.sample(sc)
    tr = tracks["fox"]
    assert tr.deform and tr.chosen_steps == 5 and not tr.topology_changed
    pos = tr.bake()
    assert np.abs(pos[-1] - pos[0]).max() > 0.5            # the walk moves vertices (cm units)
    for k, tau in enumerate(tr.times):
        f = lib.expected_frame(FRAME, tau, 0.5, position)
        sc.frame_set(math.floor(f), subframe=f - math.floor(f))
        np.testing.assert_allclose(pos[k], world_vertices(fox), atol=1e-2)
    sc.frame_set(FRAME)


def test_skinned_fox_auto_and_deformation_switch():
    sc = import_gltf("Fox.glb")
    fox = bpy.data.objects["fox"]
    lib.auto(fox, 0.01, dense=33)      # 0.1 mm on a 165-unit fox: curved vertex paths need steps
    sc.frame_set(FRAME)
    _, tracks = lib.sample(sc)
    assert tracks["fox"].chosen_steps > 2
    fox.stbvh.use_deform_blur = False  # the fox object itself does not move: rigid-only is static
    _, tracks = lib.sample(sc)
    assert tracks["fox"].chosen_steps == 1


def test_milk_truck_wheels_get_more_steps_than_the_static_body():
    sc = import_gltf("CesiumMilkTruck.glb")
    sc.render.motion_blur_shutter = 1.0
    for ob in bpy.data.objects:
        if ob.type == "MESH":
            lib.auto(ob, 2e-5, dense=49)
    sc.frame_set(FRAME)
    _, tracks = lib.sample(sc)
    assert tracks["Cesium_Milk_Truck"].chosen_steps == 1
    wheels = [t for n, t in tracks.items() if n.startswith("Wheels")]
    assert len(wheels) == 2
    assert all(t.chosen_steps > 2 for t in wheels), [t.chosen_steps for t in wheels]
