"""What Cycles does in the robustness cases of tests/blender/test_robust_blender.py (issue 10), for the table in
docs/robustness.md. Not a test (Cycles is the reference, not the subject): run

    blender -b --factory-startup --python tests/blender/cycles_edge_cases.py -- OUT_DIR

Each case builds a small scene (a floor, an emissive block, a sun, a camera), breaks it one way, renders it with
Cycles (32 x 24, 4 samples) with write_still, and prints one line: the case, the operator's outcome, whether the
file was written, and the pixels' NaN count and mean."""

import math
import os
import sys
import time

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(HERE, "..", "..", "blend_scenes")]
import blender_versions as bv  # noqa: E402
import scene_lib  # noqa: E402


def fresh_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.engine = "CYCLES"
    sc.cycles.device = "CPU"
    sc.cycles.samples = 4
    sc.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 32, 24, 100
    sc.render.image_settings.file_format = "OPEN_EXR"
    world = bpy.data.worlds.new("World")
    sc.world = world
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.location = (0, -6, 0)
    cam.rotation_euler = (math.pi / 2, 0, 0)
    sc.collection.objects.link(cam)
    sc.camera = cam
    for name, loc, scale, emit in (("Floor", (0, 0, -1.2), (6, 6, 0.2), 0.0), ("Lamp", (0, 0, 1.2), (2, 0.2, 1), 5.0)):
        bpy.ops.mesh.primitive_cube_add(size=1.0, location=loc)
        ob = bpy.context.active_object
        ob.name = name
        ob.scale = scale
        mat = bpy.data.materials.new(name)
        mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        bv.set_principled(bsdf, "Emission", (1, 1, 1) if emit else (0, 0, 0))
        bsdf.inputs["Emission Strength"].default_value = emit
        ob.data.materials.append(mat)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 2.0
    sc.collection.objects.link(sun)
    sc.frame_set(1)
    return sc


def nan_camera_lens(sc):
    cam = sc.camera.data
    cam.keyframe_insert("lens", frame=1)
    scene_lib.action_fcurves(cam)[0].keyframe_points[0].co[1] = float("nan")
    sc.frame_set(1)


def nan_light_energy(sc):
    sun = bpy.data.objects["Sun"].data
    sun.keyframe_insert("energy", frame=1)
    scene_lib.action_fcurves(sun)[0].keyframe_points[0].co[1] = float("nan")
    sc.frame_set(1)


def nan_vertices(sc):
    bpy.data.objects["Lamp"].data.vertices[0].co = (float("nan"), 0.0, 0.0)


def loose_mesh(sc):
    me = bpy.data.meshes.new("Loose")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1), (1, 2)], [])
    sc.collection.objects.link(bpy.data.objects.new("Loose", me))


def empty_mesh(sc):
    sc.collection.objects.link(bpy.data.objects.new("Empty", bpy.data.meshes.new("Empty")))


def no_camera(sc):
    sc.camera = None
    bpy.data.objects.remove(bpy.data.objects["Camera"])


def ten_thousand_objects(sc):
    me = bpy.data.meshes.new("Tri")
    me.from_pydata([(0, 0, 0), (0.02, 0, 0), (0, 0, 0.02)], [], [(0, 1, 2)])
    coll = sc.collection
    for i in range(10000):
        ob = bpy.data.objects.new("Tri%05d" % i, me)
        ob.location = ((i % 100) * 0.04 - 2, 0, (i // 100) * 0.04 - 2)
        coll.objects.link(ob)


def nan_displace_strength(sc):
    lamp = bpy.data.objects["Lamp"]
    mod = lamp.modifiers.new("Displace", "DISPLACE")
    mod.strength = 1.0
    mod.keyframe_insert("strength", frame=1)
    scene_lib.action_fcurves(lamp)[0].keyframe_points[0].co[1] = float("nan")
    sc.frame_set(1)


CASES = [nan_camera_lens, nan_light_energy, nan_vertices, nan_displace_strength, loose_mesh, empty_mesh, no_camera,
         ten_thousand_objects]


def main(out_dir):
    import numpy as np
    os.makedirs(out_dir, exist_ok=True)
    for case in CASES:
        sc = fresh_scene()
        case(sc)
        path = os.path.join(out_dir, case.__name__ + ".exr")
        if os.path.exists(path):
            os.remove(path)
        sc.render.filepath = path
        t0 = time.perf_counter()
        try:
            bpy.ops.render.render(write_still=True)
            outcome = "rendered"
        except RuntimeError as e:
            outcome = "error: " + str(e).strip().replace("\n", " ")
        seconds = time.perf_counter() - t0
        pixels = ""
        if os.path.exists(path):
            img = bpy.data.images.load(path)
            px = np.array(img.pixels[:], np.float32).reshape(-1, 4)
            pixels = "NaN pixels %d of %d, mean RGB %.4f" % (int(np.isnan(px[:, :3]).any(1).sum()), len(px),
                                                            float(np.nanmean(px[:, :3])))
        print("CYCLES %-22s %s | written %s | %s | %.1f s" % (case.__name__, outcome, os.path.exists(path), pixels,
                                                              seconds), flush=True)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else "/tmp/cycles_edge_cases")
