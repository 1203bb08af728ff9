"""The Properties editor with STBVH chosen shows what Cycles shows (inside blender -b, default scene).

Every panel whose poll() is true for CYCLES in the Output, View Layer, World, Object, Material and
Data tabs (and the Render tab) is shown for STBVH too, or STBVH shows its own equivalent, or it is a
Cycles-only panel listed below with its reason.
"""

import bpy
import pytest

import addon_testlib as lib
import panel_census

#: Cycles panels drawn by an STBVH panel of its own (same settings, or the subset STBVH reads).
EQUIVALENT = {
    "CYCLES_RENDER_PT_sampling": "STBVH_PT_render",
    "CYCLES_RENDER_PT_sampling_render": "STBVH_PT_sampling",
    "CYCLES_RENDER_PT_light_paths": "STBVH_PT_render",
    "CYCLES_RENDER_PT_light_paths_max_bounces": "STBVH_PT_max_bounces",
    "CYCLES_RENDER_PT_light_paths_clamping": "STBVH_PT_clamping",
    "CYCLES_RENDER_PT_light_paths_caustics": "STBVH_PT_caustics",
    "CYCLES_RENDER_PT_sampling_render_denoise": "STBVH_PT_render",
    "CYCLES_WORLD_PT_preview": "STBVH_WORLD_PT_preview",
    "CYCLES_MATERIAL_PT_preview": "STBVH_MATERIAL_PT_preview",
    "CYCLES_LIGHT_PT_preview": "STBVH_LIGHT_PT_preview",
    "CYCLES_RENDER_PT_performance": "STBVH_PT_render",
    "CYCLES_RENDER_PT_performance_threads": "STBVH_PT_render",
    "CYCLES_RENDER_PT_motion_blur": "STBVH_PT_motion_blur",
    "CYCLES_RENDER_PT_motion_blur_curve": "STBVH_PT_motion_blur_curve",
    "CYCLES_RENDER_PT_film": "STBVH_PT_film",
    "CYCLES_RENDER_PT_film_pixel_filter": "STBVH_PT_film",
    "CYCLES_RENDER_PT_film_transparency": "STBVH_PT_film",
    "CYCLES_RENDER_PT_simplify": "RENDER_PT_simplify",
    "CYCLES_RENDER_PT_simplify_render": "RENDER_PT_simplify_render",
    "CYCLES_RENDER_PT_simplify_viewport": "RENDER_PT_simplify_viewport",
    "CYCLES_VIEW3D_PT_simplify_greasepencil": "RENDER_PT_simplify_greasepencil",
    "CYCLES_PT_post_processing": "RENDER_PT_post_processing",
    "CYCLES_RENDER_PT_passes": "STBVH_VIEWLAYER_PT_passes",
    "CYCLES_RENDER_PT_passes_data": "STBVH_VIEWLAYER_PT_passes",
    "CYCLES_WORLD_PT_surface": "STBVH_WORLD_PT_surface",
    "CYCLES_OBJECT_PT_visibility": "STBVH_OBJECT_PT_visibility",
    "CYCLES_OBJECT_PT_visibility_ray_visibility": "STBVH_OBJECT_PT_visibility",
    "CYCLES_OBJECT_PT_motion_blur": "STBVH_PT_object_motion",
    "CYCLES_PT_context_material": "STBVH_MATERIAL_PT_context",
    "CYCLES_MATERIAL_PT_surface": "STBVH_MATERIAL_PT_surface",
    "CYCLES_LIGHT_PT_light": "STBVH_LIGHT_PT_light",
    "CYCLES_LIGHT_PT_nodes": "STBVH_LIGHT_PT_nodes",
    "CYCLES_CAMERA_PT_dof": "STBVH_CAMERA_PT_dof",
}

