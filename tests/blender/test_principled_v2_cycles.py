"""Principled BSDF v2 (Blender 4.x) through the add-on against Cycles 4.5, one scene per new input
(runs inside bpy 4.5 through tests/blender/run.py; skipped, with the reason printed, in Blender 3.4,
whose Principled BSDF is v1).

Each scene is rendered and compared as tests/blender/test_materials_cycles.py does (its `compare`:
ours against Cycles seed 0 within 2x Cycles' own seed-to-seed RMSE, and each channel's image mean
within 3 standard deviations of the seed-to-seed difference), under that file's world, sun and
bounce limits, with a Diffuse BSDF floor and a sharp sun (see _sphere_scene):
- Multiscatter GGX against GGX on a rough white metal sphere: both distributions are compared, and
  the brightening Multiscatter brings (the ratio of the two image means) must show in Cycles and
  agree with ours;
- a coat over a red base (with and without Coat Tint);
- sheen on a dark fabric sphere;
- Specular IOR Level and a coloured Specular Tint on a dark dielectric;
- the default Principled BSDF, which must also render without any report;
- a Diffuse BSDF sphere, the control for the scene's lighting.
Figures are printed per scene.
"""

import json
import math

import bpy
import numpy as np
import pytest

from test_addon_engine import needs_renderer

V2 = bpy.app.version >= (4, 0, 0)
if not V2:
    print("test_principled_v2_cycles: skipped in Blender %s: Principled BSDF v2 needs Blender 4.0+"
          % bpy.app.version_string)
pytestmark = pytest.mark.skipif(not V2, reason="Principled BSDF v2 needs Blender 4.0+ (this is %s)"
                                % bpy.app.version_string)

if V2:
    import test_materials_cycles as mc


def _floor_material():
    def build(nodes, links, out):
        d = nodes.new("ShaderNodeBsdfDiffuse")
        d.inputs["Color"].default_value = (0.5, 0.5, 0.5, 1.0)
        links.new(d.outputs["BSDF"], out.inputs["Surface"])
    return mc._material("Floor", build)


def _v2(name, distribution="MULTI_GGX", **inputs):
    """A Principled BSDF (v2) material with the given inputs (socket name -> value)."""
    def build(nodes, links, out):
        p = nodes.new("ShaderNodeBsdfPrincipled")
        p.distribution = distribution
        for k, v in inputs.items():
            p.inputs[k].default_value = (*v, 1.0) if isinstance(v, tuple) else v
        links.new(p.outputs["BSDF"], out.inputs["Surface"])
    return mc._material(name, build)


def _sphere_scene(make_material):
    sc = mc._scene()  # a fresh file: materials are made after it
    # A sharp sun: Cycles 4.5's soft (8°) sun gives 0.16% more light than STBVH's (Cycles 3.4's) in this
    # scene, with or without the sphere (measured: a Diffuse sphere, world off); that belongs to the
    # light conventions, not to the BSDF compared here.
    bpy.data.objects["Sun"].data.angle = 0.0
    mc.add_floor(sc, _floor_material())
    mc.add_sphere(sc, make_material(), location=(0.0, 0.0, 0.9), radius=0.9)
    return sc


def _render_and_compare(name, make_material, tmp_path):
    """Scene with the sphere material ``make_material()``, compared with Cycles; figures + our reports."""
    from stbvh_render import engine
    sc = _sphere_scene(make_material)
    figures = mc.compare(name, sc, tmp_path)
    figures["reports"] = [m for level, m in engine.LAST["reports"] if level != "INFO"]  # INFO: the step summary
    print("principled v2:", json.dumps({"scene": name, "reports": figures["reports"]}))
    return figures


