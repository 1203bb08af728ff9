"""Blender node graphs before a shader input -> texture programs (``stbvh.render``'s
``{"program": [ops], "out": register}``), run per shading point by the renderer.

Table-driven: ``NODES`` maps each supported node type to the function that emits its ops. Every
input of a supported node is compiled recursively (the graph is expanded into a tree); an
unsupported node, output or option is reported (material, node, what) and the socket's default
value is used. Corner data the programs read (named UV maps, colour attributes, tangents, Generated
and Object coordinates) get channel offsets from the render's ``AttributeLayout``; the mesh export
fills those channels per triangle corner.
"""

import math

from .. import compat
from .nodes import linked_node

REGISTERS = 32

# Socket types -> value kinds.
_KIND = {"RGBA": "color", "VALUE": "float", "VECTOR": "vector", "INT": "float", "BOOLEAN": "float"}

# Node output types of the supported nodes whose outputs are not all of one kind.
_MATH_OPS = {"ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "POWER", "MINIMUM", "MAXIMUM", "MULTIPLY_ADD",
             "ABSOLUTE", "MODULO", "FLOOR", "CEIL", "FRACT", "SQRT", "LESS_THAN", "GREATER_THAN", "SINE",
             "COSINE", "ROUND", "LOGARITHM", "EXPONENT"}
_BLENDS = {"MIX", "ADD", "MULTIPLY", "SUBTRACT", "SCREEN", "DIVIDE", "DIFFERENCE", "DARKEN", "LIGHTEN",
           "OVERLAY", "SOFT_LIGHT", "LINEAR_LIGHT"}

# Channels per attribute kind: UV maps (u, v, 0), colour attributes (r, g, b, a), tangents (xyz, sign),
# Generated and Object coordinates.
ATTRIBUTE_CHANNELS = {"uv": 3, "color": 4, "tangent": 4, "generated": 3, "object": 3}


class AttributeLayout:
    """Channel offsets of the corner attributes the render's programs read: (kind, name) -> offset.
    Every exported textured mesh carries all of them (zeros where it lacks one)."""

    def __init__(self):
        self.offsets = {}
        self.channels = 0

    def offset(self, kind, name=""):
        key = (kind, name)
        if key not in self.offsets:
            self.offsets[key] = self.channels
            self.channels += ATTRIBUTE_CHANNELS[kind]
        return self.offsets[key]


class TooComplex(Exception):
    pass


class ProgramBuilder:
    """Ops of one input's program. ``warn(node, what)`` reports; ``images.add(node, warn)`` gives a
    texture index; ``layout`` gives attribute offsets; ``keys`` collects the attribute keys used."""

    def __init__(self, warn, images, layout):
        self.warn, self.images, self.layout = warn, images, layout
        self.ops = []
        self.regs = 0
        self.keys = set()
        self.textured = False  # reads per-point data (not only constants)
        self.memo = {}         # (node output, kind) -> (register, op index): a node feeding several inputs runs once
        self.window = 0        # first op of the innermost re-run window (image coordinates, bump height)

    def reg(self, n=1):
        r = self.regs
        self.regs += n
        if self.regs > REGISTERS:
            raise TooComplex()
        return r

    def emit(self, op, dst=None, **kw):
        dst = self.reg() if dst is None else dst
        self.ops.append({"op": op, "dst": dst, **kw})
        if op in ("attribute", "position", "normal", "image", "normal_map", "bump"):
            self.textured = True
        return dst

    def const(self, v):
        v = tuple(float(x) for x in v)[:3] if hasattr(v, "__len__") else (float(v),) * 3
        return self.emit("const", value=list(v) + [v[-1]] * (3 - len(v)))

    def attribute(self, kind, name=""):
        if kind == "uv" and name == "":
            self.keys.add(("uv", ""))  # the mesh's render UV map (the renderer's `uvs`)
            return self.emit("attribute", index=-1)
        self.keys.add((kind, name))
        return self.emit("attribute", index=self.layout.offset(kind, name))

    def convert(self, reg, have, want):
        if want == "float" and have == "color":
            return self.emit("luminance", a=reg)
        if want == "float" and have == "vector":
            return self.emit("average", a=reg)
        return reg

    def socket(self, sock, want):
        """Register holding input socket `sock` as `want` ("color", "float", "vector")."""
        src = linked_node(sock)
        if src is None:
            if not hasattr(sock, "default_value"):
                return self.const(0.0)
            return self.const(sock.default_value)
        link = sock.links[0]
        from_sock = link.from_socket
        while from_sock.node.type == "REROUTE" and from_sock.node.inputs[0].is_linked:
            from_sock = from_sock.node.inputs[0].links[0].from_socket
        fn = NODES.get(src.type)
        if fn is None:
            self.warn(sock.node, "input '%s' is linked to a %s node, which STBVH does not evaluate; its default "
                                 "value is used" % (sock.name, src.bl_idname))
            return self.const(sock.default_value) if hasattr(sock, "default_value") else self.const(0.0)
        key = (from_sock.as_pointer(), want)
        hit = self.memo.get(key)
        if hit is not None and hit[1] >= self.window:  # computed inside the window: re-run with it
            return hit[0]
        reg, have = fn(self, src, from_sock)
        reg = self.convert(reg, have, want)
        self.memo[key] = (reg, len(self.ops) - 1)
        return reg

    def rerun_window(self, compile_fn):
        """(register, op count) of ops compiled by compile_fn() that the renderer re-runs at moved
        shading points: nothing inside may reuse a value computed before the window."""
        outer, self.window = self.window, len(self.ops)
        start = len(self.ops)
        try:
            reg = compile_fn()
        finally:
            self.window = outer
        return reg, len(self.ops) - start


