"""Transform-only edits of the Rendered viewport (viewport_edits): the moved object's instance matrix, or a
baked object's own arrays, equal a fresh export's; only the top level is rebuilt on the kept prototypes."""

import bpy
import numpy as np

import addon_testlib as lib


def _export(instance_all):
    from stbvh_render.sync import scene as scene_sync
    dg = bpy.context.evaluated_depsgraph_get()
    return scene_sync.export_frame(dg, lambda f, s=0.0: None, motion_blur=False, instance_all=instance_all), dg


def _scene():
    lib.fresh_scene(res=(32, 24))
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0.0, 0.0, 0.5))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, location=(2.0, 0.0, 0.5))
    bpy.context.object.name = "Ball"
    bpy.ops.object.shade_smooth()
    bpy.ops.object.camera_add(location=(0.0, -6.0, 2.0), rotation=(1.3, 0.0, 0.0))
    bpy.context.scene.camera = bpy.context.object


def _move():
    ob = bpy.data.objects["Ball"]
    ob.location = (-1.0, 1.5, 0.7)
    ob.rotation_euler = (0.3, 0.2, 1.0)
    ob.scale = (1.0, 2.0, 0.5)
    bpy.context.view_layer.update()


def _by_name(ex, name):
    return next(g for g in ex.geometries if g["name"] == name)


def test_instances_are_replaced_and_only_the_top_level_is_built():
    from stbvh_render import native, viewport_edits
    _scene()
    ex, _ = _export(True)
    assert all("instance" in g for g in ex.geometries)  # the viewport's layout: one prototype per object
    stbvh = native.import_stbvh()
    protos = [None] * len(ex.prototypes)
    native.build_accel(stbvh, ex, prototype_accels=protos)
    kept = list(protos)
    _move()
    moved = viewport_edits.replace_transforms(ex, bpy.context.evaluated_depsgraph_get())
    assert moved == (1, 0)
    fresh, _ = _export(True)
    assert np.allclose(_by_name(ex, "Ball")["instance"]["matrices"], _by_name(fresh, "Ball")["instance"]["matrices"])
    accel = native.build_accel(stbvh, ex, prototype_accels=protos)
    assert all(a is b for a, b in zip(protos, kept))  # the prototypes' BVHs were reused, not built again
    hit = accel.intersect(np.array([[-1.0, -5.0, 0.7]], np.float32), np.array([[0.0, 1.0, 0.0]], np.float32),
                          np.array([0.5], np.float32))
    assert hit["t"][0] < 10.0  # the ball is where it was moved to
    ex.cleanup()
    fresh.cleanup()


def test_a_baked_object_moves_alone():
    from stbvh_render import viewport_edits
    _scene()
    ex, _ = _export(False)
    assert all("instance" not in g for g in ex.geometries)  # unshared static meshes are baked
    _move()
    moved = viewport_edits.replace_transforms(ex, bpy.context.evaluated_depsgraph_get())
    assert moved == (0, 1)
    fresh, _ = _export(False)
    a, b = _by_name(ex, "Ball"), _by_name(fresh, "Ball")
    assert np.allclose(a["positions"], b["positions"], atol=1e-5)
    assert np.allclose(a["normals"], b["normals"], atol=1e-4)
    assert np.allclose(_by_name(ex, "Cube")["positions"], _by_name(fresh, "Cube")["positions"])
    ex.cleanup()
    fresh.cleanup()


def test_only_transform_updates_count():
    from stbvh_render import viewport_edits
    _scene()
    bpy.context.view_layer.update()  # the scene's own creation evaluated first
    seen = []

    def handler(scene, dg):
        seen.append(viewport_edits.transform_only(dg))
    bpy.app.handlers.depsgraph_update_post.append(handler)
    try:
        _move()
        bpy.data.objects["Ball"].data.materials.append(bpy.data.materials.new("M"))
        bpy.context.view_layer.update()
    finally:
        bpy.app.handlers.depsgraph_update_post.remove(handler)
    assert seen[0] is True and seen[-1] is False, seen
