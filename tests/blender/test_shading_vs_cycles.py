"""Smooth and flat shading of a real animated model, and depth of field, against Cycles through the add-on.

The bound is the engines' own seed-to-seed noise, measured in each test: with n_c the RMSE of 4x4-pixel
tile means between Cycles at seeds 0 and 1, and n_s the same for STBVH, the tile RMSE between STBVH and
Cycles (seed 0 each) is pure noise when it is sqrt((n_s^2 + n_c^2) / 2); it must stay within NOISE_FACTOR
times that (plus a small absolute floor). The two engines' noise is close at equal samples (n_s 0.9-1.2
n_c here, since a constant world is no longer sampled as a light; it was 3 n_c before), but both enter
the comparison. A faceted render of a smooth model, or a missing or misplaced focus blur, is many times
that noise. Figures are printed.

Cycles 3.4 shades a deforming smooth mesh differently as soon as deformation blur is on, even with a
shutter of 0.002 frames (tile RMSE 0.0054 against its own sharp render of CesiumMan, six times its
noise; it reads the motion steps' normals another way than the centre's). STBVH's blurred render with
that shutter equals its sharp one. So shading is compared with Cycles on a sharp frame of the animated
model, and motion-blurred smooth shading against STBVH's own sharp render.
"""

import math
import os

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import blender_versions as bv
from test_addon_engine import load_pixels, needs_renderer
from test_addon_gltf import import_gltf

RES = (96, 72)
SAMPLES = 64
NOISE_FACTOR = 1.5   # ours-vs-Cycles against Cycles-vs-Cycles, both with the noise of two renders
FLOOR = 0.0005       # absolute slack of the tile RMSE (float and filter differences on flat areas)


def _tile_means(img, k=4):
    h, w = (img.shape[0] // k) * k, (img.shape[1] // k) * k
    return img[:h, :w, :3].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


def tile_rmse(a, b):
    return float(np.sqrt(((_tile_means(a) - _tile_means(b)) ** 2).mean()))


def _render(scene, engine, path, seed=0):
    scene.render.engine = engine
    if engine == "CYCLES":
        c = lib.cycles_recipe(scene, SAMPLES, seed)
        c.max_bounces = c.diffuse_bounces = c.glossy_bounces = 1
    else:
        scene.stbvh.samples, scene.stbvh.seed, scene.stbvh.max_bounces = SAMPLES, seed, 1
    scene.render.filter_size = 1.5
    s = scene.render.image_settings
    s.file_format, s.color_depth, s.color_mode = "OPEN_EXR", "32", "RGBA"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    if engine == "STBVH":
        from stbvh_render import engine as eng
        assert eng.LAST["status"] == "finished", eng.LAST
    return load_pixels(path)


def compare_with_cycles(scene, tmp_path, name):
    """(tile RMSE STBVH vs Cycles, the noise-only value of it, STBVH image, Cycles image)."""
    ours = _render(scene, "STBVH", str(tmp_path / ("%s_stbvh0.exr" % name)), seed=0)
    ours1 = _render(scene, "STBVH", str(tmp_path / ("%s_stbvh1.exr" % name)), seed=1)
    ref = _render(scene, "CYCLES", str(tmp_path / ("%s_cycles0.exr" % name)), seed=0)
    ref1 = _render(scene, "CYCLES", str(tmp_path / ("%s_cycles1.exr" % name)), seed=1)
    n_c, n_s = tile_rmse(ref, ref1), tile_rmse(ours, ours1)
    noise = math.sqrt((n_s ** 2 + n_c ** 2) / 2)
    err = tile_rmse(ours, ref)
    worst = float(np.abs(_tile_means(ours) - _tile_means(ref)).max())
    print("%s at %d spp: tile RMSE vs Cycles %.5f; seed-to-seed Cycles %.5f, STBVH %.5f; bound %.5f; "
          "worst tile %.4f; mean %.4f vs %.4f" % (name, SAMPLES, err, n_c, n_s, bound(noise), worst,
                                                   ours[..., :3].mean(), ref[..., :3].mean()))
    scene.render.engine = "STBVH"
    scene.stbvh.use_denoising = False
    return err, noise, ours, ref


def bound(noise):
    return NOISE_FACTOR * noise + FLOOR


def grey_everything(scene):
    grey = bpy.data.materials.new("Grey")
    grey.use_nodes = True
    bsdf = grey.node_tree.nodes["Principled BSDF"]
    grey.node_tree.nodes.remove(bsdf)
    diffuse = grey.node_tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.7, 0.7, 0.7, 1.0)
    diffuse.inputs["Roughness"].default_value = 0.0
    grey.node_tree.links.new(diffuse.outputs[0], grey.node_tree.nodes["Material Output"].inputs["Surface"])
    for ob in scene.objects:
        if ob.type == "MESH":
            ob.data.materials.clear()
            ob.data.materials.append(grey)


