"""The STBVH engine's own panels: its settings, and the panels Cycles draws itself (light, world and
material surface, camera depth of field, passes, ray visibility), which Blender's built-in set lacks.

Blender's built-in panels (Output, View Layer, Object, mesh data, ...) are enabled for STBVH by
``builtin_panels``. Never added to Cycles' shared COMPAT_ENGINES set.
"""

import bpy

from .. import compat
from ..motion import sampler as motion_sampler
from ..motion import times as motion_times


class STBVHPanel:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    COMPAT_ENGINES = {"STBVH"}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


def _poll(cls, context):
    """STBVHPanel's poll from a subclass's own poll."""
    return STBVHPanel.poll.__func__(cls, context)


def panel_node_draw(layout, id_data, output_type, input_name):
    """Draw the node tree behind `input_name` of the active output node, as Cycles' panel_node_draw.

    Returns False (and offers the Use Nodes switch) when the datablock does not use nodes.
    """
    if not id_data.use_nodes:
        layout.prop(id_data, "use_nodes", icon="NODETREE")
        return False
    ntree = id_data.node_tree
    node = ntree.get_output_node("CYCLES")
    if node is None:
        layout.label(text="No output node")
        return True
    sock = node.inputs.get(input_name)
    if sock is None:
        layout.label(text="Incompatible output node")
    else:
        layout.template_node_view(ntree, node, sock)
    return True


# ---------------------------------------------------------------------------
# Render tab
# ---------------------------------------------------------------------------

class STBVH_PT_render(STBVHPanel, bpy.types.Panel):
    bl_label = "STBVH"
    bl_context = "render"
    bl_order = -10  # above Blender's built-in render panels (Simplify, Colour Management, ...)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        s = context.scene.stbvh
        col = layout.column()
        col.prop(s, "use_denoising")
        col.prop(s, "viewport_samples")
        col.prop(s, "use_preview_denoising")
        sub = col.column()
        sub.active = s.use_preview_denoising
        sub.prop(s, "preview_denoising_start_sample")
        col.prop(s, "seed")
        col.prop(s, "texture_differentials")
        col.prop(s, "threads")
        col.separator()
        col.prop(s, "bvh_method")
        col.prop(s, "bvh_width")
        col.prop(s, "memory_limit")


class STBVH_PT_sampling(STBVHPanel, bpy.types.Panel):
    """Cycles' Sampling > Render: Noise Threshold with its switch in the heading row, then Max Samples and
    Min Samples (Samples when adaptive sampling is off) and Time Limit, as CYCLES_RENDER_PT_sampling_render
    draws them."""

    bl_label = "Sampling"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_render"
    bl_order = -1  # first under STBVH, as Cycles' Sampling panel is first

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.stbvh
        heading = layout.column(align=True, heading="Noise Threshold")
        row = heading.row(align=True)
        row.prop(s, "use_adaptive_sampling", text="")
        sub = row.row()
        sub.active = s.use_adaptive_sampling
        sub.prop(s, "adaptive_threshold", text="")
        col = layout.column(align=True)
        if s.use_adaptive_sampling:
            col.prop(s, "samples", text="Max Samples")
            col.prop(s, "adaptive_min_samples", text="Min Samples")
        else:
            col.prop(s, "samples", text="Samples")
        col.prop(s, "time_limit")


def _cycles_settings(scene, prop):
    """The scene's Cycles settings when the Cycles add-on is enabled (they have `prop`), else None."""
    cy = getattr(scene, "cycles", None)
    return cy if cy is not None and hasattr(cy, prop) else None


class STBVH_PT_max_bounces(STBVHPanel, bpy.types.Panel):
    """Cycles' Light Paths > Max Bounces: the total is STBVH's own, the per-type limits are Cycles' settings
    (sync.scene.BOUNCE_LIMITS; no Volume: STBVH renders no volumes)."""

    bl_label = "Max Bounces"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        scene = context.scene
        col = layout.column(align=True)
        col.prop(scene.stbvh, "max_bounces", text="Total")
        cy = _cycles_settings(scene, "diffuse_bounces")
        if cy is None:
            layout.label(text="Diffuse 4, Glossy 4, Transmission 12, Transparent 8 (enable Cycles to edit)")
            return
        col = layout.column(align=True)
        col.prop(cy, "diffuse_bounces", text="Diffuse")
        col.prop(cy, "glossy_bounces", text="Glossy")
        col.prop(cy, "transmission_bounces", text="Transmission")
        col = layout.column(align=True)
        col.prop(cy, "transparent_max_bounces", text="Transparent")


