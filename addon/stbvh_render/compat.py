"""Every difference between the Blender versions the add-on runs in, one named function each.

The add-on runs in Blender 3.4 (Debian 12) and in 4.x/5.x (blender.org builds, the ``bpy`` module). Where
the two differ (an attribute renamed, moved or removed, a method gone, a socket renamed, an engine id), the
difference is answered here, by a function that says in its docstring which versions differ. Nothing else
in the add-on branches on the Blender version or probes for a versioned attribute:
``tests/python/test_addon_layout.py`` fails if it does.

The functions probe for the attribute rather than compare version numbers where the attribute itself is
the difference (a build between the versions named has one or the other). This module imports nothing of
the add-on.
"""

try:
    import bpy
except ImportError:  # outside Blender (the pure-Python tests read this module's source only)
    bpy = None

# ---------------------------------------------------------------------------
# Versions
# ---------------------------------------------------------------------------


def blender_version():
    """(major, minor, patch) of the running Blender; (0, 0, 0) outside Blender."""
    if bpy is None:
        return (0, 0, 0)
    return tuple(bpy.app.version)


def is_principled_v2():
    """Whether Principled BSDF is version 2 (Blender 4.0+: Subsurface Weight, Coat, Sheen Weight, Specular IOR
    Level, Emission Color, thin film in 4.2) rather than version 1 (3.x: Subsurface, Clearcoat, Sheen,
    Specular, Emission)."""
    return blender_version() >= (4, 0, 0)


# ---------------------------------------------------------------------------
# Meshes
# ---------------------------------------------------------------------------


def to_mesh(ob, depsgraph):
    """The evaluated mesh of an object: ``to_mesh(preserve_all_data_layers=, depsgraph=)`` since 2.90; 2.8x's
    ``to_mesh()`` took no arguments."""
    try:
        return ob.to_mesh(preserve_all_data_layers=False, depsgraph=depsgraph)
    except TypeError:  # older signature
        return ob.to_mesh()


def ensure_loop_triangles(mesh):
    """Make ``mesh.loop_triangles`` valid: 3.x needs ``calc_loop_triangles()``; 4.x computes them lazily and
    keeps the method as a no-op (a build without it needs nothing)."""
    if hasattr(mesh, "calc_loop_triangles"):
        mesh.calc_loop_triangles()


def vertex_positions(mesh, out):
    """Fill ``out`` (float32 [vertices * 3]) with the mesh's vertex positions. 3.5+ keep them in the built-in
    "position" point attribute, whose ``foreach_get`` is a raw copy (4.5: 0.04 ms for 16k vertices, where
    ``vertices``' "co" goes through a getter per vertex, 1.5 ms; the same bytes); 3.4 has ``MVert.co``, copied raw
    by ``vertices.foreach_get("co")`` (and no built-in "position": an attribute of that name would be the user's)."""
    if blender_version() >= (3, 5, 0):
        attr = mesh.attributes.get("position")
        if attr is not None and attr.domain == "POINT" and attr.data_type == "FLOAT_VECTOR":
            attr.data.foreach_get("vector", out)
            return
    mesh.vertices.foreach_get("co", out)


def face_material_indices(mesh):
    """int32 [faces]: each face's material slot index from the built-in "material_index" face attribute (3.4+
    store it so; no attribute means slot 0 everywhere, as Blender reads it), copied raw; None before 3.4
    (``MPoly.mat_nr``) or for an attribute of another domain or type: the caller then reads
    ``loop_triangles``' "material_index" (a getter per triangle: 3-8 ms for 28k triangles)."""
    import numpy as np
    if blender_version() < (3, 4, 0):
        return None
    n = len(mesh.polygons)
    attr = mesh.attributes.get("material_index")
    if attr is None:
        return np.zeros(n, dtype=np.int32)
    if attr.domain != "FACE" or attr.data_type != "INT":
        return None
    out = np.empty(n, dtype=np.int32)
    attr.data.foreach_get("value", out)
    return out


def has_custom_normals(mesh):
    """Whether a mesh has custom split normals (both versions; the attribute is absent before 2.8x)."""
    return bool(getattr(mesh, "has_custom_normals", False))


def corner_normals(mesh, out):
    """Fill ``out`` (float32 [loops * 3]) with the mesh's object-space normal per face corner (loop).

    Blender 4.1+ has ``mesh.corner_normals`` (sharp edges, smooth-by-angle modifiers and custom normals
    honoured); 3.4-4.0 compute them with ``calc_normals_split()`` into ``loops[].normal``, which honours
    ``use_auto_smooth`` (removed in 4.1) and custom normals."""
    if hasattr(mesh, "corner_normals"):
        mesh.corner_normals.foreach_get("vector", out)
    else:
        mesh.calc_normals_split()
        mesh.loops.foreach_get("normal", out)


