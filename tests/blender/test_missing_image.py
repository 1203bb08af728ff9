"""An Image Texture (and a world Environment Texture) whose file does not exist, against Cycles (issue 22).

Cycles renders an image it cannot load as magenta (1, 0, 1), alpha 1, so that an artist sees at once that a
texture is missing. STBVH does the same and keeps its warning. The scene: two emissive quads seen straight on by
an orthographic camera, one emitting the missing image's Color, one its Alpha, over a world whose Background
colour comes from a missing environment image at strength 0.5. The emission colours' own defaults (green, and
no image alpha at all) would show if the missing image fell back to the input's default. Emission and the
background are noise-free, so each region's mean is compared with Cycles' to 1% (edge pixels left out).
"""

import os

import bpy
import numpy as np

import addon_testlib as lib
from test_addon_engine import needs_renderer, render_exr

RES = (48, 32)
SAMPLES = 4


def missing_image(tmp_path, filename):
    """An image datablock of a file that existed when it was loaded and has been deleted since (as a model
    whose textures were not copied along)."""
    path = os.path.join(str(tmp_path), filename)
    img = bpy.data.images.new(filename, 4, 4)
    img.filepath_raw = path
    img.file_format = "HDR" if filename.endswith(".hdr") else "PNG"
    img.save()
    bpy.data.images.remove(img)
    img = bpy.data.images.load(path, check_existing=False)
    os.remove(path)
    assert img.source == "FILE" and not os.path.exists(bpy.path.abspath(img.filepath))
    return img


def _emitting_quad(sc, name, x, output, tmp_path):
    """A 0.9-wide quad at x facing the camera (-Y), emitting the given output of an Image Texture whose file
    does not exist; the Emission colour's default is green."""
    img = missing_image(tmp_path, "missing_%s.png" % name)
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (0.1, 0.8, 0.1, 1.0)
    em.inputs["Strength"].default_value = 1.0
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    nt.links.new(tex.outputs[output], em.inputs["Color"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    quad = lib.add_grid(sc, name, x=2, y=2, size=0.45)  # 0.9 across
    quad.location = (x, 0.0, 0.0)
    quad.rotation_euler = (np.pi / 2, 0.0, 0.0)
    quad.data.materials.append(mat)
    return quad


def missing_image_scene(tmp_path):
    sc = lib.fresh_scene(RES)
    sc.render.use_motion_blur = False
    sc.view_settings.view_transform = "Standard"
    sc.view_settings.look = "None"
    sc.render.filter_size = 1.5
    cam = lib.add_camera(sc, location=(0, -5, 0), look_at=(0, 0, 0))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 2.0
    _emitting_quad(sc, "ColorOut", -0.5, "Color", tmp_path)
    _emitting_quad(sc, "AlphaOut", 0.5, "Alpha", tmp_path)
    world = bpy.data.worlds.new("MissingWorld")
    world.use_nodes = True
    nt = world.node_tree
    bg = nt.nodes["Background"]
    bg.inputs["Color"].default_value = (0.1, 0.8, 0.1, 1.0)
    bg.inputs["Strength"].default_value = 0.5
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = missing_image(tmp_path, "missing_world.hdr")
    nt.links.new(env.outputs["Color"], bg.inputs["Color"])
    sc.world = world
    return sc


def _regions(img):
    """Means [3] of the inner pixels of the left quad, the right quad and the background strip at the top."""
    h, w = img.shape[:2]
    q = h // 2  # the view is 2 x 1.33 units, a quad 0.9 across: its centre at column w/4 (3w/4), 21 px wide
    left = img[q - 6:q + 6, w // 4 - 6:w // 4 + 6, :3].reshape(-1, 3).mean(0)
    right = img[q - 6:q + 6, 3 * w // 4 - 6:3 * w // 4 + 6, :3].reshape(-1, 3).mean(0)
    top = img[h - 2:, :, :3].reshape(-1, 3).mean(0)
    return left, right, top


@needs_renderer
def test_missing_images_render_magenta_as_in_cycles(tmp_path):
    sc = missing_image_scene(tmp_path)
    sc.render.engine = "STBVH"
    sc.stbvh.samples = SAMPLES
    ours = render_exr(sc, str(tmp_path / "stbvh.exr"))
    from stbvh_render import engine
    assert engine.LAST["status"] == "finished", engine.LAST
    warnings = [m for level, m in engine.LAST["reports"] if level == "WARNING" and "does not exist" in m]
    lib.cycles_recipe(sc, SAMPLES, 0)
    ref = render_exr(sc, str(tmp_path / "cycles.exr"))
    names = ("Color output", "Alpha output", "world")
    for name, a, b in zip(names, _regions(ours), _regions(ref)):
        print("missing image, %s: STBVH %s, Cycles %s" % (name, np.round(a, 4), np.round(b, 4)))
    for a, b in zip(_regions(ours), _regions(ref)):
        np.testing.assert_allclose(a, b, atol=0.01)
    left, right, top = _regions(ref)
    np.testing.assert_allclose(left, (1.0, 0.0, 1.0), atol=0.01)   # Cycles' magenta, not the default green
    np.testing.assert_allclose(right, (1.0, 1.0, 1.0), atol=0.01)  # alpha 1
    np.testing.assert_allclose(top, (0.5, 0.0, 0.5), atol=0.01)    # magenta x strength 0.5
    assert len(warnings) == 3 and all("magenta" in m for m in warnings), warnings