#: Cycles-only panels: settings STBVH does not have, with the reason.
CYCLES_ONLY = {
    "CYCLES_RENDER_PT_sampling_viewport": "the viewport stays with EEVEE",
    "CYCLES_RENDER_PT_sampling_viewport_denoise": "the viewport stays with EEVEE",
    "CYCLES_RENDER_PT_sampling_advanced": "one sampler (Sobol-Owen); no scrambling distance, no adaptive threshold of its own",
    "CYCLES_RENDER_PT_light_paths_fast_gi": "no fast GI approximation",
    "CYCLES_RENDER_PT_performance_memory": "no tiles: the whole frame is one progressive render",
    "CYCLES_RENDER_PT_performance_final_render": "no persistent data between frames",
    "CYCLES_RENDER_PT_performance_viewport": "the viewport stays with EEVEE",
    "CYCLES_RENDER_PT_simplify_culling": "no camera or distance culling",
    "CYCLES_RENDER_PT_bake": "no baking",
    "CYCLES_RENDER_PT_bake_influence": "no baking",
    "CYCLES_RENDER_PT_bake_output": "no baking",
    "CYCLES_RENDER_PT_bake_output_margin": "no baking",
    "CYCLES_RENDER_PT_bake_selected_to_active": "no baking",
    "CYCLES_RENDER_PT_curves": "hair is always round line segments (no ribbons, no curve subdivisions)",
    "CYCLES_RENDER_PT_curves_viewport_display": "the viewport stays with EEVEE",
    "CYCLES_RENDER_PT_volumes": "no volumes",
    "CYCLES_RENDER_PT_filter": "view layer filters (environment, surfaces, hair ...) are not honoured",
    "CYCLES_RENDER_PT_override": "view layer material and sample overrides are not honoured",
    "CYCLES_RENDER_PT_passes_light": "no light passes: Combined, Depth and Normal only",
    "CYCLES_RENDER_PT_passes_crypto": "no Cryptomatte",
    "CYCLES_RENDER_PT_passes_aov": "no shader AOVs",
    "CYCLES_RENDER_PT_passes_lightgroups": "no light groups",
    "CYCLES_WORLD_PT_ray_visibility": "the world is visible to every ray",
    "CYCLES_WORLD_PT_settings": "world sampling is automatic",
    "CYCLES_WORLD_PT_settings_surface": "world sampling is automatic",
    "CYCLES_WORLD_PT_settings_volume": "no volumes",
    "CYCLES_WORLD_PT_settings_light_group": "no light groups",
    "CYCLES_WORLD_PT_volume": "no volumes",
    "CYCLES_OBJECT_PT_lightgroup": "no light groups",
    "CYCLES_OBJECT_PT_shading": "no GI approximation; of the shadow terminator only the Geometry Offset is read",
    "CYCLES_OBJECT_PT_shading_gi_approximation": "no GI approximation",
    "CYCLES_OBJECT_PT_shading_shadow_terminator": "the Geometry Offset is read (one value for the scene, the "
                                                   "largest, with a warning) but drawn only by Cycles; no "
                                                   "Shading Normal offset",
    "CYCLES_OBJECT_PT_visibility_culling": "no camera or distance culling",
    "CYCLES_MATERIAL_PT_displacement": "no displacement",
    "CYCLES_MATERIAL_PT_volume": "no volumes",
    "CYCLES_MATERIAL_PT_settings": "pass index, MIS and transparent-shadow settings are not read",
    "CYCLES_MATERIAL_PT_settings_surface": "pass index, MIS and transparent-shadow settings are not read",
    "CYCLES_MATERIAL_PT_settings_volume": "no volumes",
    # Blender 4.x
    "CYCLES_RENDER_PT_sampling_lights": "4.x: no light tree and no light threshold (lights sampled by power)",
    "CYCLES_RENDER_PT_sampling_advanced_sample_subset": "4.x: one sampler (Sobol-Owen), no sample subsets",
    "CYCLES_RENDER_PT_performance_compositor": "4.x: the compositor's device and precision (Blender's own "
                                               "settings, shown in Cycles' performance panel only)",
    "CYCLES_RENDER_PT_performance_compositor_denoise_settings": "4.x: the compositor's denoise node settings",
    "OBJECT_PT_shading": "4.x: light linking, shadow linking and shadow terminator are not rendered",
    "OBJECT_PT_light_linking": "4.x: light linking is not rendered (every light lights every object)",
    "OBJECT_PT_shadow_linking": "4.x: shadow linking is not rendered (every object shadows every light)",
    "OBJECT_PT_shadow_terminator": "4.x: the Geometry Offset is read (one value for the scene, the largest, with "
                                   "a warning); the panel polls for Cycles and EEVEE only",
    "CYCLES_LIGHT_PT_settings": "4.x: per-light max bounces, MIS and shadow caustics switches are not read",
    # Blender 5.0
    "CYCLES_RENDER_PT_subdivision": "5.0: no adaptive subdivision (meshes render at their evaluated resolution)",
    "VIEWLAYER_PT_override": "5.0: view layer material and sample overrides are not honoured",
}


