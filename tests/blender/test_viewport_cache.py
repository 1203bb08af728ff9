"""What the Rendered viewport keeps between full syncs (viewport_cache): unchanged objects' mesh arrays and
their prototypes' built BVHs. An export with kept meshes equals a fresh one (arrays, and the rendered
image bit for bit); an added object is the only one read and built; an edited mesh, a material update and
an undo drop what they may have changed. The updates are the depsgraph's own (``depsgraph_update_post``)."""

import bpy
import numpy as np
import pytest

import addon_testlib as lib


def _scene():
    lib.fresh_scene(res=(48, 32))
    bpy.ops.mesh.primitive_plane_add(size=10.0)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(-1.0, 0.0, 0.5))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, location=(1.0, 0.0, 0.5))
    bpy.context.object.name = "Ball"
    bpy.ops.object.shade_smooth()
    bpy.ops.object.light_add(type="AREA", location=(0.0, -1.0, 4.0))
    bpy.context.object.data.energy = 300.0
    bpy.ops.object.camera_add(location=(0.0, -6.0, 2.5), rotation=(1.2, 0.0, 0.0))
    bpy.context.scene.camera = bpy.context.object
    bpy.context.view_layer.update()


class Updates:
    """Feeds every depsgraph update to ``kept.invalidate``, as view_update does before a sync."""

    def __init__(self, kept):
        self.kept, self.kinds = kept, []

    def __call__(self, scene, depsgraph):
        self.kinds += [type(u.id).__name__ for u in depsgraph.updates]
        self.kept.invalidate(depsgraph)

    def __enter__(self):
        bpy.app.handlers.depsgraph_update_post.append(self)
        return self

    def __exit__(self, *exc):
        bpy.app.handlers.depsgraph_update_post.remove(self)


def _export(kept=None):
    from stbvh_render.sync import scene as scene_sync
    dg = bpy.context.evaluated_depsgraph_get()
    return scene_sync.export_frame(dg, lambda f, s=0.0: None, motion_blur=False, instance_all=True, kept=kept)


def _same_arrays(a, b):
    assert [p["name"] for p in a.prototypes] == [p["name"] for p in b.prototypes]
    for pa, pb in zip(a.prototypes, b.prototypes):
        for k in ("positions", "triangles", "normals", "materials", "uvs", "attributes"):
            x, y = pa.get(k), pb.get(k)
            assert (x is None) == (y is None), (pa["name"], k)
            if x is not None:
                assert np.array_equal(x, y), (pa["name"], k)
    assert a.prototype_keys == b.prototype_keys


def _image(ex, prototypes):
    from stbvh_render import viewport, viewport_render
    settings = dict(viewport.viewport_settings(bpy.context.scene), samples=4, seed=0)
    t = viewport_render.ViewportRender(ex, {}, settings, coarse=False, prototypes=prototypes).start()
    assert t.wait(300) and t.error is None, t.error
    return t.latest()[1]


def test_kept_meshes_give_the_fresh_export():
    from stbvh_render import viewport_cache
    _scene()
    kept = viewport_cache.KeptMeshes()
    first = _export(kept)
    assert kept.misses == 3 and kept.hits == 0
    again = _export(kept)
    assert kept.hits == 3
    fresh = _export()
    _same_arrays(again, fresh)
    for ex in (first, again, fresh):
        ex.cleanup()


def _built_export(kept):
    """The scene exported with ``kept`` and every prototype built (by a render): (export, built BVHs)."""
    ex = _export(kept)
    protos = [None] * len(ex.prototypes)
    _image(ex, protos)
    assert all(a is not None for a in protos)
    return ex, protos


def _equals_fresh(new, protos):
    """A fresh export (nothing kept) has ``new``'s arrays, and renders ``new`` with ``protos`` bit for bit."""
    fresh = _export()
    _same_arrays(new, fresh)
    assert np.array_equal(_image(new, protos), _image(fresh, [None] * len(fresh.prototypes)))
    return fresh


