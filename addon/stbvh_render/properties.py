"""Scene, object and camera settings of the STBVH render engine.

Scene settings live on ``scene.stbvh`` and per-object motion settings on
``object.stbvh`` (the camera object uses the same group for its own steps).
Shutter length and position are Blender's own motion-blur settings, read in
``motion.shutter_from_scene``.
"""

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, IntProperty,
                       PointerProperty)

STEPS_MODES = [
    ("DEFAULT", "Scene Default", "Use the scene's default motion steps"),
    ("FIXED", "Fixed", "A fixed number of equidistant motion steps over the shutter"),
    ("AUTO", "Auto", "Sample a coarse probe of the dense samples, refined where needed; keep the fewest "
                     "equidistant steps whose piecewise-linear path stays within the tolerance"),
]

TOLERANCE_UNITS = [
    ("WORLD", "World", "Tolerance in scene units"),
    ("PIXELS", "Pixels", "Tolerance in pixels at the object's distance from the camera"),
]


class STBVHSceneSettings(bpy.types.PropertyGroup):
    """Render settings (Render properties → STBVH)."""

    samples: IntProperty(name="Samples", description="Samples per pixel; with adaptive sampling the most a pixel "
                                                     "gets (Max Samples). 128, not Cycles' 4096: STBVH at 4096 "
                                                     "and 0.01 took about 3x Cycles' time at its defaults "
                                                     "(native/bench/bench_adaptive_defaults.py)",
                         default=128, min=1, soft_max=4096)
    use_adaptive_sampling: BoolProperty(
        name="Use Adaptive Sampling", default=True,
        description="Automatically reduce the number of samples per pixel based on estimated noise level "
                    "(Cycles' adaptive sampling and default; final renders only for now)")
    adaptive_threshold: FloatProperty(
        name="Adaptive Sampling Threshold", default=0.01, min=0.0, max=1.0, soft_min=0.001, precision=4,
        description="Noise level step to stop sampling at, lower values reduce noise at the cost of render time. "
                    "Zero for automatic setting based on number of AA samples")
    adaptive_min_samples: IntProperty(
        name="Adaptive Min Samples", default=0, min=0, max=4096,
        description="Minimum AA samples for adaptive sampling, to discover noisy features before stopping "
                    "sampling. Zero for automatic setting based on noise threshold")
    time_limit: FloatProperty(
        name="Time Limit", default=0.0, min=0.0, step=100.0, unit="TIME_ABSOLUTE",
        description="Limit the render time (excluding synchronization time). Zero disables the limit")
    viewport_samples: IntProperty(
        name="Viewport Samples", default=1024, min=1, soft_max=16384,
        description="Samples per pixel of the Rendered viewport, refined progressively (Cycles' default: 1024)")
    use_preview_denoising: BoolProperty(
        name="Viewport Denoise", default=False,
        description="Denoise the Rendered viewport with OpenImageDenoise after the start sample, guided by the "
                    "albedo and normal of the first hits (Cycles' Viewport > Denoise, off by default in Cycles "
                    "3.4 and 4.5 alike)")
    preview_denoising_start_sample: IntProperty(
        name="Start Sample", default=1, min=1, soft_max=4096,
        description="The viewport is shown denoised from this sample on (Cycles' default: 1)")
    viewport_motion_blur: BoolProperty(
        name="Viewport Motion Blur", default=False,
        description="Preview the shutter in the Rendered viewport: every object sampled over the shutter as in "
                    "a final render (slower to restart after an edit); off shows the shutter centre, as Cycles' "
                    "viewport does")
    max_bounces: IntProperty(name="Max Bounces", description="Total maximum number of bounces (Cycles' default: "
                             "12); the per-type limits are Cycles' own settings",
                             default=12, min=0, soft_max=32)
    seed: IntProperty(name="Seed", description="Seed of the sample pattern", default=0, min=0)
    use_denoising: BoolProperty(
        name="Denoise", default=True,
        description="Denoise the final render with OpenImageDenoise, guided by the albedo and normal of the "
                    "first hits, as Cycles does")
    texture_differentials: BoolProperty(
        name="Texture Filtering", default=False,
        description="Image textures are filtered over each pixel's footprint (ray differentials pick the "
                    "MIP level): less texture noise at the same samples, at a cost per lookup; off (the "
                    "default) reads the finest level, as Cycles does")
    threads: IntProperty(name="Threads", description="Render and build threads (0 = all cores)",
                         default=0, min=0, soft_max=256)
    bvh_width: EnumProperty(name="BVH Width", description="Children per BVH node",
                            items=[("4", "4", "4-wide nodes (SSE)"), ("8", "8", "8-wide nodes (AVX2)")],
                            default="8")
    bvh_method: EnumProperty(
        name="BVH Method", description="Acceleration structure (the alternatives are for comparisons)",
        items=[("stbvh", "STBVH", "Spatial-temporal BVH with the motion-blur SAH"),
               ("per_segment", "Per Segment", "One linear-bounds BVH per global time segment"),
               ("brute", "Brute Force", "Test every primitive (reference only, slow)")],
        default="stbvh")
    default_steps: IntProperty(name="Default Steps",
                               description="Motion steps of objects set to Scene Default "
                                           "(1 = no motion blur for them)",
                               default=3, min=1, soft_max=257)
    instance_rigid: BoolProperty(name="Instance Rigid Objects",
                                 description="Rigid moving objects become instances of a static prototype whose "
                                             "transform steps are interpolated as Cycles does (slerped rotation); "
                                             "off: their vertices are baked at every step and interpolated "
                                             "linearly (the paper's model; for comparisons)",
                                 default=True)
    override_steps: IntProperty(name="Override Steps",
                                description="If above 0, every moving object and the camera use this "
                                            "many steps (for comparisons, e.g. 2 = linear blur)",
                                default=0, min=0, soft_max=257)
    rolling_shutter_type: EnumProperty(
        name="Rolling Shutter", description="Rolling shutter effect (used when the Cycles add-on, whose "
                                            "setting is shared, is not enabled)",
        items=[("NONE", "None", "No rolling shutter"),
               ("TOP", "Top-Bottom", "Rows are read out from the top to the bottom")],
        default="NONE")
    rolling_shutter_duration: FloatProperty(
        name="Rolling Shutter Duration", description="Scanline shutter time relative to the frame's "
                                                     "readout (0 = all rows at once, 1 = one scanline at a time)",
        default=0.1, min=0.0, max=1.0)
    memory_limit: IntProperty(name="Memory Limit",
                              description="Refuse a render whose estimated memory (scene, BVH build, film) exceeds this "
                                          "share of the machine's memory, with a report (0 = no limit)",
                              default=50, min=0, max=100, subtype="PERCENTAGE")
    use_stats_steps: BoolProperty(name="Report Steps",
                                  description="Report the chosen steps per object in the info line",
                                  default=True)