@pytest.fixture(scope="module")
def census():
    lib.ensure_addon()
    bpy.ops.wm.read_homefile(app_template="")  # the default cube, light and camera
    scene = bpy.context.scene
    try:
        return panel_census.census(scene, "CYCLES"), panel_census.census(scene, "STBVH")
    finally:
        scene.render.engine = "STBVH"


def test_every_cycles_panel_has_a_counterpart(census):
    cycles, ours = census
    missing = []
    for tab, names in cycles.items():
        for name in names:
            if name in ours[tab] or name in CYCLES_ONLY:
                continue
            twin = EQUIVALENT.get(name)
            if twin is None or twin not in ours[tab]:
                missing.append((tab, name, twin))
    print("panels per tab (STBVH):", {tab: len(v) for tab, v in ours.items()})
    assert not missing, missing


@pytest.mark.parametrize("tab,panel", [
    ("output", "RENDER_PT_format"), ("output", "RENDER_PT_frame_range"), ("output", "RENDER_PT_output"),
    ("output", "RENDER_PT_stamp"), ("output", "RENDER_PT_post_processing"),
    ("render", "RENDER_PT_color_management"), ("view_layer", "VIEWLAYER_PT_layer"),
    ("view_layer", "STBVH_VIEWLAYER_PT_passes"), ("world", "STBVH_WORLD_PT_surface"),
    ("material", "STBVH_MATERIAL_PT_context"), ("material", "STBVH_MATERIAL_PT_surface"),
    ("light data", "STBVH_LIGHT_PT_light"), ("light data", "STBVH_LIGHT_PT_nodes"),
    ("camera data", "DATA_PT_lens"), ("camera data", "STBVH_CAMERA_PT_dof"),
    ("object", "STBVH_OBJECT_PT_visibility"),
    *([("mesh data", "DATA_PT_normals")] if bpy.app.version < (4, 1, 0) else []),  # 4.1 removed auto smooth
    ("mesh data", "DATA_PT_uv_texture"), ("mesh data", "DATA_PT_shape_keys"),
])
def test_panel_shown(census, tab, panel):
    assert panel in census[1][tab], (tab, panel, census[1][tab])


def test_excluded_builtins_are_not_shown_and_cycles_sets_untouched(census):
    from stbvh_render.ui import builtin_panels
    ours = census[1]
    shown = {n for names in ours.values() for n in names}
    for name in builtin_panels.EXCLUDED:
        assert name not in shown, name
        panel = getattr(bpy.types, name, None)  # some exist in one Blender version only
        assert "STBVH" not in getattr(panel, "COMPAT_ENGINES", ()), name
    cycles_set = bpy.types.CYCLES_RENDER_PT_sampling.COMPAT_ENGINES
    assert "STBVH" not in cycles_set


def test_unregister_removes_the_engine_from_builtin_panels():
    mod = lib.ensure_addon()
    assert "STBVH" in bpy.types.RENDER_PT_format.COMPAT_ENGINES
    mod.unregister()
    try:
        assert "STBVH" not in bpy.types.RENDER_PT_format.COMPAT_ENGINES
        assert "STBVH" not in bpy.types.DATA_PT_lens.COMPAT_ENGINES
    finally:
        mod.register()
    assert "STBVH" in bpy.types.RENDER_PT_format.COMPAT_ENGINES
    assert bpy.types.STBVH_PT_render.COMPAT_ENGINES == {"STBVH"}


def test_shader_editor_flag():
    """The engine lets Blender's Shader Editor edit its node trees (the window test checks the editor)."""
    lib.ensure_addon()
    engine = next(c for c in bpy.types.RenderEngine.__subclasses__() if getattr(c, "bl_idname", "") == "STBVH")
    assert engine.bl_use_shading_nodes_custom is False
    assert engine.bl_use_preview is True  # material, world and light previews (test_previews_window.py)