def set_auto_smooth(mesh, enabled, angle=None):
    """Set a mesh's smooth-by-angle: ``use_auto_smooth``/``auto_smooth_angle`` in 3.x-4.0; 4.1 removed them
    (smooth by angle became a modifier and sharp edges decide), where this returns False and changes
    nothing. True where the setting was made."""
    if not hasattr(mesh, "use_auto_smooth"):
        return False
    mesh.use_auto_smooth = bool(enabled)
    if angle is not None:
        mesh.auto_smooth_angle = float(angle)
    return True


def texture_space(mesh):
    """(location, size) of a mesh's texture space (Generated coordinates), or None where the datablock has
    none. ``texspace_location``/``texspace_size`` exist on meshes in 3.4 and 4.x alike (curves and metaballs
    evaluate to meshes that carry them too)."""
    if not hasattr(mesh, "texspace_location"):
        return None
    return tuple(mesh.texspace_location), tuple(mesh.texspace_size)


def color_layers(mesh):
    """The colour layers of a mesh as ([(name, domain, data)], render layer name or None).

    3.2+ (and 4.x) have ``color_attributes`` (POINT or CORNER domain, ``render_color_index``); before 3.2
    there were only ``vertex_colors`` (corner domain, ``active_render``), which 4.x keeps as a deprecated
    alias and which is not read where ``color_attributes`` exists."""
    attrs = getattr(mesh, "color_attributes", None)
    if attrs is not None:
        layers = [(a.name, a.domain, a.data) for a in attrs]
        idx = getattr(attrs, "render_color_index", -1)
        render = attrs[idx].name if 0 <= idx < len(attrs) else None
        return layers, render
    layers, render = [], None
    for layer in getattr(mesh, "vertex_colors", None) or ():
        layers.append((layer.name, "CORNER", layer.data))
        if layer.active_render:
            render = layer.name
    return layers, render


# ---------------------------------------------------------------------------
# Scene, view layer, camera, lights
# ---------------------------------------------------------------------------


def shutter_position_owner(scene):
    """The datablock holding the motion blur shutter position (START/CENTER/END), or None: ``scene.render``
    in 4.x (``motion_blur_position``), ``scene.cycles`` in 3.4 (where it needs the Cycles add-on)."""
    if hasattr(scene.render, "motion_blur_position"):
        return scene.render
    cycles = getattr(scene, "cycles", None)
    if cycles is not None and hasattr(cycles, "motion_blur_position"):
        return cycles
    return None


def shutter_position(scene):
    """The shutter position START/CENTER/END (CENTER where the setting does not exist); see
    :func:`shutter_position_owner` for where 3.4 and 4.x keep it."""
    owner = shutter_position_owner(scene)
    pos = getattr(owner, "motion_blur_position", None) if owner is not None else None
    return pos or "CENTER"


def view_layer_motion_blur(view_layer):
    """The view layer's own motion blur switch (``ViewLayer.use_motion_blur``, 2.9x+ including 3.4 and 4.x);
    True where a build has none."""
    if view_layer is None or not hasattr(view_layer, "use_motion_blur"):
        return True
    return bool(view_layer.use_motion_blur)


def focus_subtarget(dof):
    """The bone the depth of field focuses on (``CameraDOFSettings.focus_subtarget``, 3.x and 4.x); '' where
    the setting does not exist (builds before it)."""
    return getattr(dof, "focus_subtarget", "")


def object_ray_visibility(ob, name):
    """One ray-visibility flag of an object (``visible_camera``, ``visible_shadow``, ``visible_diffuse``,
    ``visible_glossy``, ``visible_transmission``: 3.0+, on the object in 3.4 and 4.x; before 3.0 they were
    Cycles' ``ob.cycles_visibility``): True where the object has no such flag."""
    return bool(getattr(ob, name, True))


def light_visible_camera(ob):
    """Whether a light object is seen by camera rays (``Object.visible_camera``, 3.0+); False where the flag
    does not exist."""
    return bool(getattr(ob, "visible_camera", False))


def light_spread(la, default):
    """The spread angle of an area light (``Light.spread``: 3.0+, 3.4 and 4.x); ``default`` where the light
    has none."""
    return float(getattr(la, "spread", default))


def light_exposure(la):
    """The light's exposure in stops (``Light.exposure``, 4.2+, multiplies the power by 2^exposure as Cycles 4.x
    does); 0 in 3.4, which has no such setting."""
    return float(getattr(la, "exposure", 0.0))


def light_normalize(la):
    """Whether a light's power is normalised by its size (``Light.normalize``, 4.2+; False makes a larger
    light emit more); 3.4 always normalises (True)."""
    return bool(getattr(la, "normalize", True))


