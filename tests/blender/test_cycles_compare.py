"""STBVH against Cycles 3.4 on tiny scenes (runs inside Blender through tests/blender/run.py).

Each scene is built twice from the same numbers: once in bpy and rendered by Cycles with the
conventions note's test recipe (Diffuse BSDF, roughness 0; denoising and adaptive sampling off;
both clamps 0; Standard view; 32-bit EXR; lights' visible_camera set explicitly), once as arrays for
stbvh.render (camera and light matrices read from the bpy objects). The Cycles EXR goes to a temp
dir and is read back with bpy.data.images.load. Asserted: the mean of each channel within
MEAN_TOL (relative), and the per-pixel RMSE (all channels) relative to the mean within a per-scene
tolerance (rmse_tol).
The RMSE includes the noise of both renders.

Set STBVH_CYCLES_REPORT=path.json to keep the measured figures.
"""

import json
import math
import os

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import blender_versions as bv
import stbvh

RES = (64, 48)
SAMPLES = 1024          # both renderers
MEAN_TOL = 0.01         # relative, per channel (measured: 1e-5 .. 3e-3)
# per-pixel RMSE / mean: a tolerance per scene, about 1.5-2x the measured value (mostly the noise of
# both renders; measured at 1024 spp, see each test)
MAX_BOUNCES = 4         # Cycles: max_bounces 12, diffuse_bounces 4 -> 4 diffuse bounces


def _quad_box(center, size):
    cx, cy, cz = center
    sx, sy, sz = (s / 2 for s in size)
    v = [(cx + x * sx, cy + y * sy, cz + z * sz) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    # vertex index = 4*(x>0) + 2*(y>0) + (z>0); faces wound outward
    f = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return v, f


def scene_meshes(emitter=False):
    """(name, vertices, quads, colour, emission colour x strength) of the test geometry, world space."""
    ground = ([(-6, -6, 0), (6, -6, 0), (6, 6, 0), (-6, 6, 0)], [(0, 1, 2, 3)])
    box1 = _quad_box((0.3, 0.2, 0.6), (1.2, 1.2, 1.2))
    box2 = _quad_box((-1.5, 1.0, 0.8), (0.8, 0.8, 1.6))
    out = [("Ground", *ground, (0.8, 0.8, 0.8), None), ("Box", *box1, (0.8, 0.25, 0.1), None),
           ("Tower", *box2, (0.2, 0.5, 0.8), None)]
    if emitter:  # a tilted emissive panel (Emission shader, colour (1, .6, .3) x strength 4)
        panel = ([(1.2, 1.2, 0.3), (2.2, 1.6, 0.3), (2.2, 1.6, 1.3), (1.2, 1.2, 1.3)], [(0, 1, 2, 3)])
        out.append(("Panel", *panel, (0.0, 0.0, 0.0), (4.0, 2.4, 1.2)))
    return out


def build_blender_scene(lights, world_color, world_strength, emitter=False, camera=None):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for name, verts, faces, color, emission in scene_meshes(emitter):
        me = bpy.data.meshes.new(name)
        me.from_pydata(verts, [], faces)
        me.update()
        mat = bpy.data.materials.new(name)
        mat.use_nodes = True
        nt = mat.node_tree
        nt.nodes.clear()
        out = nt.nodes.new("ShaderNodeOutputMaterial")
        if emission is None:
            bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
            bsdf.inputs["Color"].default_value = (*color, 1.0)
            bsdf.inputs["Roughness"].default_value = 0.0
            nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
        else:
            em = nt.nodes.new("ShaderNodeEmission")
            strength = max(emission)
            em.inputs["Color"].default_value = (*(e / strength for e in emission), 1.0)
            em.inputs["Strength"].default_value = strength
            nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
        me.materials.append(mat)
        ob = bpy.data.objects.new(name, me)
        scene.collection.objects.link(ob)
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*world_color, 1.0)
    bg.inputs["Strength"].default_value = world_strength
    scene.world = world
    for spec in lights:
        data = bpy.data.lights.new(spec["name"], spec["kind"])
        for k, v in spec.get("props", {}).items():
            setattr(data, k, v)
        ob = bpy.data.objects.new(spec["name"], data)
        ob.location = spec["location"]
        ob.rotation_euler = [math.radians(a) for a in spec.get("rotation_deg", (0, 0, 0))]
        ob.scale = spec.get("scale", (1.0, 1.0, 1.0))
        ob.visible_camera = spec.get("visible_camera", False)
        scene.collection.objects.link(ob)
    from mathutils import Vector
    cam = bpy.data.cameras.new("Camera")
    cam.lens = 35.0
    cam.sensor_width = 36.0
    cam.clip_start = 0.1
    cam.clip_end = 100.0
    for k, v in (camera or {}).items():
        if k.startswith("dof."):
            setattr(cam.dof, k[4:], v)
        else:
            setattr(cam, k, v)
    cob = bpy.data.objects.new("Camera", cam)
    cob.location = (5.5, -6.0, 4.5)
    cob.rotation_euler = (Vector((0.0, 0.0, 0.6)) - cob.location).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(cob)
    scene.camera = cob
    scene.render.resolution_x, scene.render.resolution_y = RES
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    scene.render.use_motion_blur = False
    scene.render.film_transparent = False
    bpy.context.view_layer.update()
    return scene