def light_and_frame(scene, lens=50.0):
    """A sun, a grey world and a camera framing every mesh from the front (-Y), slightly above."""
    from mathutils import Vector
    corners = [ob.matrix_world @ Vector(c) for ob in scene.objects if ob.type == "MESH" for c in ob.bound_box]
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    centre, size = (lo + hi) / 2, max(hi - lo)
    for ob in [o for o in scene.objects if o.type == "CAMERA"]:
        bpy.data.objects.remove(ob, do_unlink=True)
    cam = lib.add_camera(scene, location=centre + Vector((0.3 * size, -1.6 * size, 0.3 * size)),
                         look_at=centre, lens=lens)
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy, sun.angle = 3.0, math.radians(5)
    sob = bpy.data.objects.new("Sun", sun)
    scene.collection.objects.link(sob)
    sob.rotation_euler = (math.radians(50), math.radians(10), math.radians(30))
    world = bpy.data.worlds.new("World")
    world.color = (0.15, 0.15, 0.15)
    world.use_nodes = False
    scene.world = world
    scene.view_settings.view_transform = "Standard"
    scene.render.resolution_x, scene.render.resolution_y = RES
    return cam


def cesium_man(custom_normals=False):
    """The skinned CesiumMan walking (frame 10), grey, smooth-shaded; its custom normals cleared unless asked."""
    sc = import_gltf("CesiumMan.glb")
    grey_everything(sc)
    light_and_frame(sc)
    if not custom_normals:
        for ob in sc.objects:
            if ob.type == "MESH" and ob.data.has_custom_normals:
                ob.data.normals_split_custom_set([(0.0, 0.0, 0.0)] * len(ob.data.loops))
                bv.turn_off_auto_smooth(ob.data)
    sc.frame_set(10)
    return sc


@needs_renderer
def test_smooth_model_matches_cycles(tmp_path):
    sc = cesium_man()
    body = [ob for ob in sc.objects if ob.type == "MESH"][0]
    assert any(p.use_smooth for p in body.data.polygons)  # the model is smooth-shaded
    sc.render.use_motion_blur = False
    err, noise, ours, _ = compare_with_cycles(sc, tmp_path, "cesium_man_smooth")
    assert err <= bound(noise), (err, noise)


@needs_renderer
def test_custom_normals_match_cycles(tmp_path):
    sc = cesium_man(custom_normals=True)
    assert any(ob.type == "MESH" and bv.custom_normals_in_use(ob.data)
               for ob in sc.objects)
    sc.render.use_motion_blur = False
    err, noise, _, _ = compare_with_cycles(sc, tmp_path, "cesium_man_custom_normals")
    assert err <= bound(noise), (err, noise)


@needs_renderer
def test_motion_blurred_smooth_shading_is_the_sharp_shading(tmp_path):
    """Deforming steps carry their own normals: a near-zero shutter gives the sharp image; the real
    shutter moves the walk by pixels (so the normals per step are in use)."""
    sc = cesium_man()
    sc.render.motion_blur_shutter = 0.002
    tiny = _render(sc, "STBVH", str(tmp_path / "tiny.exr"))
    from stbvh_render import engine
    assert engine.LAST["steps"]["Cesium_Man"] == 3, engine.LAST["steps"]
    sc.render.use_motion_blur = False
    sharp = _render(sc, "STBVH", str(tmp_path / "sharp.exr"))
    sc.render.use_motion_blur, sc.render.motion_blur_shutter = True, 0.5
    blurred = _render(sc, "STBVH", str(tmp_path / "blurred.exr"))
    print("smooth shading: tiny shutter vs sharp %.6f, 0.5-frame shutter vs sharp %.6f"
          % (tile_rmse(tiny, sharp), tile_rmse(blurred, sharp)))
    assert tile_rmse(tiny, sharp) < 2e-4
    assert tile_rmse(blurred, sharp) > 10 * tile_rmse(tiny, sharp)


@needs_renderer
def test_flat_shaded_model_matches_cycles(tmp_path):
    sc = cesium_man()
    body = [ob for ob in sc.objects if ob.type == "MESH"][0]
    me = body.data
    if me.has_custom_normals:
        me.normals_split_custom_set([(0.0, 0.0, 0.0)] * len(me.loops))
    bv.turn_off_auto_smooth(me)
    me.polygons.foreach_set("use_smooth", np.zeros(len(me.polygons), dtype=bool))
    me.update()
    err, noise, _, _ = compare_with_cycles(sc, tmp_path, "cesium_man_flat")
    assert err <= bound(noise), (err, noise)


