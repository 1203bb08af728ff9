"""The mesh sync's fast reads (issue 21's sync phase) give what Blender's per-item reads give: triangles from the
loops' vertex indices (uint32 raw copies), materials from the face attribute, positions from the "position"
attribute (3.5+), corner normals, UVs and colours gathered with ``np.take``."""

import bmesh
import bpy
import numpy as np

import addon_testlib as lib


def _reference(me):
    """Blender's own per-item reads (int32 buffers: the getter path) of an evaluated mesh."""
    if hasattr(me, "calc_loop_triangles"):
        me.calc_loop_triangles()
    nt, nl, nv = len(me.loop_triangles), len(me.loops), len(me.vertices)
    tris = np.empty(nt * 3, np.int32)
    me.loop_triangles.foreach_get("vertices", tris)
    loops = np.empty(nt * 3, np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    mat = np.empty(nt, np.int32)
    me.loop_triangles.foreach_get("material_index", mat)
    co = np.empty(nv * 3, np.float32)
    me.vertices.foreach_get("co", co)
    uv = np.empty(nl * 2, np.float32)
    me.uv_layers[0].data.foreach_get("uv", uv)
    return {"triangles": tris.reshape(nt, 3), "loops": loops, "materials": mat, "verts": co.reshape(nv, 3),
            "uv": uv.reshape(nl, 2)[loops].reshape(nt, 3, 2)}


def _object(sc, name, slots, ngon=True, location=(0.0, 0.0, 0.0)):
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=7, y_segments=5, size=1.0)
    if ngon:
        bmesh.ops.create_circle(bm, cap_ends=True, segments=9, radius=0.4,
                                matrix=__import__("mathutils").Matrix.Translation((0, 0, 0.5)))
    for i, f in enumerate(bm.faces):
        f.material_index = (i * 7) % slots if slots > 1 else 0
        f.smooth = i % 3 != 0
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    me.uv_layers.new(name="UVMap")
    ob = bpy.data.objects.new(name, me)
    ob.location = location
    sc.collection.objects.link(ob)
    for k in range(slots):
        ob.data.materials.append(bpy.data.materials.new("%s_m%d" % (name, k)))
    ob.modifiers.new("wave", "WAVE")  # an evaluated mesh of its own, as the deforming parade meshes
    return ob


def test_mesh_arrays_equal_blenders_per_item_reads():
    from stbvh_render.sync import mesh as mesh_sync
    sc = lib.fresh_scene()
    obs = [_object(sc, "Multi", 3), _object(sc, "Single", 1, ngon=False, location=(3, 0, 0))]
    sc.frame_set(1)
    dg = bpy.context.evaluated_depsgraph_get()
    for ob in obs:
        ev = ob.evaluated_get(dg)
        arrays = mesh_sync.mesh_arrays(ev, dg)
        me = ev.to_mesh()
        try:
            ref = _reference(me)
        finally:
            ev.to_mesh_clear()
        assert arrays.triangles.dtype == np.int32 and np.array_equal(arrays.triangles, ref["triangles"])
        assert arrays.material_index.dtype == np.int32 and np.array_equal(arrays.material_index, ref["materials"])
        assert arrays.verts.tobytes() == ref["verts"].tobytes()
        assert arrays.corner_uvs["UVMap"].tobytes() == ref["uv"].tobytes()
        if ob.name == "Multi":
            assert set(np.unique(arrays.material_index)) == {0, 1, 2}
            assert len(arrays.triangles) > 2 * 7 * 5  # the n-gon is triangulated too
        else:
            assert not arrays.material_index.any()
        verts, normals = mesh_sync.mesh_step(ev, dg, normals=True)
        assert verts.tobytes() == arrays.verts.tobytes()
        assert normals.tobytes() == arrays.corner_normals.tobytes()


def test_index_array_reads_unsigned_indices_as_int32():
    from stbvh_render.sync import mesh as mesh_sync
    sc = lib.fresh_scene()
    ob = _object(sc, "Idx", 2)
    me = ob.data
    if hasattr(me, "calc_loop_triangles"):
        me.calc_loop_triangles()
    n = len(me.loops)
    fast = mesh_sync.index_array(me.loops, "vertex_index", n)
    slow = np.empty(n, np.int32)
    me.loops.foreach_get("vertex_index", slow)
    assert fast.dtype == np.int32 and np.array_equal(fast, slow) and fast.max() == len(me.vertices) - 1
