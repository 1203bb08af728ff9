"""Blender lights -> light dicts in Blender's conventions (sun, point, spot, area; portals skipped).

:func:`light_params` reads one light instance (the viewport re-syncs a changed light alone); :func:`lights`
all lights of a depsgraph. Cycles' counterpart: intern/cycles/blender/light.cpp.
"""

import math

import numpy as np

from .. import compat
from . import nodes


def _light_node_emission(la, report):
    """Colour x strength of a light's node tree Emission (Cycles multiplies the light by it); (1,1,1)
    without nodes. Linked inputs are reported and their default used."""
    if not la.use_nodes or la.node_tree is None:
        return (1.0, 1.0, 1.0)
    out = nodes.output_node(la.node_tree, "OUTPUT_LIGHT")
    shader = nodes.linked_node(out.inputs.get("Surface")) if out is not None else None
    if shader is None:
        return (0.0, 0.0, 0.0)  # an output with nothing linked emits nothing, as in Cycles
    if shader.type != "EMISSION":
        report("WARNING", "Light '%s': node '%s' (%s) feeds the light output; only an Emission node is "
                          "translated, the light renders with its own colour and power" %
               (la.name_full, shader.name, shader.bl_idname))
        return (1.0, 1.0, 1.0)
    for name in ("Color", "Strength"):
        sock = shader.inputs.get(name)
        if sock is not None and sock.is_linked:
            report("WARNING", "Light '%s': input '%s' of node '%s' is linked; its default value is used" %
                   (la.name_full, name, shader.name))
    col = nodes.socket_value(shader.inputs["Color"])[:3]
    strength = nodes.socket_value(shader.inputs["Strength"])
    return tuple(c * strength for c in col)


def is_portal(la):
    """Whether a light is a Cycles light portal (guides world sampling; it emits nothing)."""
    cycles = getattr(la, "cycles", None)
    return la.type == "AREA" and bool(getattr(cycles, "is_portal", False))


def light_params(ob, matrix_world, report=None):
    """The light dict of ONE evaluated light object at ``matrix_world`` (its instance's matrix), or None for
    a portal (reported); the viewport re-syncs a changed light with it."""
    report = report or (lambda level, msg: print("STBVH %s: %s" % (level, msg)))
    la = ob.data
    if is_portal(la):
        report("INFO", "Light '%s' is a portal: skipped (portals only guide Cycles' world sampling)" %
               ob.original.name_full)
        return None
    tint = _light_node_emission(la, report)
    m = np.array(matrix_world, dtype=np.float64).reshape(4, 4)
    rot = m[:3, :3]
    direction = -rot[:, 2]
    n = np.linalg.norm(direction)
    temperature = compat.light_temperature_color(la)
    convention = compat.light_convention()
    d = {
        "name": ob.original.name_full,
        "type": la.type,
        "color": tuple(float(c) * t * k for c, t, k in zip(la.color, tint, temperature)),
        "energy": float(la.energy) * 2.0 ** compat.light_exposure(la),
        "position": tuple(float(x) for x in m[:3, 3]),
        "direction": tuple(float(x) for x in (direction / n if n > 0 else (0, 0, -1))),
        "matrix": m,
        "visible_camera": compat.light_visible_camera(ob),
        # Cycles' light model of this Blender (3.4 or 4.x) and its 4.x settings
        "convention": convention,
    }
    if convention != "cycles-3.4":
        d["normalize"] = compat.light_normalize(la)
    if la.type == "SUN":
        d["angle"] = float(la.angle)
    elif la.type in ("POINT", "SPOT"):
        d["radius"] = float(la.shadow_soft_size)
        if convention != "cycles-3.4":
            d["sphere"] = compat.light_is_sphere(la)
        if la.type == "SPOT":
            d["spot_size"] = float(la.spot_size)
            d["spot_blend"] = float(la.spot_blend)
    elif la.type == "AREA":
        d["shape"] = la.shape
        sx = float(la.size)
        sy = float(la.size_y) if la.shape in ("RECTANGLE", "ELLIPSE") else sx
        # world-space edge vectors of the light's quad
        d["size"] = (sx, sy)
        d["axis_u"] = tuple(float(x) for x in rot[:, 0] * sx)
        d["axis_v"] = tuple(float(x) for x in rot[:, 1] * sy)
        d["spread"] = min(math.pi, compat.light_spread(la, math.pi))  # float32 pi > pi
    return d


def lights(depsgraph, report=None):
    """Sun, point, spot and area lights at the current evaluation (Blender units); portals skipped."""
    report = report or (lambda level, msg: print("STBVH %s: %s" % (level, msg)))
    out = []
    for inst in depsgraph.object_instances:
        ob = inst.object
        if ob.type != "LIGHT":
            continue
        d = light_params(ob, inst.matrix_world, report)
        if d is not None:
            out.append(d)
    return out