class STBVH_PT_clamping(STBVHPanel, bpy.types.Panel):
    """Cycles' Light Paths > Clamping: Cycles' own settings (sync.scene.LIGHT_PATHS)."""

    bl_label = "Clamping"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        cy = _cycles_settings(context.scene, "sample_clamp_indirect")
        if cy is None:
            layout.label(text="Direct Light 0 (off), Indirect Light 10 (enable Cycles to edit)")
            return
        col = layout.column(align=True)
        col.prop(cy, "sample_clamp_direct", text="Direct Light")
        col.prop(cy, "sample_clamp_indirect", text="Indirect Light")


class STBVH_PT_caustics(STBVHPanel, bpy.types.Panel):
    """Cycles' Light Paths > Caustics (Filter Glossy, Reflective, Refractive) and its Light Threshold: Cycles'
    own settings (sync.scene.LIGHT_PATHS)."""

    bl_label = "Caustics"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        cy = _cycles_settings(context.scene, "blur_glossy")
        if cy is None:
            layout.label(text="Filter Glossy 1, Reflective and Refractive on (enable Cycles to edit)")
            return
        col = layout.column()
        col.prop(cy, "blur_glossy", text="Filter Glossy")
        col = layout.column(heading="Caustics", align=True)
        col.prop(cy, "caustics_reflective", text="Reflective")
        col.prop(cy, "caustics_refractive", text="Refractive")
        col = layout.column()
        col.prop(cy, "light_sampling_threshold", text="Light Threshold")
        if cy.light_sampling_threshold > 0.0 and compat.light_sampling_threshold(cy) == 0.0:
            col.label(text="Off while Cycles' Light Tree is on (as in Cycles)")


