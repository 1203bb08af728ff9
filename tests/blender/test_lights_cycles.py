"""One light at a time through the add-on against this Blender's Cycles (3.4 in Debian's Blender, 4.5 in
bpy): each light type and the settings Cycles 4.x added (runs inside Blender through tests/blender/run.py).

Cycles changed its lights between 3.4 and 4.x (the module doc of stbvh/rendering.py has the formulas):
spot lights lost their extra cos α (3.5), area lights emit P/(πA) instead of P/(4A), a soft sun's
irradiance is exactly its strength, point and spot lights with Soft Falloff off are spheres (4.0),
Normalize and Exposure came in 4.2, the blackbody Temperature in 4.5. The add-on asks
``compat.light_convention`` which model the running Blender has; these scenes tell the two models apart.

Scene: the light over a white Diffuse floor with a Diffuse sphere on it (shadows, one interreflection),
world black, the recipe of test_materials_cycles (64 spp both, bounce limits the same). The bound is that
file's: each channel mean within MEAN_SIGMAS standard deviations of ours minus Cycles, from the
seed-to-seed differences of both engines' 8x8-tile means (with a floor of 2e-4 of the mean for the
noiseless parts of a sharp sun's image); the per-pixel RMSE within 2x Cycles' seed-to-seed RMSE.
A setting this Blender does not have is skipped, its reason printed. Figures printed per scene.
"""

import json
import math

import bpy
import numpy as np
import pytest

import addon_testlib as lib
from test_addon_engine import needs_renderer, render_exr

RES = (64, 48)
SAMPLES = 64
MEAN_SIGMAS = 3.0
FLOOR = 2e-4  # relative: float rounding of a noiseless image

# name: (light type, light data settings, location, rotation in degrees, the Blender version it needs)
CASES = {
    "point": ("POINT", {"energy": 150.0, "shadow_soft_size": 0.25}, (0.6, -0.8, 2.2), (0, 0, 0), None),
    "point_sphere": ("POINT", {"energy": 150.0, "shadow_soft_size": 0.6, "use_soft_falloff": False},
                     (0.6, -0.8, 2.0), (0, 0, 0), (4, 0, 0)),
    "spot": ("SPOT", {"energy": 500.0, "shadow_soft_size": 0.1, "spot_size": math.radians(70), "spot_blend": 0.3},
             (-1.0, -1.2, 2.8), (30, 0, -40), None),
    "spot_sphere": ("SPOT", {"energy": 500.0, "shadow_soft_size": 0.4, "spot_size": math.radians(70),
                             "spot_blend": 0.3, "use_soft_falloff": False}, (-1.0, -1.2, 2.8), (30, 0, -40), (4, 0, 0)),
    # 4.x measures the cone in the light's frame: a non-uniformly scaled spot is elliptical (3.4: round)
    "spot_scaled": ("SPOT", {"energy": 500.0, "shadow_soft_size": 0.1, "spot_size": math.radians(70),
                             "spot_blend": 0.3}, (-1.0, -1.2, 2.8), (30, 0, -40), None),
    "area_square": ("AREA", {"energy": 150.0, "shape": "SQUARE", "size": 1.0}, (0.0, -0.5, 2.5), (15, 0, 0), None),
    "area_disk": ("AREA", {"energy": 150.0, "shape": "DISK", "size": 1.2}, (0.5, 0.0, 2.5), (0, 20, 0), None),
    "area_rect_spread": ("AREA", {"energy": 150.0, "shape": "RECTANGLE", "size": 2.0, "size_y": 0.6,
                                  "spread": math.radians(60)}, (0.0, -0.5, 2.5), (15, 0, 10), None),
    "area_ellipse": ("AREA", {"energy": 150.0, "shape": "ELLIPSE", "size": 1.5, "size_y": 0.7,
                              "color": (1.0, 0.8, 0.6)}, (-0.5, 0.5, 2.2), (-20, 0, 0), None),
    "area_not_normalized": ("AREA", {"energy": 60.0, "shape": "SQUARE", "size": 0.5, "normalize": False},
                            (0.0, -0.5, 2.5), (15, 0, 0), (4, 2, 0)),
    "point_exposure": ("POINT", {"energy": 40.0, "shadow_soft_size": 0.25, "exposure": 1.5},
                       (0.6, -0.8, 2.2), (0, 0, 0), (4, 2, 0)),
    "point_temperature": ("POINT", {"energy": 150.0, "shadow_soft_size": 0.25, "use_temperature": True,
                                    "temperature": 3200.0}, (0.6, -0.8, 2.2), (0, 0, 0), (4, 5, 0)),
    "sun_sharp": ("SUN", {"energy": 3.0, "angle": 0.0}, (0, 0, 5), (35, 0, 30), None),
    "sun_8deg": ("SUN", {"energy": 3.0, "angle": math.radians(8.0)}, (0, 0, 5), (35, 0, 30), None),
    "sun_30deg": ("SUN", {"energy": 3.0, "angle": math.radians(30.0)}, (0, 0, 5), (35, 0, 30), None),
}
SCALES = {"spot_scaled": (1.0, 0.45, 0.8)}  # object scale of the light, (1, 1, 1) otherwise