def light_convention():
    """The light model of the running Blender's Cycles, as STBVH's light dicts name it: ``"cycles-3.4"``
    for Blender 3.x (spot x cos, area radiance P/(4A), the sun a disk of tan(angle/2)), ``"cycles-4"``
    for 4.0+ (spot without the cos, area P/(piA), the sun a cone normalised to its strength, sphere
    point lights); stbvh/rendering.py's docstring has the formulas."""
    return "cycles-4" if blender_version() >= (4, 0, 0) else "cycles-3.4"


def light_is_sphere(la):
    """Whether a point/spot light is a sphere (Cycles 4.x ``is_sphere``: ``Light.use_soft_falloff`` off,
    4.0+); False in 3.4, which has only the disk that faces the shading point."""
    return la.type in ("POINT", "SPOT") and not bool(getattr(la, "use_soft_falloff", True))


def light_temperature_color(la):
    """The light's blackbody tint (``Light.use_temperature`` and ``temperature_color``, 4.5+; Cycles
    multiplies the colour by it); (1, 1, 1) where it is off or does not exist."""
    if not bool(getattr(la, "use_temperature", False)):
        return (1.0, 1.0, 1.0)
    return tuple(float(c) for c in la.temperature_color)[:3]


# ---------------------------------------------------------------------------
# Node trees
# ---------------------------------------------------------------------------


def link_is_muted(link):
    """Whether a node link is muted (``NodeLink.is_muted``, 3.x and 4.x); False where links cannot be muted."""
    return bool(getattr(link, "is_muted", False))


def color_node_mode(node):
    """The colour model of a Separate/Combine node: 3.3+'s ``SEPARATE_COLOR``/``COMBINE_COLOR`` have a ``mode``
    (RGB, HSV, HSL); 3.x's legacy ``SEPRGB``/``COMBRGB`` (removed from the Add menu in 3.3) and the XYZ nodes
    have none and are RGB."""
    return getattr(node, "mode", "RGB")


def mix_factor_mode(node):
    """The factor mode of a Mix node (``ShaderNodeMix``, 3.4+, type ``MIX``; UNIFORM or NON_UNIFORM for
    vectors); the legacy ``MIX_RGB`` node has none (UNIFORM)."""
    return getattr(node, "factor_mode", "UNIFORM")


def tilts_diffuse_normals():
    """Whether Cycles tilts the shading normal of diffuse closures where the view's mirror direction would
    go below the surface: 3.x applies ``ensure_valid_reflection`` to every closure's normal (bumped, normal
    mapped or smooth); 4.0+ only to specular ones (``maybe_ensure_valid_specular_reflection`` in
    ``svm/closure.h``; diffuse keeps ``N``)."""
    return blender_version() < (4, 0, 0)


def light_sampling_threshold(cy):
    """Cycles' effective Light Threshold of the scene's Cycles settings ``cy``: 3.4 uses
    ``light_sampling_threshold`` as it is; 3.5+ (the light tree) ignores it while ``use_light_tree`` is on (its
    default) and otherwise compares against the exposed image (threshold / ``film_exposure``;
    ``scene/integrator.cpp`` ``light_inv_rr_threshold``). Without Cycles' settings (``cy`` None: its add-on
    disabled), Cycles' defaults: 0.01 in 3.4, off (the light tree) in 3.5+."""
    if cy is None or not hasattr(cy, "light_sampling_threshold"):
        return 0.01 if blender_version() < (3, 5, 0) else 0.0
    t = float(cy.light_sampling_threshold)
    if not hasattr(cy, "use_light_tree"):
        return t
    if cy.use_light_tree:
        return 0.0
    exposure = float(getattr(cy, "film_exposure", 1.0))
    return t / exposure if exposure > 0.0 else 0.0


def microfacet_bump_shadowing():
    """Whether Cycles shades diffuse closures under a Normal Map / Bump with the microfacet-based bump
    shadowing term (Conty Estevez et al. 2019, ``bump_shadowing_term(sd, sc, I, is_eval)`` in
    ``kernel/closure/bsdf.h``): measured in 4.5 (a tilted normal under a uniform world renders 0.6799, the
    term's integral 0.6799; Chiang's gives 0.6463); 3.x uses Chiang et al. 2019's term. 4.0-4.4 are not
    measured and are taken as 4.5."""
    return blender_version() >= (4, 0, 0)


def adaptive_bright_linear():
    """Whether Cycles' adaptive sampling test divides the error of a pixel with R+G+B >= 1 by its intensity
    (``film_adaptive_sampling_convergence_check`` in ``kernel/film/adaptive_sampling.h`` of 4.x) instead of
    by the square root of it (3.x: always the square root), read in the kernel sources Blender ships
    (``scripts/addons*/cycles/source/kernel/film/adaptive_sampling.h``) of 3.4 and 4.5; 4.0-4.4 are taken as 4.5.
    (4.5 also scales by Cycles' Film Exposure, which STBVH does not have: 1 by default.)"""
    return blender_version() >= (4, 0, 0)