def render_cycles(scene, path):
    c = lib.cycles_recipe(scene, SAMPLES)
    c.max_bounces = 12
    c.diffuse_bounces = MAX_BOUNCES
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    s = scene.render.image_settings
    s.file_format = "OPEN_EXR"
    s.color_depth = "32"
    s.color_mode = "RGBA"
    scene.render.filepath = path
    assert bpy.ops.render.render(write_still=True) == {"FINISHED"}
    assert os.path.exists(path), "Cycles wrote no EXR"
    img = bpy.data.images.load(path)
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[::-1]  # Blender rows are bottom-up; stbvh's top-down


def add_smooth_sphere(scene, center=(1.6, -1.2, 0.7), radius=0.7, color=(0.9, 0.9, 0.9)):
    """A shade-smooth UV sphere (Diffuse BSDF) in bpy; returns (vertices [V, 3], triangles [P, 3],
    corner normals [P, 3, 3], colour) for stbvh, read from the mesh's loop triangles."""
    import bmesh
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=16, v_segments=8, radius=radius)
    for f in bm.faces:
        f.smooth = True
    me = bpy.data.meshes.new("Sphere")
    bm.to_mesh(me)
    bm.free()
    mat = bpy.data.materials.new("Sphere")
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    me.materials.append(mat)
    ob = bpy.data.objects.new("Sphere", me)
    ob.location = center
    scene.collection.objects.link(ob)
    bpy.context.view_layer.update()
    normals = bv.loop_triangle_normals(me)
    verts = np.array([v.co for v in me.vertices], np.float32) + np.array(center, np.float32)
    tris = np.array([t.vertices[:] for t in me.loop_triangles])
    return verts, tris, normals, color


