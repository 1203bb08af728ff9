"""A skinned hard-surface test model: several box meshes on ONE posed armature, each with custom split normals.

    blender -b --factory-startup --python blend_scenes/skinned_hard_surface.py -- out.blend [--meshes N
        --roundtrip 1]

The property of issue 22's character (59 meshes skinned to one armature of 18 bones, custom split normals on
every mesh, as THREE.GLTFExporter writes them): ``build`` makes ``meshes`` (>= 3) boxes, each weighted to one or two
bones of one armature (Armature modifier, vertex groups, parented to the armature), every face smooth and every
corner given a custom normal tilted ~40 degrees off its flat face (so it differs strongly from the face normal
that the auto-smooth angle, or a flat face, gives, and from the averaged smooth normal). The bones are posed, so
normals read before the armature would be turned the wrong way; they swing linearly through that pose (reached at
POSE_FRAME), so that deformation blur has steps. ``roundtrip`` exports the model to glTF and
imports it back with Blender's own importer, to get exactly what the importer makes of such a file.

Works in Blender 3.4 (custom normals need auto smooth there) and 4.1+ (they need nothing).
"""
import math
import os
import sys

import bmesh
import bpy
import numpy as np
from mathutils import Matrix, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scene_lib  # noqa: E402

TILT = math.radians(40.0)
POSE_FRAME = 11  # the bones swing linearly through their pose, reached at this frame


def _auto_smooth(me):
    """Blender < 4.1 applies custom normals only with auto smooth on; 4.1+ has no such switch."""
    if hasattr(me, "use_auto_smooth"):
        me.use_auto_smooth = True


def tilted_normals(me):
    """Per corner: the face normal tilted by TILT toward the face's own in-plane direction of mesh +X
    (+Y on faces facing X), float32 [loops, 3]."""
    out = np.zeros((len(me.loops), 3), np.float32)
    for p in me.polygons:
        n = Vector(p.normal)
        axis = Vector((1, 0, 0)) if abs(n.x) < 0.9 else Vector((0, 1, 0))
        t = (axis - n * n.dot(axis)).normalized()
        c = (n * math.cos(TILT) + t * math.sin(TILT)).normalized()
        for li in p.loop_indices:
            out[li] = c
    return out


def _box(name, size, centre):
    me = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=1.0)
    for v in bm.verts:
        v.co = Vector((v.co.x * size[0], v.co.y * size[1], v.co.z * size[2])) + Vector(centre)
    bm.to_mesh(me)
    bm.free()
    me.polygons.foreach_set("use_smooth", np.ones(len(me.polygons), dtype=bool))
    _auto_smooth(me)
    me.normals_split_custom_set([tuple(n) for n in tilted_normals(me)])
    me.update()
    return me


def build(scene, meshes=4, bones=3):
    """Add the rig and ``meshes`` skinned boxes to ``scene``; returns (armature object, [mesh objects]).

    The armature stands along +Z at the origin (bones of 0.8 each), rotated and posed so that every box is
    turned by its bone; the boxes lie beside the bones, about 0.5 across, and are seen from -Y."""
    if meshes < 3:
        raise ValueError("the model needs at least 3 meshes on its armature, not %d" % meshes)
    arm = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", arm)
    scene.collection.objects.link(rig)
    prev_view = bpy.context.view_layer.objects.active
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    names, parent = [], None
    for i in range(bones):
        b = arm.edit_bones.new("Bone%d" % i)
        b.head, b.tail = (0, 0, 0.8 * i), (0, 0, 0.8 * (i + 1))
        b.parent, b.use_connect = parent, parent is not None
        parent = b
        names.append(b.name)
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.context.view_layer.objects.active = prev_view
    rig.rotation_euler = (0.0, 0.0, math.radians(15))
    for i, name in enumerate(names):
        pb = rig.pose.bones[name]
        pb.rotation_mode = "XYZ"
        pose = Vector((math.radians(12 * (i + 1)), math.radians(-8 * i), math.radians(20 - 10 * i)))
        for frame, f in ((POSE_FRAME - 10, 0.5), (POSE_FRAME + 10, 1.5)):  # the pose itself at POSE_FRAME
            pb.rotation_euler = pose * f
            pb.keyframe_insert("rotation_euler", frame=frame)
        for fc in scene_lib.action_fcurves(rig):
            for k in fc.keyframe_points:
                k.interpolation = "LINEAR"
    scene.frame_set(POSE_FRAME)
    obs = []
    for m in range(meshes):
        bone = m % bones
        x = -0.45 if m % 2 == 0 else 0.45
        z = 0.8 * bone + 0.2 + 0.35 * (m // bones)
        me = _box("Part%d" % m, (0.22 + 0.04 * m, 0.2, 0.14), (x, 0.0, z))
        ob = bpy.data.objects.new("Part%d" % m, me)
        scene.collection.objects.link(ob)
        ob.parent = rig
        main = ob.vertex_groups.new(name=names[bone])
        main.add(list(range(len(me.vertices))), 1.0, "REPLACE")
        if m == meshes - 1 and bones > 1:  # one mesh blended over two bones: a real deformation
            other = ob.vertex_groups.new(name=names[(bone + 1) % bones])
            top = [v.index for v in me.vertices if v.co.z > z]
            other.add(top, 0.5, "REPLACE")
            main.add(top, 0.5, "REPLACE")
        mod = ob.modifiers.new("Armature", "ARMATURE")
        mod.object = rig
        obs.append(ob)
    bpy.context.view_layer.update()
    return rig, obs


def _numpy_aliases():
    """Blender 3.4's glTF add-on on Debian's numpy 1.24 (which removed the aliases it uses)."""
    for alias, typ in (("bool", bool), ("int", int), ("float", float), ("object", object)):
        if alias not in np.__dict__:
            setattr(np, alias, typ)


def roundtrip(scene, path):
    """Export the scene's rig and meshes to glTF (skins, custom normals) and replace them by what Blender's
    importer makes of the file; returns the imported mesh objects."""
    _numpy_aliases()
    assert bpy.ops.export_scene.gltf(filepath=path, export_format="GLB", export_skins=True,
                                     export_normals=True, export_animations=False) == {"FINISHED"}
    for ob in [o for o in scene.objects if o.type in ("MESH", "ARMATURE")]:
        bpy.data.objects.remove(ob, do_unlink=True)
    assert bpy.ops.import_scene.gltf(filepath=path) == {"FINISHED"}
    for ob in [o for o in scene.objects if o.type == "MESH" and not any(m.type == "ARMATURE" for m in o.modifiers)]:
        bpy.data.objects.remove(ob, do_unlink=True)  # helpers, e.g. 4.x's bone-shape Icosphere: not the model
    bpy.context.view_layer.update()
    return [o for o in scene.objects if o.type == "MESH"]


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    out, opts = scene_lib.parse_args({"meshes": 4, "roundtrip": 0})
    scene_lib.register_addon()
    sc = scene_lib.empty_scene("SkinnedHardSurface")
    build(sc, int(opts["meshes"]))
    if int(opts["roundtrip"]):
        roundtrip(sc, os.path.splitext(out)[0] + ".glb")
    scene_lib.save(out)
