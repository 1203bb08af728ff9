"""The world's Background -> the renderer's world light (colour × strength) and environment texture.

Cycles' counterpart: ``BlenderSync::sync_world`` (intern/cycles/blender/shader.cpp). :func:`world_light`
takes one world datablock (the viewport re-syncs it alone when it changes).
"""

from . import material
from . import nodes
from . import texture_nodes


def _mapping_rotation(node, warn):
    """3x3 rotation (row-major lists) that a Mapping node applies to directions: Euler XYZ, as
    Blender's Mapping (Point / Vector / Texture / Normal types; location and scale reported)."""
    if node.vector_type not in ("POINT", "VECTOR", "TEXTURE"):
        warn("Mapping type %s is not supported; no rotation is used" % node.vector_type)
        return None
    sock = node.inputs.get("Rotation")
    rx, ry, rz = (float(a) for a in sock.default_value) if sock is not None else (0.0, 0.0, 0.0)
    if sock is not None and sock.is_linked:
        warn("input 'Rotation' of the Mapping node is linked; its default value is used")
    for name, neutral in (("Location", 0.0), ("Scale", 1.0)):
        s = node.inputs.get(name)
        if s is not None and node.vector_type == "POINT" and any(abs(v - neutral) > 1e-6 for v in s.default_value):
            warn("Mapping %s is ignored for the world (directions only take its rotation)" % name)

    R = texture_nodes.euler_matrix(rx, ry, rz)
    if node.vector_type == "TEXTURE":  # the inverse transform
        R = [list(r) for r in zip(*R)]
    return R


def world_light(world, report=None, images=None):
    """(colour × strength, environment dict or None) of the world's Background. An Environment
    Texture (equirectangular, optionally through a Mapping node's rotation) into its Color becomes
    the renderer's environment; everything else linked is reported and its default used."""
    report = report or (lambda level, msg: print("STBVH %s: %s" % (level, msg)))
    if world is None:
        return (0.0, 0.0, 0.0), None
    if not world.use_nodes or world.node_tree is None:
        return tuple(float(c) for c in world.color[:3]), None
    out = nodes.output_node(world.node_tree, "OUTPUT_WORLD")
    bg = nodes.linked_node(out.inputs.get("Surface")) if out is not None else None
    if bg is None:
        return (0.0, 0.0, 0.0), None

    def warn(node, what):
        report("WARNING", "World '%s', node '%s': %s" % (world.name, node.name, what))
    if bg.type != "BACKGROUND":
        warn(bg, "%s is not supported as a world shader; the world is black" % bg.bl_idname)
        return (0.0, 0.0, 0.0), None
    t = material._Translator(world.name, report)
    t.warn = warn
    strength = t.value(bg, bg.inputs["Strength"])
    src = nodes.linked_node(bg.inputs["Color"])
    if src is not None and src.type == "TEX_ENVIRONMENT" and images is not None and src.image is not None:
        if src.projection != "EQUIRECTANGULAR":
            warn(src, "projection %s is not supported; the world colour default is used" % src.projection)
        else:
            R = None
            vec = nodes.linked_node(src.inputs.get("Vector"))
            if vec is not None and vec.type == "MAPPING":
                R = _mapping_rotation(vec, lambda what: warn(vec, what))
                if nodes.linked_node(vec.inputs.get("Vector")) is not None and \
                        nodes.linked_node(vec.inputs["Vector"]).type != "TEX_COORD":
                    warn(vec, "input 'Vector' is linked to a %s node; Generated coordinates are used"
                         % nodes.linked_node(vec.inputs["Vector"]).bl_idname)
            elif vec is not None and vec.type != "TEX_COORD":
                warn(src, "input 'Vector' is linked to a %s node, which STBVH does not evaluate; the view "
                          "direction is used" % vec.bl_idname)
            index = images.add(src, lambda what: warn(src, what))
            if index is not None:
                tex = images.textures[index]
                env = {"path": tex["path"], "colorspace": tex["colorspace"], "interpolation": tex["interpolation"]}
                if R is not None:
                    env["rotation"] = R
                return (strength, strength, strength), env
            if images.missing(src.image):  # a file that does not exist: a magenta world, as Cycles
                return tuple(c * strength for c in texture_nodes.MISSING_IMAGE_COLOR), None
    if src is not None and src.type == "TEX_SKY":
        warn(src, "Sky Texture is not supported; the Background colour default is used")
        col = nodes.socket_value(bg.inputs["Color"])
    else:
        col = t.value(bg, bg.inputs["Color"])
    return tuple(c * strength for c in col[:3]), None


def world_color(world, report=None):
    """Background colour × strength of the world (black without a world); see world_light."""
    return world_light(world, report)[0]