@needs_renderer
def test_multiscatter_vs_single_scatter_rough_white_metal(tmp_path):
    inputs = {"Base Color": (0.95, 0.95, 0.95), "Metallic": 1.0, "Roughness": 0.8}
    ms = _render_and_compare("v2_metal_multi_ggx", lambda: _v2("MetalMS", "MULTI_GGX", **inputs), tmp_path)
    ss = _render_and_compare("v2_metal_ggx", lambda: _v2("MetalSS", "GGX", **inputs), tmp_path)
    # The energy Multiscatter GGX returns, as a ratio of image means (the floor dilutes it; the same
    # pixels in both engines).
    ratio_cycles = np.array(ms["cycles_mean"]) / np.array(ss["cycles_mean"])
    ratio_ours = np.array(ms["stbvh_mean"]) / np.array(ss["stbvh_mean"])
    # Noise of a ratio of two means: relative bounds add.
    rel_bound = (np.array(ms["mean_bound"]) / np.array(ms["cycles_mean"]) +
                 np.array(ss["mean_bound"]) / np.array(ss["cycles_mean"]))
    print("multiscatter energy:", json.dumps({"ratio_cycles": ratio_cycles.tolist(), "ratio_stbvh": ratio_ours.tolist(),
                                              "ratio_bound": (ratio_cycles * rel_bound).tolist()}))
    assert np.all(ratio_cycles > 1.0 + 2.0 * rel_bound), "Cycles 4.5 shows no multiscatter energy difference"
    assert np.all(np.abs(ratio_ours - ratio_cycles) <= ratio_cycles * rel_bound)
    assert not [m for m in ms["reports"] + ss["reports"] if "Multiscatter" in m or "single-scatter" in m]


@needs_renderer
@pytest.mark.parametrize("tint", [(1.0, 1.0, 1.0), (0.6, 0.8, 1.0)])
def test_coat_over_red_base(tmp_path, tint):
    mat = lambda: _v2("Coat", **{"Base Color": (0.8, 0.05, 0.04), "Roughness": 0.6, "Coat Weight": 1.0,
                         "Coat Roughness": 0.08, "Coat IOR": 1.6, "Coat Tint": tint})
    f = _render_and_compare("v2_coat_tint" if tint != (1.0, 1.0, 1.0) else "v2_coat", mat, tmp_path)
    assert not f["reports"], f["reports"]


@needs_renderer
def test_sheen_on_dark_fabric(tmp_path):
    mat = lambda: _v2("Fabric", **{"Base Color": (0.04, 0.02, 0.06), "Roughness": 0.9, "Sheen Weight": 1.0,
                           "Sheen Roughness": 0.3, "Sheen Tint": (1.0, 0.85, 0.7)})
    f = _render_and_compare("v2_sheen", mat, tmp_path)
    assert not f["reports"], f["reports"]


@needs_renderer
def test_specular_ior_level_and_tint(tmp_path):
    mat = lambda: _v2("Specular", **{"Base Color": (0.05, 0.08, 0.1), "Roughness": 0.3, "Specular IOR Level": 0.9,
                             "Specular Tint": (1.0, 0.55, 0.25)})
    f = _render_and_compare("v2_specular", mat, tmp_path)
    assert not f["reports"], f["reports"]


@needs_renderer
def test_default_principled_renders_without_report(tmp_path):
    def default():
        mat = bpy.data.materials.new("Default")
        mat.use_nodes = True  # Blender's default node tree: a default Principled BSDF into the output
        assert mat.node_tree.nodes["Principled BSDF"].distribution == "MULTI_GGX"
        return mat
    f = _render_and_compare("v2_default", default, tmp_path)
    assert not f["reports"], f["reports"]


@needs_renderer
def test_control_diffuse_sphere(tmp_path):
    """The same scene with a Diffuse BSDF sphere: what the world, sun and floor alone give."""
    def diffuse():
        def build(nodes, links, out):
            d = nodes.new("ShaderNodeBsdfDiffuse")
            d.inputs["Color"].default_value = (0.04, 0.02, 0.06, 1.0)
            links.new(d.outputs["BSDF"], out.inputs["Surface"])
        return mc._material("Control", build)
    f = _render_and_compare("v2_control_diffuse", diffuse, tmp_path)
    assert not f["reports"], f["reports"]