def _out_index(node, sock):
    return [o.identifier for o in node.outputs].index(sock.identifier)


def _input(node, *names):
    """The first enabled input among identifiers / names."""
    for n in names:
        for s in node.inputs:
            if (s.identifier == n or s.name == n) and getattr(s, "enabled", True):
                return s
    return None


# -- coordinates ------------------------------------------------------------------------------------

def _tex_coord(b, node, out):
    name = out.name
    if name == "UV":
        return b.attribute("uv"), "vector"
    if name in ("Generated", "Object"):
        if name == "Object" and getattr(node, "object", None) is not None:
            b.warn(node, "Object coordinates of another object ('%s') are not supported; the shaded "
                         "object's own are used" % node.object.name)
        return b.attribute(name.lower()), "vector"
    if name == "Normal":
        b.warn(node, "output 'Normal' is given in world space (Cycles: object space)")
        return b.emit("normal"), "vector"
    b.warn(node, "output '%s' is not supported; (0, 0, 0) is used" % name)
    return b.const(0.0), "vector"


def _uv_map(b, node, out):
    if getattr(node, "from_instancer", False):
        b.warn(node, "From Instancer is not supported; the mesh's own UV map is used")
    return b.attribute("uv", node.uv_map), "vector"


def _color_attribute(b, node, out):
    name = node.layer_name if node.type == "VERTEX_COLOR" else node.attribute_name
    if node.type == "ATTRIBUTE" and getattr(node, "attribute_type", "GEOMETRY") != "GEOMETRY":
        b.warn(node, "attribute type %s is not supported; 0 is used" % node.attribute_type)
        return b.const(0.0), "color"
    kind = "color"  # the export fills it from a UV map of that name if the mesh has no such colour attribute
    if out.name == "Alpha":
        b.keys.add((kind, name))
        return b.emit("attribute", index=b.layout.offset(kind, name) + 3), "float"
    r = b.attribute(kind, name)
    if out.name == "Fac":
        return b.emit("average", a=r), "float"
    return r, "vector" if out.name == "Vector" else "color"


