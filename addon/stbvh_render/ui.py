"""Panels of the STBVH engine: its own, never added to Cycles' shared COMPAT_ENGINES set."""

import bpy

from . import motion


class STBVHPanel:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    COMPAT_ENGINES = {"STBVH"}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class STBVH_PT_render(STBVHPanel, bpy.types.Panel):
    bl_label = "STBVH"
    bl_context = "render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        s = context.scene.stbvh
        col = layout.column()
        col.prop(s, "samples")
        col.prop(s, "max_bounces")
        col.prop(s, "seed")
        col.prop(s, "threads")
        col.separator()
        col.prop(s, "bvh_method")
        col.prop(s, "bvh_width")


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
        # the shutter position lives on render (4.x) or scene.cycles (3.4)
        if hasattr(rd, "motion_blur_position"):
            col.prop(rd, "motion_blur_position", text="Position")
        elif hasattr(scene, "cycles") and hasattr(scene.cycles, "motion_blur_position"):
            col.prop(scene.cycles, "motion_blur_position", text="Position")
        col.prop(rd, "motion_blur_shutter")
        col.prop(scene.stbvh, "default_steps")
        col.prop(scene.stbvh, "override_steps")
        sh = motion.shutter_from_scene(scene)
        col.label(text="Shutter: frames %.3f to %.3f" % (sh.frame_of(0.0), sh.frame_of(1.0)))


class STBVH_PT_object_motion(STBVHPanel, bpy.types.Panel):
    bl_label = "STBVH Motion Blur"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        ob = context.object
        return (STBVHPanel.poll.__func__(cls, context) and ob is not None
                and ob.type in (motion.GEOMETRY_TYPES | {"CAMERA", "EMPTY"}))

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


class STBVH_PT_dump(STBVHPanel, bpy.types.Panel):
    bl_label = "Scene Dump"
    bl_context = "render"
    bl_parent_id = "STBVH_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        self.layout.operator("stbvh.dump_scene", icon="EXPORT")


classes = (STBVH_PT_render, STBVH_PT_motion_blur, STBVH_PT_object_motion, STBVH_PT_dump)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
