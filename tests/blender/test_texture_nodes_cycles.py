"""Texture nodes through the add-on against Cycles 3.4 (texture programs; issue 8).

One scene holds a 4 x 3 grid of quads seen from straight above by an orthographic camera, each quad
with a material that exercises one node (UV Map, Texture Coordinate + Mapping, Math, Mix, Mix RGB,
Invert, Separate / Combine Color, Color Attribute, Attribute, Normal Map, Bump, textured emission,
Math into a Glossy roughness). It is rendered by STBVH and by Cycles (seeds 0 and 1 each, the
recipe of test_materials_cycles.py). For each quad (its inner 24 x 24 pixels, 36 tiles of 4 x 4) the
test prints the mean against Cycles and asserts |mean_ours - mean_cycles| <= 3·√(σc² + σo²) per
channel, σ the standard error of the seed-to-seed difference of the quad's mean (from its tiles),
plus 1% of the mean for 8-bit and MIP-filter rounding; and per-pixel RMSE over the quad within 2×
Cycles' own seed-to-seed RMSE there (+ 2% of the mean). Figures are printed.

The tiled floor (ray differentials): a 40 x 40 tiled checker under a grazing perspective view,
rendered by STBVH with texture_differentials on and off (finest MIP) and by Cycles (which reads the
full-resolution image, no MIP-maps, and averages over its samples). Printed: seed-to-seed RMSE of
each (the aliasing noise) and RMSE against Cycles; asserted: the means agree with Cycles within the
noise bound both ways and the MIP-filtered render is less noisy than the finest-level one.
"""

import json
import math
import os

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import blender_versions as bv
from test_addon_engine import needs_renderer, render_exr
from test_materials_cycles import SAMPLES, _cycles, _material, checker_image  # Cycles renders SAMPLES too

CELL, COLS, ROWS = 32, 4, 3


def _float_image(name, px, tmpdir):
    """A float image [H, W, 4] (rows top-down) saved as EXR, Non-Color."""
    h, w = px.shape[:2]
    img = bpy.data.images.new(name, w, h, float_buffer=True, alpha=True)
    img.pixels.foreach_set(np.ascontiguousarray(px[::-1], np.float32).ravel())
    path = os.path.join(str(tmpdir), name + ".exr")
    img.filepath_raw = path
    img.file_format = "OPEN_EXR"
    img.save()
    img = bpy.data.images.load(path, check_existing=False)
    img.colorspace_settings.name = "Non-Color"
    return img


def normal_map_image(tmpdir, n=32):
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    sx = 0.6 * np.cos(2 * math.pi * xx / n * 2)
    sy = 0.6 * np.sin(2 * math.pi * yy / n)
    nrm = np.stack([sx, sy, np.ones_like(sx)], -1)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    px = np.concatenate([0.5 * nrm + 0.5, np.ones((n, n, 1))], -1)
    return _float_image("normalmap", px, tmpdir)


def height_image(tmpdir, n=32):
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    h = 0.5 + 0.5 * np.sin(2 * math.pi * xx / n) * np.cos(2 * math.pi * yy / n)
    px = np.stack([h, h, h, np.ones_like(h)], -1)
    return _float_image("height", px, tmpdir)


def _principled(nodes, links, out, **inputs):
    p = nodes.new("ShaderNodeBsdfPrincipled")
    bv.principled_input(p, "Specular").default_value = 0.0
    p.inputs["Roughness"].default_value = 0.8
    for k, v in inputs.items():
        p.inputs[k].default_value = v
    links.new(p.outputs["BSDF"], out.inputs["Surface"])
    return p


def _image_node(nodes, image, interpolation="Linear"):
    t = nodes.new("ShaderNodeTexImage")
    t.image = image
    t.interpolation = interpolation
    return t