def stbvh_inputs(scene, emitter=False, extra=()):
    """Arrays for stbvh.render from the same scene (meshes from scene_meshes, matrices from bpy).
    `extra`: (vertices, triangles, corner normals, colour) meshes; returns the normals dict too."""
    s = stbvh.Scene()
    base, emit = [], []
    for mid, (name, verts, faces, color, emission) in enumerate(scene_meshes(emitter)):
        tris = [t for f in faces for t in ((f[0], f[1], f[2]), (f[0], f[2], f[3]))]
        s.add_triangles(np.array(verts, np.float32)[None], np.array(tris), materials=np.full(len(tris), mid))
        base.append(color)
        emit.append(emission or (0.0, 0.0, 0.0))
    normals = {}
    for verts, tris, corner_normals, color in extra:
        gid = s.add_triangles(verts[None], tris, materials=np.full(len(tris), len(base)))
        normals[gid] = corner_normals
        base.append(color)
        emit.append((0.0, 0.0, 0.0))
    cam_ob = scene.camera
    r = scene.render
    camera = {"type": cam_ob.data.type.lower().replace("ortho", "orthographic").replace("persp", "perspective"),
              "ortho_scale": cam_ob.data.ortho_scale,
              "transforms": np.array(cam_ob.matrix_world, np.float32),
              "lens_mm": cam_ob.data.lens, "sensor_width": cam_ob.data.sensor_width,
              "sensor_height": cam_ob.data.sensor_height, "sensor_fit": cam_ob.data.sensor_fit,
              "shift_x": cam_ob.data.shift_x, "shift_y": cam_ob.data.shift_y,
              "clip_start": cam_ob.data.clip_start, "clip_end": cam_ob.data.clip_end,
              "width": r.resolution_x, "height": r.resolution_y,
              "use_dof": cam_ob.data.dof.use_dof, "focus_distance": cam_ob.data.dof.focus_distance,
              "aperture_fstop": cam_ob.data.dof.aperture_fstop, "aperture_blades": cam_ob.data.dof.aperture_blades,
              "aperture_rotation": cam_ob.data.dof.aperture_rotation, "aperture_ratio": cam_ob.data.dof.aperture_ratio}
    bg = scene.world.node_tree.nodes["Background"]
    lights = [{"type": "world", "color": list(bg.inputs["Color"].default_value)[:3],
               "strength": bg.inputs["Strength"].default_value}]
    for ob in scene.objects:
        if ob.type != "LIGHT":
            continue
        l = ob.data
        d = {"color": list(l.color), "energy": l.energy, "matrix": np.array(ob.matrix_world),
             "visible_camera": ob.visible_camera}
        if l.type == "SUN":
            d.update(type="sun", angle=l.angle)
        elif l.type == "POINT":
            d.update(type="point", radius=l.shadow_soft_size)
        elif l.type == "SPOT":
            d.update(type="spot", radius=l.shadow_soft_size, spot_size=l.spot_size, spot_blend=l.spot_blend)
        elif l.type == "AREA":
            d.update(type="area", shape=l.shape, size=l.size, size_y=l.size_y, spread=l.spread)
        d.update(bv.light_model(l))  # Cycles 3.4's light model in 3.x, 4.x's in 4.0+
        lights.append(d)
    materials = {"base_color": np.array(base, np.float32), "emission": np.array(emit, np.float32)}
    settings = {"samples": SAMPLES, "max_bounces": MAX_BOUNCES, "seed": 1, "filter": "blackman_harris",
                "filter_width": 1.5}
    return s.build(), camera, materials, lights, settings, normals or None


def compare(name, scene, tmp_path, rmse_tol, emitter=False, extra=()):
    ref = render_cycles(scene, str(tmp_path / f"{name}_cycles.exr"))
    accel, camera, materials, lights, settings, normals = stbvh_inputs(scene, emitter, extra)
    out = stbvh.rendering.render_full(accel, camera, materials, lights, settings, normals=normals)
    ours = out["combined"]
    stbvh.write_image(tmp_path / f"{name}_stbvh.exr", ours)
    assert ours.shape == ref.shape, (ours.shape, ref.shape)
    rgb_ref, rgb = ref[..., :3].astype(np.float64), ours[..., :3].astype(np.float64)
    mean_ref, mean = rgb_ref.reshape(-1, 3).mean(0), rgb.reshape(-1, 3).mean(0)
    rel_mean = np.abs(mean / mean_ref - 1)
    rmse = float(np.sqrt(((rgb - rgb_ref) ** 2).mean()))
    rel_rmse = rmse / float(rgb_ref.mean())
    figures = {"scene": name, "samples": SAMPLES, "cycles_mean": mean_ref.tolist(), "stbvh_mean": mean.tolist(),
               "rel_mean_diff": rel_mean.tolist(), "rmse": rmse, "rel_rmse": rel_rmse,
               "stbvh_seconds": out["stats"]["seconds"], "dir": str(tmp_path)}
    print(json.dumps(figures))
    report = os.environ.get("STBVH_CYCLES_REPORT")
    if report:
        old = json.load(open(report)) if os.path.exists(report) else []
        json.dump([f for f in old if f["scene"] != name] + [figures], open(report, "w"), indent=1)
    assert np.all(ref[..., 3] > 0.999) and np.all(ours[..., 3] == 1.0)
    assert np.all(rel_mean < MEAN_TOL), figures
    assert rel_rmse < rmse_tol, figures
    return figures