def _diffuse(name, color):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    b = nt.nodes.new("ShaderNodeBsdfDiffuse")
    b.inputs["Color"].default_value = (*color, 1.0)
    b.inputs["Roughness"].default_value = 0.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(b.outputs["BSDF"], out.inputs["Surface"])
    return mat


def _scene(kind, props, location, rotation, scale=(1.0, 1.0, 1.0)):
    sc = lib.fresh_scene(RES)
    sc.render.use_motion_blur = False
    c = lib.comparison_settings(sc)
    sc.stbvh.samples = SAMPLES
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    sc.world = world
    bpy.ops.mesh.primitive_plane_add(size=10.0, location=(0, 0, 0))
    bpy.context.active_object.data.materials.append(_diffuse("Floor", (0.8, 0.8, 0.8)))
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=0.6, location=(-0.3, 0.3, 0.6))
    bpy.ops.object.shade_smooth()
    bpy.context.active_object.data.materials.append(_diffuse("Ball", (0.7, 0.45, 0.3)))
    la = bpy.data.lights.new("Light", kind)
    for k, v in props.items():
        setattr(la, k, v)
    ob = bpy.data.objects.new("Light", la)
    ob.location = location
    ob.rotation_euler = [math.radians(a) for a in rotation]
    ob.scale = scale
    sc.collection.objects.link(ob)
    lib.add_camera(sc, location=(0.0, -5.5, 3.5), look_at=(0.0, 0.0, 0.4), lens=32)
    return sc


def _tiles(x):
    """[H, W, 3] -> the means of its 8x8 tiles, [T, 3]."""
    h, w = x.shape[0] // 8, x.shape[1] // 8
    return x[:h * 8, :w * 8].reshape(h, 8, w, 8, 3).mean(axis=(1, 3)).reshape(-1, 3)


def _compare(name, sc, tmp_path):
    from stbvh_render import engine
    renders = {}
    for seed in (0, 1):
        sc.render.engine = "STBVH"
        sc.stbvh.seed = seed
        renders["ours%d" % seed] = render_exr(sc, str(tmp_path / f"{name}_stbvh{seed}.exr"))
        assert engine.LAST["status"] == "finished", engine.LAST
        assert not [r for r in engine.LAST["reports"] if r[0] == "ERROR"], engine.LAST["reports"]
    for seed in (0, 1):
        lib.cycles_recipe(sc, SAMPLES, seed)
        renders["cycles%d" % seed] = render_exr(sc, str(tmp_path / f"{name}_cycles{seed}.exr"))
    sc.render.engine = "STBVH"
    a, a1, r0, r1 = (renders[k][..., :3].astype(np.float64) for k in ("ours0", "ours1", "cycles0", "cycles1"))
    d, do = _tiles(r0) - _tiles(r1), _tiles(a) - _tiles(a1)
    sc_, so_ = d.std(axis=0, ddof=1) / math.sqrt(len(d)), do.std(axis=0, ddof=1) / math.sqrt(len(d))
    m, m0, m1 = (x.reshape(-1, 3).mean(0) for x in (a, r0, r1))
    bound = np.maximum(MEAN_SIGMAS * np.sqrt((sc_ ** 2 + so_ ** 2) / 2.0), FLOOR * m0)
    rmse_seeds = float(np.sqrt(((r0 - r1) ** 2).mean()))
    rmse = float(np.sqrt(((a - r0) ** 2).mean()))
    figures = {"scene": name, "blender": bpy.app.version_string, "samples": SAMPLES,
               "cycles_mean": m0.tolist(), "stbvh_mean": m.tolist(), "ratio": (m / m0).tolist(),
               "mean_bound_rel": (bound / m0).tolist(), "rmse": rmse, "rmse_seeds": rmse_seeds}
    print("lights vs cycles:", json.dumps(figures))
    assert np.all(np.abs(m - m0) <= bound), figures
    assert rmse <= 2.0 * rmse_seeds + FLOOR * float(m0.mean()), figures
    return figures


@needs_renderer
@pytest.mark.parametrize("name", list(CASES))
def test_one_light_matches_cycles(tmp_path, name):
    kind, props, location, rotation, needs = CASES[name]
    if needs is not None and tuple(bpy.app.version) < needs:
        reason = "%s needs Blender %s+ (this is %s)" % (name, ".".join(map(str, needs)), bpy.app.version_string)
        print("test_lights_cycles: skipped:", reason)
        pytest.skip(reason)
    _compare(name, _scene(kind, props, location, rotation, SCALES.get(name, (1.0, 1.0, 1.0))), tmp_path)