def materials(tmpdir):
    """(name, material builder) per quad, row by row from the top left."""
    check = checker_image("tn_checker")
    nmap = normal_map_image(tmpdir)
    height = height_image(tmpdir)

    def uv_map(nodes, links, out):
        p = _principled(nodes, links, out)
        t = _image_node(nodes, check)
        uv = nodes.new("ShaderNodeUVMap")
        uv.uv_map = "Rotated"
        links.new(uv.outputs["UV"], t.inputs["Vector"])
        links.new(t.outputs["Color"], p.inputs["Base Color"])

    def generated_mapping(nodes, links, out):
        p = _principled(nodes, links, out)
        t = _image_node(nodes, check)
        tc = nodes.new("ShaderNodeTexCoord")
        m = nodes.new("ShaderNodeMapping")
        m.vector_type = "TEXTURE"
        m.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(30))
        m.inputs["Scale"].default_value = (0.5, 0.7, 1.0)
        links.new(tc.outputs["Generated"], m.inputs["Vector"])
        links.new(m.outputs["Vector"], t.inputs["Vector"])
        links.new(t.outputs["Color"], p.inputs["Base Color"])

    def object_mapping(nodes, links, out):
        p = _principled(nodes, links, out)
        t = _image_node(nodes, check)
        tc = nodes.new("ShaderNodeTexCoord")
        m = nodes.new("ShaderNodeMapping")
        m.vector_type = "POINT"
        m.inputs["Location"].default_value = (0.3, 0.1, 0.0)
        m.inputs["Scale"].default_value = (0.6, 0.6, 1.0)
        links.new(tc.outputs["Object"], m.inputs["Vector"])
        links.new(m.outputs["Vector"], t.inputs["Vector"])
        links.new(t.outputs["Color"], p.inputs["Base Color"])

    def math_channels(nodes, links, out):
        p = _principled(nodes, links, out)
        t = _image_node(nodes, check)
        sep = nodes.new("ShaderNodeSeparateColor")
        comb = nodes.new("ShaderNodeCombineColor")
        m1 = nodes.new("ShaderNodeMath")
        m1.operation = "MULTIPLY"
        m1.use_clamp = True
        m1.inputs[1].default_value = 1.6
        m2 = nodes.new("ShaderNodeMath")
        m2.operation = "POWER"
        m2.inputs[1].default_value = 2.0
        m3 = nodes.new("ShaderNodeMath")
        m3.operation = "SUBTRACT"
        m3.inputs[0].default_value = 1.0
        links.new(t.outputs["Color"], sep.inputs["Color"])
        links.new(sep.outputs["Red"], m1.inputs[0])
        links.new(sep.outputs["Green"], m2.inputs[0])
        links.new(sep.outputs["Blue"], m3.inputs[1])
        links.new(m1.outputs[0], comb.inputs["Red"])
        links.new(m2.outputs[0], comb.inputs["Green"])
        links.new(m3.outputs[0], comb.inputs["Blue"])
        links.new(comb.outputs["Color"], p.inputs["Base Color"])

    def mix_multiply(nodes, links, out):
        p = _principled(nodes, links, out)
        t = _image_node(nodes, check)
        mix = nodes.new("ShaderNodeMix")
        mix.data_type = "RGBA"
        mix.blend_type = "MULTIPLY"
        mix.clamp_result = True
        mix.inputs["Factor"].default_value = 0.8
        mix.inputs[7].default_value = (0.9, 0.5, 1.4, 1.0)  # B_Color
        links.new(t.outputs["Color"], mix.inputs[6])        # A_Color
        links.new(mix.outputs[2], p.inputs["Base Color"])   # Result_Color

    def mixrgb_invert(nodes, links, out):
        p = _principled(nodes, links, out)
        t = _image_node(nodes, check)
        mix = nodes.new("ShaderNodeMixRGB")
        mix.blend_type = "SCREEN"
        mix.inputs["Fac"].default_value = 0.6
        mix.inputs["Color2"].default_value = (0.2, 0.4, 0.1, 1.0)
        inv = nodes.new("ShaderNodeInvert")
        inv.inputs["Fac"].default_value = 0.7
        links.new(t.outputs["Color"], mix.inputs["Color1"])
        links.new(mix.outputs["Color"], inv.inputs["Color"])
        links.new(inv.outputs["Color"], p.inputs["Base Color"])

    def color_attribute(nodes, links, out):
        p = _principled(nodes, links, out)
        vc = nodes.new("ShaderNodeVertexColor")
        vc.layer_name = "Col"
        links.new(vc.outputs["Color"], p.inputs["Base Color"])

    def attribute_invert(nodes, links, out):
        p = _principled(nodes, links, out)
        a = nodes.new("ShaderNodeAttribute")
        a.attribute_name = "Col"
        inv = nodes.new("ShaderNodeInvert")
        links.new(a.outputs["Color"], inv.inputs["Color"])
        links.new(inv.outputs["Color"], p.inputs["Base Color"])

    def normal_map(nodes, links, out):
        p = _principled(nodes, links, out, **{"Base Color": (0.8, 0.8, 0.8, 1.0)})
        t = _image_node(nodes, nmap)
        nm = nodes.new("ShaderNodeNormalMap")
        nm.uv_map = "UVMap"
        links.new(t.outputs["Color"], nm.inputs["Color"])
        links.new(nm.outputs["Normal"], p.inputs["Normal"])

    def bump(nodes, links, out):
        p = _principled(nodes, links, out, **{"Base Color": (0.8, 0.8, 0.8, 1.0)})
        t = _image_node(nodes, height)
        b = nodes.new("ShaderNodeBump")
        b.inputs["Distance"].default_value = 0.3
        links.new(t.outputs["Color"], b.inputs["Height"])
        links.new(b.outputs["Normal"], p.inputs["Normal"])

    def emission(nodes, links, out):
        e = nodes.new("ShaderNodeEmission")
        t = _image_node(nodes, check)
        m = nodes.new("ShaderNodeMath")
        m.operation = "ADD"
        m.inputs[1].default_value = 0.5
        links.new(t.outputs["Color"], e.inputs["Color"])
        links.new(t.outputs["Color"], m.inputs[0])
        links.new(m.outputs[0], e.inputs["Strength"])
        links.new(e.outputs["Emission"], out.inputs["Surface"])

    def glossy_roughness(nodes, links, out):
        g = nodes.new("ShaderNodeBsdfGlossy")
        g.distribution = "GGX"
        g.inputs["Color"].default_value = (0.9, 0.8, 0.6, 1.0)
        t = _image_node(nodes, check)
        m = nodes.new("ShaderNodeMath")
        m.operation = "MULTIPLY_ADD"
        m.inputs[1].default_value = 0.6
        m.inputs[2].default_value = 0.2
        links.new(t.outputs["Color"], m.inputs[0])
        links.new(m.outputs[0], g.inputs["Roughness"])
        links.new(g.outputs["BSDF"], out.inputs["Surface"])

    return [("uv_map_named", uv_map), ("generated_mapping_texture", generated_mapping),
            ("object_mapping_point", object_mapping), ("separate_math_combine", math_channels),
            ("mix_multiply_clamp", mix_multiply), ("mixrgb_screen_invert", mixrgb_invert),
            ("color_attribute", color_attribute), ("attribute_invert", attribute_invert),
            ("normal_map_tangent", normal_map), ("bump", bump), ("textured_emission", emission),
            ("math_glossy_roughness", glossy_roughness)]