def test_world_and_sun_match_cycles(tmp_path):
    scene = build_blender_scene(
        [{"name": "Sun", "kind": "SUN", "location": (0, 0, 5), "rotation_deg": (40, 10, 30),
          "props": {"energy": 3.0, "angle": math.radians(2.0)}}],
        world_color=(0.35, 0.45, 0.6), world_strength=1.0)
    compare("world_sun", scene, tmp_path, rmse_tol=0.015)  # measured 0.0035


def test_point_and_area_lights_match_cycles(tmp_path):
    scene = build_blender_scene(
        [{"name": "Point", "kind": "POINT", "location": (2.0, -1.5, 2.5),
          "props": {"energy": 300.0, "shadow_soft_size": 0.25, "color": (1.0, 0.9, 0.8)}},
         {"name": "Area", "kind": "AREA", "location": (-1.0, 1.5, 3.0), "rotation_deg": (20, 0, 0),
          "props": {"energy": 200.0, "shape": "SQUARE", "size": 1.5}}],
        world_color=(0.0, 0.0, 0.0), world_strength=0.0)
    compare("point_area", scene, tmp_path, rmse_tol=0.04)  # measured 0.021


def test_spot_emissive_mesh_visible_disk_and_shifted_camera_match_cycles(tmp_path):
    # Spot (3.4's cos x smoothstep), an emissive panel (NEE on emissive triangles), a disk area
    # light seen by the camera, a dim world; camera with VERTICAL fit, lens shift.
    scene = build_blender_scene(
        [{"name": "Spot", "kind": "SPOT", "location": (-2.0, -2.0, 3.5), "rotation_deg": (35, 0, -45),
          "props": {"energy": 600.0, "shadow_soft_size": 0.1, "spot_size": math.radians(50), "spot_blend": 0.3}},
         {"name": "Disk", "kind": "AREA", "location": (2.5, 2.5, 2.2), "rotation_deg": (-60, 0, 30),
          "visible_camera": True, "props": {"energy": 80.0, "shape": "DISK", "size": 0.8}}],
        world_color=(0.05, 0.05, 0.05), world_strength=1.0, emitter=True,
        camera={"sensor_fit": "VERTICAL", "sensor_height": 24.0, "lens": 30.0, "shift_x": 0.08, "shift_y": -0.05})
    compare("spot_emitter", scene, tmp_path, rmse_tol=0.05, emitter=True)  # measured 0.031


def test_rectangle_ellipse_spread_and_scaled_area_lights_match_cycles(tmp_path):
    # RECTANGLE with spread 60 degrees, an ELLIPSE on an object scaled (1.5, 0.8, 1) (object scale
    # enlarges area lights in Cycles), a little world light.
    scene = build_blender_scene(
        [{"name": "Rect", "kind": "AREA", "location": (-0.5, -1.5, 2.8), "rotation_deg": (25, 0, 10),
          "props": {"energy": 250.0, "shape": "RECTANGLE", "size": 2.0, "size_y": 0.5, "spread": math.radians(60)}},
         {"name": "Ellipse", "kind": "AREA", "location": (1.5, 1.5, 2.0), "rotation_deg": (-30, 20, 0),
          "scale": (1.5, 0.8, 1.0), "props": {"energy": 120.0, "shape": "ELLIPSE", "size": 1.0, "size_y": 0.6,
                                              "color": (0.6, 0.8, 1.0)}}],
        world_color=(0.02, 0.02, 0.02), world_strength=1.0)
    # Noisy scene (small spread, indirect light): Cycles' own image has ~4.6% RMSE against a 8192 spp
    # render; measured 0.069 between the two 1024 spp images.
    compare("rect_ellipse_spread", scene, tmp_path, rmse_tol=0.10)