def test_an_added_object_is_read_and_built_alone():
    from stbvh_render import viewport_cache
    _scene()
    kept = viewport_cache.KeptMeshes()
    old, old_protos = _built_export(kept)
    with Updates(kept) as updates:
        bpy.ops.mesh.primitive_monkey_add(size=0.8, location=(0.0, 1.0, 0.6))
        bpy.context.view_layer.update()
    assert "Object" in updates.kinds
    new = _export(kept)
    assert kept.hits == 3, (kept.hits, kept.misses, updates.kinds)  # the plane, cube and ball were not read again
    protos = viewport_cache.reused_prototypes(old.prototype_keys, old_protos, new.prototype_keys)
    assert sum(a is not None for a in protos) == 3 and len(protos) == 4
    fresh = _equals_fresh(new, protos)
    for ex in (old, new, fresh):
        ex.cleanup()


def test_a_deleted_object_reuses_every_other_build():
    from stbvh_render import viewport_cache
    _scene()
    kept = viewport_cache.KeptMeshes()
    old, old_protos = _built_export(kept)
    with Updates(kept):
        bpy.data.objects.remove(bpy.data.objects["Cube"], do_unlink=True)
        bpy.context.view_layer.update()
    new = _export(kept)
    kept.prune()
    assert sorted(kept.meshes) == ["Ball", "Plane"]  # the deleted cube's arrays are not held
    protos = viewport_cache.reused_prototypes(old.prototype_keys, old_protos, new.prototype_keys)
    assert len(protos) == 2 and all(a is not None for a in protos)
    fresh = _equals_fresh(new, protos)
    for ex in (old, new, fresh):
        ex.cleanup()


def test_an_edited_mesh_is_read_again():
    from stbvh_render import viewport_cache
    _scene()
    kept = viewport_cache.KeptMeshes()
    _export(kept).cleanup()
    with Updates(kept):
        me = bpy.data.objects["Ball"].data
        me.vertices[0].co.z += 0.5
        me.update()
        bpy.context.view_layer.update()
    assert "Ball" not in kept.meshes and "Cube" in kept.meshes
    new = _export(kept)
    fresh = _export()
    _same_arrays(new, fresh)
    for ex in (new, fresh):
        ex.cleanup()


def test_a_new_material_in_a_slot_drops_that_object():
    """Assigning another (existing, unedited) material: its Normal Map nodes may ask for tangents."""
    from stbvh_render import viewport_cache
    _scene()
    other = bpy.data.materials.new("Other")
    bpy.data.objects["Cube"].data.materials.append(other)
    bpy.data.objects["Ball"].data.materials.append(None)
    bpy.context.view_layer.update()
    kept = viewport_cache.KeptMeshes()
    _export(kept).cleanup()
    with Updates(kept):
        bpy.data.objects["Ball"].material_slots[0].material = other
        bpy.context.view_layer.update()
    assert "Ball" not in kept.meshes and "Plane" in kept.meshes


@pytest.mark.parametrize("what", ["material", "undo"])
def test_a_material_update_or_an_undo_drops_every_kept_mesh(what):
    from stbvh_render import viewport_cache
    _scene()
    kept = viewport_cache.KeptMeshes()
    _export(kept).cleanup()
    assert len(kept.meshes) == 3
    with Updates(kept):
        if what == "material":
            mat = bpy.data.materials.new("Edited")
            bpy.data.objects["Ball"].data.materials.append(mat)
            mat.diffuse_color = (1.0, 0.0, 0.0, 1.0)
        else:
            viewport_cache.on_undo()  # what undo_post and redo_post call
            bpy.data.objects["Ball"].location.x += 0.1  # any later update
        bpy.context.view_layer.update()
    assert kept.meshes == {}


def test_the_undo_handlers_are_registered():
    from stbvh_render import viewport_cache
    lib.ensure_addon()
    assert viewport_cache.on_undo in bpy.app.handlers.undo_post
    assert viewport_cache.on_undo in bpy.app.handlers.redo_post
