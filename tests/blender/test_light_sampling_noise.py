"""Light sampling against Cycles' noise: a sun under a constant world.

Cycles 3.4 samples the world as a light only when it varies over directions (an image or a sky:
`LightManager::test_enabled_lights` disables background MIS otherwise); a constant world is reached by
BSDF-sampled rays alone, and every light sample goes to the other lights. Spending half the light samples
on a constant world instead doubles the noise of sunlit diffuse surfaces. This test measures the
seed-to-seed noise of both engines on a diffuse floor and sphere under a sun and a grey world, and asks
that STBVH's noise stays within NOISE_RATIO of Cycles' at equal samples, and that the images agree.
"""

import math

import bpy
import numpy as np

import addon_testlib as lib
from test_addon_engine import load_pixels, needs_renderer
from test_shading_vs_cycles import _render

NOISE_RATIO = 1.35  # STBVH seed-to-seed RMSE / Cycles'; the two samplers differ (Sobol' vs PMJ)


def sun_world_scene(world_colour=(0.3, 0.3, 0.3)):
    scene = lib.fresh_scene(res=(96, 72))
    scene.render.use_motion_blur = False
    lib.add_camera(scene, location=(0, -6, 2.5), look_at=(0, 0, 0.5), lens=35)
    bpy.ops.mesh.primitive_plane_add(size=8)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1, location=(0, 0, 1))
    bpy.ops.object.shade_smooth()
    grey = bpy.data.materials.new("Grey")
    grey.diffuse_color = (0.6, 0.6, 0.6, 1)
    grey.use_nodes = True
    tree = grey.node_tree
    tree.nodes.remove(tree.nodes["Principled BSDF"])
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.6, 0.6, 0.6, 1)
    tree.links.new(diffuse.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    for ob in scene.objects:
        if ob.type == "MESH":
            ob.data.materials.append(grey)
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy, sun.angle = 2.0, math.radians(3)
    sob = bpy.data.objects.new("Sun", sun)
    scene.collection.objects.link(sob)
    sob.rotation_euler = (math.radians(40), 0, math.radians(30))
    world = bpy.data.worlds.new("World")
    world.color = world_colour
    world.use_nodes = False
    scene.world = world
    scene.view_settings.view_transform = "Standard"
    return scene


def rmse(a, b):
    return float(np.sqrt(((a[..., :3] - b[..., :3]) ** 2).mean()))


@needs_renderer
def test_sun_and_constant_world_noise_matches_cycles(tmp_path):
    scene = sun_world_scene()
    s0 = _render(scene, "STBVH", str(tmp_path / "s0.exr"), seed=0)
    s1 = _render(scene, "STBVH", str(tmp_path / "s1.exr"), seed=1)
    c0 = _render(scene, "CYCLES", str(tmp_path / "c0.exr"), seed=0)
    c1 = _render(scene, "CYCLES", str(tmp_path / "c1.exr"), seed=1)
    n_s, n_c = rmse(s0, s1), rmse(c0, c1)
    mean_s, mean_c = float(s0[..., :3].mean()), float(c0[..., :3].mean())
    print("sun + constant world: seed-to-seed RMSE STBVH %.5f, Cycles %.5f (ratio %.2f); mean %.4f vs %.4f"
          % (n_s, n_c, n_s / n_c, mean_s, mean_c))
    assert n_s <= NOISE_RATIO * n_c
    assert abs(mean_s - mean_c) <= 0.01 * mean_c + 2 * n_c / math.sqrt(s0[..., 0].size)