def test_depth_of_field_matches_cycles(tmp_path):
    # Strong defocus (f/0.1: aperture radius 0.175 m; focus 3 m, the box is ~9 m away: blur ~2-4 px),
    # hexagonal aperture, world + sun.
    scene = build_blender_scene(
        [{"name": "Sun", "kind": "SUN", "location": (0, 0, 5), "rotation_deg": (40, 10, 30),
          "props": {"energy": 3.0, "angle": math.radians(2.0)}}],
        world_color=(0.35, 0.45, 0.6), world_strength=1.0,
        camera={"dof.use_dof": True, "dof.focus_distance": 3.0, "dof.aperture_fstop": 0.1,
                "dof.aperture_blades": 6, "dof.aperture_rotation": 0.3})
    figures = compare("dof", scene, tmp_path, rmse_tol=0.015)  # measured 0.0058
    # Without depth of field the image would be off by ~4% RMSE: the test can tell.
    accel, camera, materials, lights, settings, _ = stbvh_inputs(scene)
    sharp = stbvh.render(accel, dict(camera, use_dof=False), materials, lights, dict(settings, samples=256))
    ref = stbvh.rendering.read_image(tmp_path / "dof_cycles.exr")
    sharp_rmse = float(np.sqrt(((sharp[..., :3] - ref[..., :3]) ** 2).mean())) / float(ref[..., :3].mean())
    print(json.dumps({"scene": "dof_rendered_without_dof", "rel_rmse": sharp_rmse}))
    assert sharp_rmse > 3 * figures["rel_rmse"], (sharp_rmse, figures["rel_rmse"])


def test_orthographic_camera_matches_cycles(tmp_path):
    scene = build_blender_scene(
        [{"name": "Sun", "kind": "SUN", "location": (0, 0, 5), "rotation_deg": (30, -20, 0),
          "props": {"energy": 2.0, "angle": math.radians(5.0)}}],
        world_color=(0.3, 0.3, 0.35), world_strength=1.0,
        camera={"type": "ORTHO", "ortho_scale": 7.0, "shift_y": 0.05})
    compare("ortho_sun", scene, tmp_path, rmse_tol=0.015)  # measured 0.0042


def test_smooth_shaded_sphere_matches_cycles(tmp_path):
    # Shade-smooth UV sphere: Cycles interpolates the split normals; stbvh gets them as corner normals.
    scene = build_blender_scene(
        [{"name": "Sun", "kind": "SUN", "location": (0, 0, 5), "rotation_deg": (50, 0, 60),
          "props": {"energy": 3.0, "angle": math.radians(1.0)}}],
        world_color=(0.2, 0.25, 0.3), world_strength=1.0)
    sphere = add_smooth_sphere(scene)
    figures = compare("smooth_sphere", scene, tmp_path, rmse_tol=0.015, extra=[sphere])  # measured 0.0069
    # Flat shading would not match: facets show under the sun.
    accel, camera, materials, lights, settings, _ = stbvh_inputs(scene, extra=[sphere])
    flat = stbvh.render(accel, camera, materials, lights, dict(settings, samples=256))
    ref = stbvh.rendering.read_image(tmp_path / "smooth_sphere_cycles.exr")
    flat_rmse = float(np.sqrt(((flat[..., :3] - ref[..., :3]) ** 2).mean())) / float(ref[..., :3].mean())
    print(json.dumps({"scene": "smooth_sphere_rendered_flat", "rel_rmse": flat_rmse}))
    assert flat_rmse > 1.5 * figures["rel_rmse"], (flat_rmse, figures["rel_rmse"])