def euler_matrix(rx, ry, rz):
    """The 3x3 rotation (nested lists) of Blender's Euler XYZ angles in radians: X applied first."""
    def rot(axis, a):
        c, s = math.cos(a), math.sin(a)
        if axis == 0:
            return [[1, 0, 0], [0, c, -s], [0, s, c]]
        if axis == 1:
            return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
        return [[c, -s, 0], [s, c, 0], [0, 0, 1]]

    def mul(a, c):
        return [[sum(a[i][k] * c[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return mul(rot(2, rz), mul(rot(1, ry), rot(0, rx)))  # Blender's Euler XYZ: X first


def mapping_affine(vector_type, loc, rot, scale):
    """(3x3 rows, translation, normalize) of Cycles' svm_mapping for constant Location/Rotation/Scale."""
    R = euler_matrix(*rot)
    inv = [1.0 / s if s != 0.0 else 0.0 for s in scale]
    if vector_type == "POINT":
        return [[R[i][j] * scale[j] for j in range(3)] for i in range(3)], list(loc), False
    if vector_type == "VECTOR":
        return [[R[i][j] * scale[j] for j in range(3)] for i in range(3)], [0.0, 0.0, 0.0], False
    if vector_type == "NORMAL":
        return [[R[i][j] * inv[j] for j in range(3)] for i in range(3)], [0.0, 0.0, 0.0], True
    # TEXTURE: (R^T (v - loc)) / scale
    M = [[R[j][i] * inv[i] for j in range(3)] for i in range(3)]
    t = [-sum(M[i][j] * loc[j] for j in range(3)) for i in range(3)]
    return M, t, False


def _mapping(b, node, out):
    vals = {}
    for name in ("Location", "Rotation", "Scale"):
        s = node.inputs.get(name)
        if s is None or not getattr(s, "enabled", True):
            vals[name] = (1.0, 1.0, 1.0) if name == "Scale" else (0.0, 0.0, 0.0)
            continue
        if s.is_linked:
            b.warn(node, "input '%s' of the Mapping node is linked; its default value is used" % name)
        vals[name] = tuple(float(x) for x in s.default_value)
    M, t, norm = mapping_affine(node.vector_type, vals["Location"], vals["Rotation"], vals["Scale"])
    v = b.socket(node.inputs["Vector"], "vector")
    return b.emit("transform", a=v, sub=1 if norm else 0, value=[x for row in M for x in row] + t), "vector"


# -- scalar and colour ops -------------------------------------------------------------------------

def _math(b, node, out):
    op = node.operation
    if op not in _MATH_OPS:
        b.warn(node, "Math operation %s is not supported; its first input is passed through" % op)
        return b.socket(node.inputs[0], "float"), "float"
    a = b.socket(node.inputs[0], "float")
    c1 = b.socket(node.inputs[1], "float") if op not in ("ABSOLUTE", "FLOOR", "CEIL", "FRACT", "SQRT", "SINE",
                                                         "COSINE", "ROUND", "EXPONENT") else None
    c2 = b.socket(node.inputs[2], "float") if op == "MULTIPLY_ADD" else None
    return b.emit("math", sub=op, a=a, b=c1, c=c2, clamp=bool(node.use_clamp)), "float"


def _clamp(b, node, out):
    v = b.socket(node.inputs["Value"], "float")
    lo = b.socket(node.inputs["Min"], "float")
    hi = b.socket(node.inputs["Max"], "float")
    if node.clamp_type == "RANGE":
        lo, hi = b.emit("math", sub="MINIMUM", a=lo, b=hi), b.emit("math", sub="MAXIMUM", a=lo, b=hi)
    return b.emit("math", sub="CLAMP", a=v, b=lo, c=hi), "float"


def _clamped_factor(b, fac):
    zero = b.const(0.0)
    return b.emit("math", sub="ADD", a=fac, b=zero, clamp=True)


def _mix_rgb(b, node, out):
    """Legacy Mix RGB (the factor is always clamped, Cycles' svm_mix_clamped_factor)."""
    blend = node.blend_type
    if blend not in _BLENDS:
        b.warn(node, "blend type %s is not supported; rendered as Mix" % blend)
        blend = "MIX"
    fac = _clamped_factor(b, b.socket(node.inputs["Fac"], "float"))
    c1 = b.socket(node.inputs["Color1"], "color")
    c2 = b.socket(node.inputs["Color2"], "color")
    return b.emit("mix", sub=blend, a=fac, b=c1, c=c2, clamp=bool(node.use_clamp)), "color"


def _mix(b, node, out):
    """Blender 3.4's Mix node (colour, float and vector)."""
    dt = node.data_type
    if dt == "RGBA":
        blend = node.blend_type
        if blend not in _BLENDS:
            b.warn(node, "blend type %s is not supported; rendered as Mix" % blend)
            blend = "MIX"
        fac = b.socket(_input(node, "Factor_Float", "Factor"), "float")
        if node.clamp_factor:
            fac = _clamped_factor(b, fac)
        c1 = b.socket(_input(node, "A_Color"), "color")
        c2 = b.socket(_input(node, "B_Color"), "color")
        return b.emit("mix", sub=blend, a=fac, b=c1, c=c2, clamp=bool(node.clamp_result)), "color"
    if dt == "VECTOR" and compat.mix_factor_mode(node) != "UNIFORM":
        b.warn(node, "a non-uniform factor is not supported; its x is used")
    kind = "float" if dt == "FLOAT" else "vector"
    suffix = "Float" if dt == "FLOAT" else "Vector"
    fac = b.socket(_input(node, "Factor_Float", "Factor"), "float")
    if node.clamp_factor:
        fac = _clamped_factor(b, fac)
    a = b.socket(_input(node, "A_" + suffix), kind)
    c = b.socket(_input(node, "B_" + suffix), kind)
    # a + (c - a)·t as a colour mix (exact for scalars and vectors)
    return b.emit("mix", sub="MIX", a=fac, b=a, c=c), kind


def _invert(b, node, out):
    fac = b.socket(node.inputs["Fac"], "float")
    col = b.socket(node.inputs["Color"], "color")
    return b.emit("invert", a=fac, b=col), "color"


def _separate(b, node, out):
    if compat.color_node_mode(node) != "RGB":
        b.warn(node, "mode %s is not supported; RGB channels are used" % node.mode)
    v = b.socket(node.inputs[0], "vector" if node.type == "SEPXYZ" else "color")
    return b.emit("separate", a=v, sub=_out_index(node, out)), "float"


def _combine(b, node, out):
    if compat.color_node_mode(node) != "RGB":
        b.warn(node, "mode %s is not supported; the inputs are read as RGB" % node.mode)
    r, g, bl = (b.socket(node.inputs[i], "float") for i in range(3))
    return b.emit("combine", a=r, b=g, c=bl), "vector" if node.type == "COMBXYZ" else "color"


def _value(b, node, out):
    return b.const(out.default_value), _KIND.get(out.type, "color")


# -- images, normals --------------------------------------------------------------------------------

#: What Cycles renders for an image it cannot load (TEX_IMAGE_MISSING_R/G/B/A in its kernel): magenta, alpha 1.
MISSING_IMAGE_COLOR = (1.0, 0.0, 1.0)
MISSING_IMAGE_ALPHA = 1.0


def _image(b, node, out):
    if node.image is None or b.images is None:
        b.warn(node, "Image Texture without an image (or images are not read here); black is used")
        return b.const(0.0), "color"
    if getattr(node, "projection", "FLAT") != "FLAT":
        b.warn(node, "projection %s is rendered as Flat" % node.projection)
    vec = node.inputs.get("Vector")
    coord, count = b.rerun_window(
        lambda: b.socket(vec, "vector") if vec is not None and vec.is_linked else b.attribute("uv"))
    index = b.images.add(node, lambda what: b.warn(node, what))
    if index is None:
        if b.images.missing(node.image):  # a file that does not exist: magenta, as Cycles
            if out.name == "Alpha":
                return b.const(MISSING_IMAGE_ALPHA), "float"
            return b.const(MISSING_IMAGE_COLOR), "color"
        return b.const(0.0), "color"
    dst = b.reg(2)
    b.emit("image", dst=dst, a=coord, texture=index, count=count)
    return (dst + 1, "float") if out.name == "Alpha" else (dst, "color")


def _normal_map(b, node, out):
    if node.space != "TANGENT":
        b.warn(node, "Normal Map space %s is not supported; the shading normal is used" % node.space)
        return b.emit("normal"), "vector"
    strength = b.socket(node.inputs["Strength"], "float")
    col = b.socket(node.inputs["Color"], "color")
    b.keys.add(("tangent", node.uv_map))
    return b.emit("normal_map", a=col, b=strength, index=b.layout.offset("tangent", node.uv_map)), "vector"


def _bump(b, node, out):
    strength = b.socket(node.inputs["Strength"], "float")
    distance = b.socket(node.inputs["Distance"], "float")
    nin = b.socket(node.inputs["Normal"], "vector") if node.inputs["Normal"].is_linked else None
    width = compat.bump_filter_width(node)
    if not width > 0.0:  # Cycles: no offset, no gradient, the input normal
        return (nin if nin is not None else b.emit("normal")), "vector"
    height, count = b.rerun_window(lambda: b.socket(node.inputs["Height"], "float"))
    return b.emit("bump", a=strength, b=distance, c=nin, sub=height, count=count, clamp=bool(node.invert),
                  value=[width]), "vector"


NODES = {
    "TEX_IMAGE": _image, "TEX_COORD": _tex_coord, "UVMAP": _uv_map, "MAPPING": _mapping,
    "VERTEX_COLOR": _color_attribute, "ATTRIBUTE": _color_attribute,
    "MATH": _math, "CLAMP": _clamp, "MIX_RGB": _mix_rgb, "MIX": _mix, "INVERT": _invert,
    "SEPRGB": _separate, "SEPXYZ": _separate, "SEPARATE_COLOR": _separate,
    "COMBRGB": _combine, "COMBXYZ": _combine, "COMBINE_COLOR": _combine,
    "VALUE": _value, "RGB": _value,
    "NORMAL_MAP": _normal_map, "BUMP": _bump,
}


def compile_input(sock, want, warn, images, layout):
    """(program dict or None, attribute keys) for a linked input socket. None: nothing per-point
    was found (the caller uses the socket's default, which is then what the graph gave)."""
    b = ProgramBuilder(warn, images, layout)
    try:
        out = b.socket(sock, want)
    except TooComplex:
        warn(sock.node, "the node graph into input '%s' needs more than %d registers; its default value is "
                        "used" % (sock.name, REGISTERS))
        return None, set()
    return {"program": b.ops, "out": out}, b.keys