class STBVHObjectSettings(bpy.types.PropertyGroup):
    """Per-object motion settings (Object properties → STBVH Motion)."""

    use_motion_blur: BoolProperty(name="Motion Blur", description="Sample this object's motion",
                                  default=True)
    steps_mode: EnumProperty(name="Steps", items=STEPS_MODES, default="DEFAULT")
    steps: IntProperty(name="Steps", description="Equidistant motion steps over the shutter "
                                                 "(2 = linear, more for curved motion)",
                       default=3, min=1, soft_max=257)
    auto_tolerance: FloatProperty(name="Tolerance",
                                  description="Largest allowed distance between the piecewise-linear "
                                              "path and the true path at the sampled times (a probe of "
                                              "the dense samples, refined up to all of them where needed)",
                                  default=0.01, min=1e-6, soft_max=10.0, precision=4)
    auto_tolerance_unit: EnumProperty(name="Unit", items=TOLERANCE_UNITS, default="WORLD")
    auto_max_steps: IntProperty(name="Dense Samples",
                                description="The finest grid over the shutter that Auto samples (it starts "
                                            "from a coarse probe of it; the upper bound of the chosen steps)",
                                default=49, min=2, soft_max=257)
    use_deform_blur: BoolProperty(name="Deformation Blur",
                                  description="Sample the mesh itself at every step (armatures, "
                                              "modifiers, shape keys), not only the transform",
                                  default=True)


classes = (STBVHSceneSettings, STBVHObjectSettings)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.stbvh = PointerProperty(type=STBVHSceneSettings)
    bpy.types.Object.stbvh = PointerProperty(type=STBVHObjectSettings)


def unregister():
    del bpy.types.Object.stbvh
    del bpy.types.Scene.stbvh
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