def test_smooth_normals_are_exported_per_step():
    """The export gives corner normals for the smooth model at every deforming step, flat meshes none."""
    sc = cesium_man()
    from stbvh_render import engine
    from stbvh_render import dump as addon_dump
    ex = engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(sc))
    g = next(g for g in ex.geometries if g["normals"] is not None)
    n = g["normals"]
    assert n.shape == (g["steps"], len(g["triangles"]), 3, 3), n.shape
    assert g["steps"] > 1
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-3)
    assert np.abs(n[0] - n[-1]).max() > 1e-3       # the normals move with the walk
    # a smooth vertex has one normal on all its corners: fewer distinct normals than corners
    corners = n[0].reshape(-1, 3)
    assert len(np.unique(np.round(corners, 4), axis=0)) < 0.6 * len(corners)


def dof_scene():
    """Three boxes at 1.5, 4 and 9 m; the camera focused on the middle one at f/0.2 (blur of tens of pixels)."""
    sc = lib.fresh_scene(RES)
    for i, (x, y, size) in enumerate([(-0.5, -1.5, 0.5), (0.3, 1.0, 1.0), (1.8, 6.0, 1.6)]):
        box = lib.add_cube(sc, "Box%d" % i, size=size, location=(x, y, 0.0))
        box.rotation_euler = (0.3, 0.2, 0.5 * i)
    floor = lib.add_cube(sc, "Floor", size=1.0, location=(0, 5, -0.9))
    floor.scale = (10, 14, 0.1)
    grey_everything(sc)
    cam = light_and_frame(sc, lens=50.0)
    cam.location, cam.rotation_euler = (0.0, -3.0, 0.3), (math.radians(88), 0.0, 0.0)
    dof = cam.data.dof
    dof.use_dof = True
    dof.focus_object = bpy.data.objects["Box1"]
    dof.aperture_fstop = 0.2
    dof.aperture_blades = 6
    dof.aperture_rotation = 0.3
    sc.render.use_motion_blur = False
    sc.frame_set(1)
    return sc


@needs_renderer
def test_depth_of_field_matches_cycles(tmp_path):
    sc = dof_scene()
    err, noise, ours, ref = compare_with_cycles(sc, tmp_path, "dof_focus_object")
    assert err <= bound(noise), (err, noise)
    # the blur is really there: the sharp render differs from both by far more than the noise
    sc.camera.data.dof.use_dof = False
    sharp = _render(sc, "STBVH", str(tmp_path / "dof_off_stbvh.exr"))
    assert tile_rmse(sharp, ref) > 3 * bound(noise), (tile_rmse(sharp, ref), noise)


def test_focus_object_distance_along_the_view_axis():
    sc = dof_scene()
    from stbvh_render import engine
    from stbvh_render import dump as addon_dump
    ex = engine.export_frame(bpy.context.evaluated_depsgraph_get(), addon_dump.scene_frame_setter(sc))
    dof = ex.camera["dof"]
    cam = np.array(sc.camera.matrix_world)
    target = np.array(bpy.data.objects["Box1"].matrix_world)[:3, 3]
    view = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    assert dof["use_dof"] and dof["aperture_fstop"] == pytest.approx(0.2)
    assert dof["focus_distance"] == pytest.approx(float(np.dot(view, target - cam[:3, 3])), rel=1e-5)


def test_panoramic_camera_is_refused():
    sc = dof_scene()
    sc.camera.data.type = "PANO"
    from test_addon_engine import run_render
    err = run_render()
    assert err is not None and "panoramic" in err, err  # the ERROR report reaches the operator's caller
    from stbvh_render import engine
    assert engine.LAST["status"] == "error"
    assert "panoramic" in engine.LAST["error"], engine.LAST["error"]


def visibility_scene():
    """A floor under a sun; one box hidden from the camera (its shadow stays), one casting no shadow."""
    sc = lib.fresh_scene(RES)
    floor = lib.add_cube(sc, "Floor", size=1.0, location=(0, 0, -0.55))
    floor.scale = (8, 8, 0.1)
    ghost = lib.add_cube(sc, "Ghost", size=1.0, location=(-1.0, 0.0, 0.5))
    ghost.visible_camera = False
    unshadowed = lib.add_cube(sc, "NoShadow", size=1.0, location=(1.2, 0.3, 0.5))
    unshadowed.visible_shadow = False
    grey_everything(sc)
    light_and_frame(sc, lens=35.0)
    sc.render.use_motion_blur = False
    sc.frame_set(1)
    return sc


@needs_renderer
def test_ray_visibility_matches_cycles(tmp_path):
    sc = visibility_scene()
    err, noise, ours, ref = compare_with_cycles(sc, tmp_path, "ray_visibility")
    assert err <= bound(noise), (err, noise)
    # both flags change the image: all-visible differs from it by far more than the noise
    for name in ("Ghost", "NoShadow"):
        ob = bpy.data.objects[name]
        ob.visible_camera = ob.visible_shadow = True
    plain = _render(sc, "STBVH", str(tmp_path / "all_visible.exr"))
    assert tile_rmse(plain, ref) > 3 * bound(noise), (tile_rmse(plain, ref), noise)
