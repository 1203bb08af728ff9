"""What a Rendered-viewport edit costs on the main and render threads, against a full sync: the 138k-triangle
scene of viewport_edit_tour.py (12 distinct copies of CesiumMan, CesiumMilkTruck, RobotExpressive), exported
as the viewport does (every mesh an instance), then per repetition: the export, the full build, one object
moved (viewport_edits.replace_transforms) and the top-level build on the kept prototypes, a material update.

    PYTHONPATH=build/python nice -n 10 blender -b --factory-startup -noaudio --python tests/blender/bench_viewport_edits.py
"""
import os
import sys
import time

import bpy
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "addon"))
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
for n in ("bool", "int", "float", "object"):
    if not hasattr(np, n): setattr(np, n, {"bool": bool, "int": int, "float": float, "object": object}[n])
import shared_scenes, stbvh_render
stbvh_render.register()
sc = bpy.context.scene
for ob in list(bpy.data.objects):
    if ob.type != "CAMERA": bpy.data.objects.remove(ob)
sources = []
for model in ("CesiumMan.glb", "CesiumMilkTruck.glb", "RobotExpressive.glb"):
    before = set(bpy.data.objects); bpy.ops.import_scene.gltf(filepath=shared_scenes.model_path(model))
    new = [o for o in bpy.data.objects if o not in before]
    for o in new:
        o.animation_data_clear()
        for m in [m for m in getattr(o, "modifiers", []) if m.type == "ARMATURE"]: o.modifiers.remove(m)
    meshes = [o for o in new if o.type == "MESH"]
    for o in meshes:
        mw = o.matrix_world.copy(); o.parent = None; o.matrix_world = mw
    for o in new:
        if o.type != "MESH": bpy.data.objects.remove(o)
    sources.append(meshes)
k = 0
for copy in range(12):
    for meshes in sources:
        x, y = (k % 6) * 3.0 - 7.5, (k // 6) * 3.0; k += 1
        for o in meshes:
            c = o.copy(); c.data = o.data.copy(); c.data.transform(__import__("mathutils").Matrix.Scale(1.0 + 1e-4 * (copy + 1), 4)); c.location = (c.location[0] + x, c.location[1] + y, c.location[2]); sc.collection.objects.link(c)
for meshes in sources:
    for o in meshes: bpy.data.objects.remove(o)
bpy.context.view_layer.update()
from stbvh_render import native, viewport_cache, viewport_edits
from stbvh_render.sync import scene as scene_sync
stbvh = native.import_stbvh()
dg = bpy.context.evaluated_depsgraph_get()
T = {"export": [], "full_build": [], "replace": [], "top_build": [], "material": [], "add_export": [],
     "add_build": []}
kept = viewport_cache.KeptMeshes()


def invalidate(scene, depsgraph):
    kept.invalidate(depsgraph)


bpy.app.handlers.depsgraph_update_post.append(invalidate)
for rep in range(3):
    t0 = time.perf_counter(); ex = scene_sync.export_frame(dg, lambda f, s=0.0: None, motion_blur=False, instance_all=True); T["export"].append(time.perf_counter() - t0)
    protos = [None] * len(ex.prototypes)
    t0 = time.perf_counter(); native.build_accel(stbvh, ex, prototype_accels=protos); T["full_build"].append(time.perf_counter() - t0)
    ob = [o for o in sc.objects if o.type == "MESH"][rep]; ob.location.x += 1.0; bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    t0 = time.perf_counter(); moved = viewport_edits.replace_transforms(ex, dg); T["replace"].append(time.perf_counter() - t0)
    t0 = time.perf_counter(); native.build_accel(stbvh, ex, prototype_accels=protos); T["top_build"].append(time.perf_counter() - t0)
    m = ex.material_table; mat = next(iter(bpy.data.materials))
    t0 = time.perf_counter(); m.update(mat); T["material"].append(time.perf_counter() - t0)
    ex.cleanup()
    ex = scene_sync.export_frame(dg, lambda f, s=0.0: None, motion_blur=False, instance_all=True, kept=kept)
    protos = [None] * len(ex.prototypes)
    native.build_accel(stbvh, ex, prototype_accels=protos)
    bpy.ops.mesh.primitive_monkey_add(location=(0.0, -3.0, 1.0)); bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    t0 = time.perf_counter(); added = scene_sync.export_frame(dg, lambda f, s=0.0: None, motion_blur=False, instance_all=True, kept=kept); T["add_export"].append(time.perf_counter() - t0)
    t0 = time.perf_counter(); reused = viewport_cache.reused_prototypes(ex.prototype_keys, protos, added.prototype_keys); native.build_accel(stbvh, added, prototype_accels=reused); T["add_build"].append(time.perf_counter() - t0)
    print("BENCH add: %d of %d prototypes reused, %d meshes kept" % (sum(a is not None for a in reused) - 1, len(reused), kept.hits))
    ex.cleanup(); added.cleanup()
tris = sum(len(p["triangles"]) for p in ex.prototypes)
print("BENCH %d prototypes, %d instances, %d triangles, moved %s" % (len(ex.prototypes), len(ex.geometries), tris, moved))
for k, v in T.items(): print("BENCH %-10s min %.3f s  all %s" % (k, min(v), ["%.3f" % x for x in v]))
print("BENCH load", os.getloadavg())