class STBVH_PT_motion_blur(STBVHPanel, bpy.types.Panel):
    bl_label = "Motion Blur"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_render"

    def draw_header(self, context):
        self.layout.prop(context.scene.render, "use_motion_blur", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        scene = context.scene
        rd = scene.render
        col = layout.column()
        col.active = rd.use_motion_blur
        position = compat.shutter_position_owner(scene)  # render (4.x) or scene.cycles (3.4)
        if position is not None:
            col.prop(position, "motion_blur_position", text="Position")
        col.prop(rd, "motion_blur_shutter")
        col.prop(scene.stbvh, "default_steps")
        col.prop(scene.stbvh, "override_steps")
        col.prop(scene.stbvh, "instance_rigid")
        col.prop(scene.stbvh, "viewport_motion_blur")
        sh = motion_times.shutter_from_scene(scene)
        col.label(text="Shutter: frames %.3f to %.3f" % (sh.frame_of(0.0), sh.frame_of(1.0)))


class STBVH_PT_motion_blur_curve(STBVHPanel, bpy.types.Panel):
    bl_label = "Shutter Curve"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_motion_blur"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        rd = context.scene.render
        layout.active = rd.use_motion_blur
        layout.template_curve_mapping(rd, "motion_blur_shutter_curve")
        row = layout.row(align=True)
        row.operator("render.shutter_curve_preset", icon="SMOOTHCURVE", text="").shape = "SMOOTH"
        row.operator("render.shutter_curve_preset", icon="SPHERECURVE", text="").shape = "ROUND"
        row.operator("render.shutter_curve_preset", icon="ROOTCURVE", text="").shape = "ROOT"
        row.operator("render.shutter_curve_preset", icon="SHARPCURVE", text="").shape = "SHARP"
        row.operator("render.shutter_curve_preset", icon="LINCURVE", text="").shape = "LINE"
        row.operator("render.shutter_curve_preset", icon="NOCURVE", text="").shape = "MAX"


class STBVH_PT_rolling_shutter(STBVHPanel, bpy.types.Panel):
    bl_label = "Rolling Shutter"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_motion_blur"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        owner = motion_times.rolling_shutter_owner(context.scene)
        col = layout.column()
        col.active = context.scene.render.use_motion_blur
        col.prop(owner, "rolling_shutter_type", text="Type")
        sub = col.column()
        sub.active = owner.rolling_shutter_type != "NONE"
        sub.prop(owner, "rolling_shutter_duration")


class STBVH_PT_film(STBVHPanel, bpy.types.Panel):
    bl_label = "Film"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        rd = context.scene.render
        col = layout.column()
        col.prop(rd, "filter_size", text="Pixel Filter")
        col.prop(rd, "film_transparent", text="Transparent")


class STBVH_PT_dump(STBVHPanel, bpy.types.Panel):
    bl_label = "Scene Dump"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        self.layout.operator("stbvh.dump_scene", icon="EXPORT")


# ---------------------------------------------------------------------------
# View layer tab
# ---------------------------------------------------------------------------

class STBVH_VIEWLAYER_PT_passes(STBVHPanel, bpy.types.Panel):
    bl_label = "Passes"
    bl_context = "view_layer"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        vl = context.view_layer
        col = layout.column(heading="Data")
        col.prop(vl, "use_pass_combined")
        col.prop(vl, "use_pass_z")
        col.prop(vl, "use_pass_normal")
        if hasattr(vl, "cycles"):  # Cycles' own switch for its Denoising Albedo and Normal passes
            col.prop(vl.cycles, "denoising_store_passes", text="Denoising Data")
            col = layout.column(heading="Debug", align=True)  # Cycles' samples per pixel / max samples
            col.prop(vl.cycles, "pass_debug_sample_count", text="Sample Count")


# ---------------------------------------------------------------------------
# World, material and light tabs
# ---------------------------------------------------------------------------

class STBVH_WORLD_PT_surface(STBVHPanel, bpy.types.Panel):
    bl_label = "Surface"
    bl_context = "world"

    @classmethod
    def poll(cls, context):
        return context.world is not None and _poll(cls, context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        world = context.world
        if not panel_node_draw(layout, world, "OUTPUT_WORLD", "Surface"):
            layout.prop(world, "color")


class _PreviewPanel(STBVHPanel):
    """A preview of the context's datablock, rendered by STBVH (as Cycles' preview panels)."""

    bl_label = "Preview"
    bl_options = {"DEFAULT_CLOSED"}

    @staticmethod
    def datablock(context):
        raise NotImplementedError

    @classmethod
    def poll(cls, context):
        return cls.datablock(context) is not None and _poll(cls, context)

    def draw(self, context):
        self.layout.template_preview(self.datablock(context))


class STBVH_WORLD_PT_preview(_PreviewPanel, bpy.types.Panel):
    """The world preview (Cycles' CYCLES_WORLD_PT_preview)."""

    bl_context = "world"

    @staticmethod
    def datablock(context):
        return context.world


class STBVH_MATERIAL_PT_preview(_PreviewPanel, bpy.types.Panel):
    """The material preview (Cycles' CYCLES_MATERIAL_PT_preview); none for grease pencil materials."""

    bl_context = "material"

    @staticmethod
    def datablock(context):
        mat = context.material
        return None if mat is None or mat.grease_pencil else mat


class STBVH_LIGHT_PT_preview(_PreviewPanel, bpy.types.Panel):
    """The light preview (Cycles' CYCLES_LIGHT_PT_preview)."""

    bl_context = "data"

    @staticmethod
    def datablock(context):
        return context.light


class STBVH_MATERIAL_PT_context(STBVHPanel, bpy.types.Panel):
    """Material slots and the active material (Cycles' CYCLES_PT_context_material)."""

    bl_label = ""
    bl_context = "material"
    bl_options = {"HIDE_HEADER"}

    @classmethod
    def poll(cls, context):
        ob = context.active_object
        if ob is not None and ob.type == "GPENCIL":
            return False
        return (context.material or context.object) and _poll(cls, context)

    def draw(self, context):
        layout = self.layout
        mat = context.material
        ob = context.object
        slot = context.material_slot
        if ob:
            sortable = len(ob.material_slots) > 1
            row = layout.row()
            row.template_list("MATERIAL_UL_matslots", "", ob, "material_slots", ob,
                              "active_material_index", rows=4 if sortable else 3)
            col = row.column(align=True)
            col.operator("object.material_slot_add", icon="ADD", text="")
            col.operator("object.material_slot_remove", icon="REMOVE", text="")
            col.separator()
            col.menu("MATERIAL_MT_context_menu", icon="DOWNARROW_HLT", text="")
            if sortable:
                col.separator()
                col.operator("object.material_slot_move", icon="TRIA_UP", text="").direction = "UP"
                col.operator("object.material_slot_move", icon="TRIA_DOWN", text="").direction = "DOWN"
            if ob.mode == "EDIT":
                row = layout.row(align=True)
                row.operator("object.material_slot_assign", text="Assign")
                row.operator("object.material_slot_select", text="Select")
                row.operator("object.material_slot_deselect", text="Deselect")
            row = layout.row()
            row.template_ID(ob, "active_material", new="material.new")
            if slot:
                icon = "MESH_DATA" if slot.link == "DATA" else "OBJECT_DATA"
                row.prop(slot, "link", text="", icon=icon, icon_only=True)
        elif mat:
            layout.template_ID(context.space_data, "pin_id")


class STBVH_MATERIAL_PT_surface(STBVHPanel, bpy.types.Panel):
    bl_label = "Surface"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        mat = context.material
        return mat is not None and not mat.grease_pencil and _poll(cls, context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        mat = context.material
        if not panel_node_draw(layout, mat, "OUTPUT_MATERIAL", "Surface"):
            layout.prop(mat, "diffuse_color")


class STBVH_LIGHT_PT_light(STBVHPanel, bpy.types.Panel):
    bl_label = "Light"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return context.light is not None and _poll(cls, context)

    def draw(self, context):
        layout = self.layout
        light = context.light
        layout.row().prop(light, "type", expand=True)
        layout.use_property_split = True
        col = layout.column()
        col.prop(light, "color")
        col.prop(light, "energy")
        col.separator()
        if light.type in {"POINT", "SPOT"}:
            col.prop(light, "shadow_soft_size", text="Radius")
        elif light.type == "SUN":
            col.prop(light, "angle")
        elif light.type == "AREA":
            col.prop(light, "shape", text="Shape")
            sub = col.column(align=True)
            if light.shape in {"SQUARE", "DISK"}:
                sub.prop(light, "size")
            else:
                sub.prop(light, "size", text="Size X")
                sub.prop(light, "size_y", text="Y")
            cycles = getattr(light, "cycles", None)
            if cycles is not None and hasattr(cycles, "is_portal"):
                col.prop(cycles, "is_portal", text="Portal")


class STBVH_LIGHT_PT_beam_shape(STBVHPanel, bpy.types.Panel):
    bl_label = "Beam Shape"
    bl_context = "data"
    bl_parent_id = "STBVH_LIGHT_PT_light"

    @classmethod
    def poll(cls, context):
        return context.light is not None and context.light.type in {"SPOT", "AREA"} and _poll(cls, context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        light = context.light
        col = layout.column()
        if light.type == "SPOT":
            col.prop(light, "spot_size", text="Spot Size")
            col.prop(light, "spot_blend", text="Blend", slider=True)
            col.prop(light, "show_cone")
        else:
            col.prop(light, "spread", text="Spread")


class STBVH_LIGHT_PT_nodes(STBVHPanel, bpy.types.Panel):
    bl_label = "Nodes"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return context.light is not None and _poll(cls, context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        panel_node_draw(layout, context.light, "OUTPUT_LIGHT", "Surface")


# ---------------------------------------------------------------------------
# Camera and object tabs
# ---------------------------------------------------------------------------

class STBVH_CAMERA_PT_dof(STBVHPanel, bpy.types.Panel):
    bl_label = "Depth of Field"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return context.camera is not None and _poll(cls, context)

    def draw_header(self, context):
        self.layout.prop(context.camera.dof, "use_dof", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        dof = context.camera.dof
        layout.active = dof.use_dof
        col = layout.column()
        col.prop(dof, "focus_object", text="Focus Object")
        if dof.focus_object and dof.focus_object.type == "ARMATURE":
            col.prop_search(dof, "focus_subtarget", dof.focus_object.data, "bones", text="Focus Bone")
        sub = col.row()
        sub.active = dof.focus_object is None
        sub.prop(dof, "focus_distance", text="Distance")


class STBVH_CAMERA_PT_dof_aperture(STBVHPanel, bpy.types.Panel):
    bl_label = "Aperture"
    bl_context = "data"
    bl_parent_id = "STBVH_CAMERA_PT_dof"

    @classmethod
    def poll(cls, context):
        return context.camera is not None and _poll(cls, context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        dof = context.camera.dof
        layout.active = dof.use_dof
        col = layout.column()
        col.prop(dof, "aperture_fstop")
        col.prop(dof, "aperture_blades")
        col.prop(dof, "aperture_rotation")
        col.prop(dof, "aperture_ratio")


class STBVH_OBJECT_PT_visibility(STBVHPanel, bpy.types.Panel):
    bl_label = "Visibility"
    bl_context = "object"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return context.object is not None and _poll(cls, context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        ob = context.object
        layout.prop(ob, "hide_select", text="Selectable", invert_checkbox=True, toggle=False)
        col = layout.column(heading="Show In")
        col.prop(ob, "hide_viewport", text="Viewports", invert_checkbox=True, toggle=False)
        col.prop(ob, "hide_render", text="Renders", invert_checkbox=True, toggle=False)
        if ob.instance_type != "NONE" or len(getattr(ob, "particle_systems", ())):
            col = layout.column(heading="Instancer")
            col.prop(ob, "show_instancer_for_render", text="Render")
        if ob.type in motion_sampler.GEOMETRY_TYPES:
            col = layout.column(heading="Ray Visibility")
            col.prop(ob, "visible_camera", text="Camera")
            col.prop(ob, "visible_shadow", text="Shadow")


class STBVH_PT_object_motion(STBVHPanel, bpy.types.Panel):
    bl_label = "STBVH Motion Blur"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        ob = context.object
        return (_poll(cls, context) and ob is not None
                and ob.type in (motion_sampler.GEOMETRY_TYPES | {"CAMERA", "EMPTY"}))

    def draw_header(self, context):
        self.layout.prop(context.object.stbvh, "use_motion_blur", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        ob = context.object
        s = ob.stbvh
        col = layout.column()
        col.active = s.use_motion_blur and context.scene.render.use_motion_blur
        col.prop(s, "steps_mode")
        if s.steps_mode == "FIXED":
            col.prop(s, "steps")
        elif s.steps_mode == "AUTO":
            col.prop(s, "auto_tolerance")
            col.prop(s, "auto_tolerance_unit")
            col.prop(s, "auto_max_steps")
        else:
            col.label(text="Scene default: %d steps" % context.scene.stbvh.default_steps)
        if ob.type != "CAMERA":
            col.prop(s, "use_deform_blur")


classes = (STBVH_PT_render, STBVH_PT_sampling, STBVH_PT_max_bounces, STBVH_PT_clamping, STBVH_PT_caustics, STBVH_PT_motion_blur, STBVH_PT_motion_blur_curve, STBVH_PT_rolling_shutter, STBVH_PT_film, STBVH_PT_dump,
           STBVH_VIEWLAYER_PT_passes, STBVH_WORLD_PT_preview, STBVH_WORLD_PT_surface, STBVH_MATERIAL_PT_context,
           STBVH_MATERIAL_PT_preview, STBVH_MATERIAL_PT_surface, STBVH_LIGHT_PT_preview, STBVH_LIGHT_PT_light, STBVH_LIGHT_PT_beam_shape, STBVH_LIGHT_PT_nodes,
           STBVH_CAMERA_PT_dof, STBVH_CAMERA_PT_dof_aperture, STBVH_OBJECT_PT_visibility,
           STBVH_PT_object_motion)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