def _quad(sc, col, row, mat):
    x = (col - (COLS - 1) / 2) * 2.0
    y = ((ROWS - 1) / 2 - row) * 2.0
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=4, y_subdivisions=4, size=1.8, location=(x, y, 0))
    ob = bpy.context.active_object
    me = ob.data
    rot = me.uv_layers.new(name="Rotated")
    base = me.uv_layers["UVMap"]
    for lr, lb in zip(rot.data, base.data):
        u, v = lb.uv
        lr.uv = (0.5 + 0.8 * (v - 0.5) + 0.1, 0.5 - 0.8 * (u - 0.5))
    base.active_render = True
    rng = np.random.default_rng(7 + col + 4 * row)
    ca = me.color_attributes.new("Col", "FLOAT_COLOR", "CORNER")
    for d in ca.data:
        d.color = (*rng.uniform(0.05, 0.95, 3), 1.0)
    me.materials.append(mat)
    return ob


def grid_scene(tmp_path):
    from test_materials_cycles import _configure
    sc = lib.fresh_scene((COLS * CELL, ROWS * CELL))
    sc.render.use_motion_blur = False
    _configure(sc)
    sc.render.resolution_x, sc.render.resolution_y = COLS * CELL, ROWS * CELL
    sc.stbvh.samples = SAMPLES
    sc.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.25, 0.25, 0.3, 1.0)
    cam = lib.add_camera(sc, location=(0.0, 0.0, 10.0), look_at=(0.0, 0.0, 0.0))
    cam.rotation_euler = (0.0, 0.0, 0.0)
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 2.0 * COLS
    sun = bpy.data.objects["Sun"]
    sun.rotation_euler = (math.radians(40), 0.0, math.radians(30))
    names = []
    for i, (name, build) in enumerate(materials(tmp_path)):
        _quad(sc, i % COLS, i // COLS, _material(name, build))
        names.append(name)
    return sc, names


def _region_stats(imgs, name_index):
    """Per-quad figures from [ours, ours1, cycles0, cycles1] images (rows bottom-up, as loaded)."""
    col, row = name_index % COLS, name_index // COLS
    y0 = (ROWS - 1 - row) * CELL + 4  # rows bottom-up
    x0 = col * CELL + 4
    a, a1, r0, r1 = (x[y0:y0 + 24, x0:x0 + 24, :3].astype(np.float64) for x in imgs)

    def tiles(x):
        return x.reshape(6, 4, 6, 4, 3).mean(axis=(1, 3)).reshape(-1, 3)
    d, do = tiles(r0) - tiles(r1), tiles(a) - tiles(a1)
    sc_, so_ = d.std(axis=0, ddof=1) / math.sqrt(len(d)), do.std(axis=0, ddof=1) / math.sqrt(len(d))
    m, m0 = a.reshape(-1, 3).mean(0), r0.reshape(-1, 3).mean(0)
    bound = 3.0 * np.sqrt(sc_ ** 2 + so_ ** 2) + 0.01 * m0
    rmse = float(np.sqrt(((a - r0) ** 2).mean()))
    rmse_seeds = float(np.sqrt(((r0 - r1) ** 2).mean()))
    return {"stbvh_mean": m.round(4).tolist(), "cycles_mean": m0.round(4).tolist(),
            "rel_mean_diff": (np.abs(m - m0) / np.maximum(m0, 1e-6)).round(4).tolist(),
            "mean_bound": bound.round(4).tolist(), "rmse": round(rmse, 4), "rmse_seeds": round(rmse_seeds, 4),
            "ok_mean": bool(np.all(np.abs(m - m0) <= bound)),
            "ok_rmse": bool(rmse <= 2.0 * rmse_seeds + 0.02 * float(m0.mean()))}


@needs_renderer
def test_texture_nodes_grid_against_cycles(tmp_path):
    from stbvh_render import engine
    sc, names = grid_scene(tmp_path)
    reports = []
    from stbvh_render.sync import material as sync_material
    for mat in bpy.data.materials:
        sync_material.translate(mat, lambda level, msg: reports.append(msg), sync_material.ImageTable())
    print("reports:", reports)
    assert not reports, reports  # every node of the grid is translated, nothing approximated
    imgs = []
    for seed in (0, 1):
        sc.stbvh.seed = seed
        imgs.append(render_exr(sc, str(tmp_path / f"grid_stbvh{seed}.exr")))
        assert engine.LAST["status"] == "finished", engine.LAST
    imgs = [imgs[0], imgs[1], _cycles(sc, 0, str(tmp_path / "grid_cycles0.exr")),
            _cycles(sc, 1, str(tmp_path / "grid_cycles1.exr"))]
    sc.render.engine = "STBVH"
    sc.stbvh.use_denoising = False  # the raw render against Cycles' (its denoiser off too)
    failures = []
    for i, name in enumerate(names):
        f = _region_stats(imgs, i)
        print("texture node vs cycles:", json.dumps({"node": name, "samples": SAMPLES, **f}))
        if not (f["ok_mean"] and f["ok_rmse"]):
            failures.append(name)
    assert not failures, failures


@needs_renderer
def test_packed_image_temp_files_removed_after_render(tmp_path):
    from stbvh_render import engine
    sc, _ = grid_scene(tmp_path)
    img = bpy.data.images["tn_checker"]
    img.pack()
    sc.stbvh.samples = 1
    render_exr(sc, str(tmp_path / "packed.exr"))
    d = engine.LAST.get("temp_image_dir")
    assert engine.LAST["status"] == "finished" and d is not None and d.startswith("/"), engine.LAST
    assert not os.path.exists(d), d
    # and on cancel: the test seam presses Esc once the frame is exported (images written)
    engine.TEST_BREAK = lambda: bool(engine.LAST.get("steps"))
    try:
        from test_addon_engine import run_render
        run_render(write_still=False)
    finally:
        engine.TEST_BREAK = None
    d2 = engine.LAST.get("temp_image_dir")
    assert engine.LAST["status"] == "cancelled", engine.LAST
    assert d2 is not None and d2 != d and not os.path.exists(d2), engine.LAST


def tiled_floor_scene(tmp_path):
    from test_materials_cycles import _configure
    sc = lib.fresh_scene((96, 64))
    sc.render.use_motion_blur = False
    _configure(sc)
    sc.render.resolution_x, sc.render.resolution_y = 96, 64
    sc.stbvh.samples = SAMPLES

    def build(nodes, links, out):
        p = _principled(nodes, links, out)
        t = _image_node(nodes, checker_image("tile", n=32))
        tc = nodes.new("ShaderNodeTexCoord")
        m = nodes.new("ShaderNodeMapping")
        m.vector_type = "POINT"
        m.inputs["Scale"].default_value = (40.0, 40.0, 1.0)
        links.new(tc.outputs["UV"], m.inputs["Vector"])
        links.new(m.outputs["Vector"], t.inputs["Vector"])
        links.new(t.outputs["Color"], p.inputs["Base Color"])
    bpy.ops.mesh.primitive_plane_add(size=60.0, location=(0, 20, 0))
    bpy.context.active_object.data.materials.append(_material("Tiles", build))
    lib.add_camera(sc, location=(0.0, -6.0, 1.2), look_at=(0.0, 10.0, 0.0), lens=30)
    return sc


@needs_renderer
def test_tiled_floor_ray_differentials(tmp_path):
    sc = tiled_floor_scene(tmp_path)
    out = {}
    for diff in (True, False):
        sc.stbvh.texture_differentials = diff
        runs = []
        for seed in (0, 1):
            sc.stbvh.seed = seed
            runs.append(render_exr(sc, str(tmp_path / f"floor_{diff}_{seed}.exr"))[..., :3].astype(np.float64))
        out[diff] = runs
    c = [_cycles(sc, s, str(tmp_path / f"floor_cycles{s}.exr"))[..., :3].astype(np.float64) for s in (0, 1)]
    sc.render.engine = "STBVH"
    sc.stbvh.use_denoising = False
    figures = {"samples": SAMPLES, "cycles_rmse_seeds": float(np.sqrt(((c[0] - c[1]) ** 2).mean()))}

    def tiles(x):
        return x.reshape(8, 8, 12, 8, 3).mean(axis=(1, 3)).reshape(-1, 3)
    for diff, (a, a1) in out.items():
        key = "mip" if diff else "finest"
        d, do = tiles(c[0]) - tiles(c[1]), tiles(a) - tiles(a1)
        bound = 3.0 * np.sqrt(d.std(0, ddof=1) ** 2 + do.std(0, ddof=1) ** 2) / math.sqrt(len(d))
        m, m0 = a.reshape(-1, 3).mean(0), c[0].reshape(-1, 3).mean(0)
        figures[key] = {"rmse_seeds": float(np.sqrt(((a - a1) ** 2).mean())),
                        "rmse_vs_cycles": float(np.sqrt(((a - c[0]) ** 2).mean())),
                        "mean": m.round(4).tolist(), "cycles_mean": m0.round(4).tolist(),
                        "mean_bound": bound.round(4).tolist(), "ok_mean": bool(np.all(np.abs(m - m0) <= bound + 0.01 * m0))}
    print("tiled floor:", json.dumps(figures))
    assert figures["mip"]["ok_mean"] and figures["finest"]["ok_mean"], figures
    assert figures["mip"]["rmse_seeds"] < figures["finest"]["rmse_seeds"], figures