def bump_filter_width(node):
    """The Bump node's filter width: the fraction of the ray differential its height is offset by for the
    finite differences. 4.3+ has a "Filter Width" input (default 0.1; Cycles evaluates the height at
    P + width·dP and divides by it, ``svm_node_set_bump``/``svm_node_bump_P_dx``); 3.x has none and offsets
    by the whole differential (1.0)."""
    sock = node.inputs.get("Filter Width")
    return float(sock.default_value) if sock is not None else 1.0


#: Node types that are the same node in the versions (legacy 3.x type, 3.3+ type).
SEPARATE_COLOR_TYPES = ("SEPRGB", "SEPARATE_COLOR")
COMBINE_COLOR_TYPES = ("COMBRGB", "COMBINE_COLOR")
MIX_COLOR_TYPES = ("MIX_RGB", "MIX")


#: Principled BSDF v1 input (3.x) -> its name in v2 (4.0+), for the inputs v2 renamed.
PRINCIPLED_V2_NAMES = {
    "Subsurface": "Subsurface Weight",
    "Specular": "Specular IOR Level",
    "Transmission": "Transmission Weight",
    "Clearcoat": "Coat Weight",
    "Clearcoat Roughness": "Coat Roughness",
    "Clearcoat Normal": "Coat Normal",
    "Sheen": "Sheen Weight",
    "Emission": "Emission Color",
}


def principled_input_name(v1_name):
    """The running version's name of a Principled BSDF input given by its 3.x (v1) name: 4.0's Principled v2
    renamed Subsurface, Specular, Transmission, Clearcoat, Sheen and Emission (see
    :data:`PRINCIPLED_V2_NAMES`); the other names are the same in both."""
    if is_principled_v2():
        return PRINCIPLED_V2_NAMES.get(v1_name, v1_name)
    return v1_name


# ---------------------------------------------------------------------------
# Engines and the RenderEngine API
# ---------------------------------------------------------------------------


def eevee_engine_id():
    """EEVEE's render engine id: ``BLENDER_EEVEE`` in 3.x-4.1 and again in 5.0, ``BLENDER_EEVEE_NEXT`` in
    4.2-4.5 (EEVEE Next)."""
    if (4, 2, 0) <= blender_version() < (5, 0, 0):
        return "BLENDER_EEVEE_NEXT"
    return "BLENDER_EEVEE"


def init_render_engine(engine, base, args, kwargs):
    """The body of a RenderEngine subclass's ``__init__``: 4.4+ passes arguments that must reach the parent
    (``super().__init__(*args, **kwargs)``); 3.4 creates the instance without calling ``__init__`` with
    arguments and its parent takes none."""
    if args or kwargs:
        base.__init__(engine, *args, **kwargs)
    else:
        base.__init__(engine)


def engine_error_set(engine, message):
    """Set the render's own error (``RenderEngine.error_set``, which ``blender -b`` prints and the render
    window shows); False where the engine has no such method (builds before it, or no engine)."""
    if engine is None or not hasattr(engine, "error_set"):
        return False
    engine.error_set(message)
    return True


def shadow_terminator_geometry_offset(ob):
    """An object's Shadow Terminator Geometry Offset: ``Object.shadow_terminator_geometry_offset`` in 4.x,
    Cycles' ``ob.cycles.shadow_terminator_geometry_offset`` in 3.4 (Cycles' default 0.1 where neither exists,
    e.g. with the Cycles add-on disabled)."""
    value = getattr(ob, "shadow_terminator_geometry_offset", None)
    if value is None:
        value = getattr(getattr(ob, "cycles", None), "shadow_terminator_geometry_offset", 0.1)
    return float(value)


def write_pass_rect(render_pass, pixels):
    """Write one render pass from float32 pixels [w*h, channels]: 3.4's ``rect.foreach_set`` takes that
    shape; 4.x takes only the flat [w*h*channels] buffer."""
    try:
        render_pass.rect.foreach_set(pixels)
    except TypeError:  # 4.x: "expected sequence size w*h*channels"
        render_pass.rect.foreach_set(pixels.reshape(-1))


def write_combined_rect(passes, flat):
    """Write a render layer's single Combined pass from a flat float32 buffer in one call; False if this
    version refuses the flat layout (3.4 takes ``passes.foreach_set("rect", flat)``; later versions may
    want the per-pass ``rect.foreach_set`` the caller falls back to)."""
    try:
        passes.foreach_set("rect", flat)
        return True
    except Exception:  # noqa: BLE001 - another layout: the caller writes per pass
        return False
