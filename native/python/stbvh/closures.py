"""Checking and completing closure lists (the material format of ``stbvh.render``, documented in
``rendering.py``): every closure dict becomes a complete dict of the renderer's fields."""

import numpy as np

# Must match ClosureKind in native/include/stbvh/render/material.h.
KINDS = {"diffuse": 0, "glossy": 1, "glass": 2, "refraction": 3, "transparent": 4, "emission": 5, "principled": 6,
         "principled_v2": 7}

# Accepted keys per closure type -> (renderer field, default). Colours are 3 floats.
_COLOR = ("color", (0.8, 0.8, 0.8))
PARAMS = {
    "diffuse": {"color": _COLOR, "roughness": ("roughness", 0.0)},
    "glossy": {"color": _COLOR, "roughness": ("roughness", 0.5)},
    "glass": {"color": ("color", (1.0, 1.0, 1.0)), "roughness": ("roughness", 0.0), "ior": ("ior", 1.45)},
    "refraction": {"color": ("color", (1.0, 1.0, 1.0)), "roughness": ("roughness", 0.0), "ior": ("ior", 1.45)},
    "transparent": {"color": ("color", (1.0, 1.0, 1.0))},
    "emission": {"color": ("color", (1.0, 1.0, 1.0)), "strength": ("strength", 1.0)},
    "principled": {
        "base_color": _COLOR, "metallic": ("metallic", 0.0), "specular": ("specular", 0.5),
        "specular_tint": ("specular_tint", 0.0), "roughness": ("roughness", 0.5), "ior": ("ior", 1.45),
        "transmission": ("transmission", 0.0), "transmission_roughness": ("transmission_roughness", 0.0),
        "emission": ("emission", (0.0, 0.0, 0.0)), "emission_strength": ("strength", 1.0),
        "alpha": ("alpha", 1.0), "sheen": ("sheen", 0.0), "sheen_tint": ("sheen_tint", 0.5),
        "clearcoat": ("clearcoat", 0.0), "clearcoat_roughness": ("clearcoat_roughness", 0.03),
        "subsurface": ("subsurface", 0.0), "subsurface_color": ("subsurface_color", (0.8, 0.8, 0.8)),
    },
    # Blender 4.x's Principled BSDF (Cycles 4's closure); defaults are Blender 4.5's socket defaults.
    "principled_v2": {
        "base_color": _COLOR, "metallic": ("metallic", 0.0), "roughness": ("roughness", 0.5), "ior": ("ior", 1.5),
        "alpha": ("alpha", 1.0), "subsurface_weight": ("subsurface", 0.0),
        "specular_ior_level": ("specular", 0.5), "specular_tint": ("specular_tint_color", (1.0, 1.0, 1.0)),
        "transmission_weight": ("transmission", 0.0),
        "coat_weight": ("clearcoat", 0.0), "coat_roughness": ("clearcoat_roughness", 0.03),
        "coat_ior": ("coat_ior", 1.5), "coat_tint": ("coat_tint", (1.0, 1.0, 1.0)),
        "sheen_weight": ("sheen", 0.0), "sheen_roughness": ("sheen_roughness", 0.5),
        "sheen_tint": ("sheen_tint_color", (1.0, 1.0, 1.0)),
        "emission_color": ("emission", (1.0, 1.0, 1.0)), "emission_strength": ("strength", 0.0),
    },
}

# Principled v2 distributions (Blender's enum) -> multiscatter.
DISTRIBUTIONS_V2 = {"MULTI_GGX": True, "GGX": False}

# Renderer fields and their neutral values (fields a closure type does not use).
_FIELDS = {"weight": (1.0, 1.0, 1.0), "color": (0.8, 0.8, 0.8), "roughness": 0.5, "ior": 1.45, "strength": 1.0,
           "metallic": 0.0, "specular": 0.5, "specular_tint": 0.0, "transmission": 0.0,
           "transmission_roughness": 0.0, "emission": (0.0, 0.0, 0.0), "alpha": 1.0, "sheen": 0.0,
           "sheen_tint": 0.5, "clearcoat": 0.0, "clearcoat_roughness": 0.03, "subsurface": 0.0,
           "subsurface_color": (0.8, 0.8, 0.8), "specular_tint_color": (1.0, 1.0, 1.0),
           "sheen_tint_color": (1.0, 1.0, 1.0), "sheen_roughness": 0.5, "coat_ior": 1.5, "coat_tint": (1.0, 1.0, 1.0),
           "multiscatter": True, "sharp": False, "height_correlated": False}

# Glossy masking-shadowing forms -> height_correlated: Cycles 3.4's separable Smith G, Cycles 4's height-correlated.
MASKINGS = {"separable": False, "height_correlated": True}


# Renderer fields a texture program may drive -> ClosureParam (material.h).
TEXTURE_PARAMS = {"color": 0, "roughness": 1, "metallic": 2, "specular": 3, "alpha": 4, "transmission": 5,
                  "subsurface_color": 6, "emission": 7, "strength": 8, "normal": 9}
_CHANNELS = {"color": 0, "alpha": 1}
_INTERPOLATION = {"closest": 0, "linear": 1, "cubic": 2, "smart": 3}
_EXTENSION = {"repeat": 0, "extend": 1, "clip": 2, "mirror": 3}

# Texture program ops (TexOpCode in native/include/stbvh/render/texture_program.h, same order).
OPS = ["const", "attribute", "position", "normal", "transform", "math", "mix", "invert", "separate", "combine",
       "luminance", "average", "image", "normal_map", "bump"]
# Math node operations (MathOp) and Mix RGB blend types (MixBlend), Blender's enum names.
MATH_OPS = ["ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "POWER", "MINIMUM", "MAXIMUM", "CLAMP", "MULTIPLY_ADD",
            "ABSOLUTE", "MODULO", "FLOOR", "CEIL", "FRACT", "SQRT", "LESS_THAN", "GREATER_THAN", "SINE",
            "COSINE", "ROUND", "LOGARITHM", "EXPONENT"]
MIX_BLENDS = ["MIX", "ADD", "MULTIPLY", "SUBTRACT", "SCREEN", "DIVIDE", "DIFFERENCE", "DARKEN", "LIGHTEN",
              "OVERLAY", "DODGE", "BURN", "SOFT_LIGHT", "LINEAR_LIGHT"]
REGISTERS = 32
# One op as floats for the native side (kOpFloats in render_binding.cpp): code, sub, dst, a, b, c,
# clamp, index, count, 12 constants.
_OP_FIELDS = 21


def _fail(msg):
    raise ValueError(msg)


def _rgb(value, name):
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.repeat(arr, 3)
    if arr.shape == (4,):  # Blender colours carry alpha
        arr = arr[:3]
    if arr.shape != (3,):
        _fail(f"{name} must be 3 numbers (or one), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        _fail(f"{name} must be finite, got {arr.tolist()}")
    if np.any(arr < 0):
        _fail(f"{name} must be >= 0, got {arr.tolist()}")
    return [float(x) for x in arr]


def _scalar(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        _fail(f"{name} must be a number, got {value!r}")
    if not np.isfinite(v):
        _fail(f"{name} must be finite, got {v}")
    return v


def _texture_index(value, name, textures):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= int(value) < len(textures):
        _fail(f"{name}: texture index must be in [0, {len(textures)}) (materials['textures']), got {value!r}")
    return int(value)


def _channel(d, name):
    ch = str(d.get("channel", "color")).lower()
    if ch not in _CHANNELS:
        _fail(f"{name}['channel'] must be 'color' or 'alpha', got {d.get('channel')!r}")
    return _CHANNELS[ch]


def normalize_textures(textures):
    """Texture dicts -> complete dicts (path, srgb, interpolation, extension) for the renderer."""
    if textures is None:
        return []
    if not isinstance(textures, (list, tuple)):
        _fail("materials['textures'] must be a list of dicts")
    out = []
    for i, t in enumerate(textures):
        name = f"materials['textures'][{i}]"
        if isinstance(t, str):
            t = {"path": t}
        if not isinstance(t, dict) or not isinstance(t.get("path"), str):
            _fail(f"{name} must be a dict with a 'path' (str)")
        unknown = set(t) - {"path", "colorspace", "interpolation", "extension", "name"}
        if unknown:
            _fail(f"{name}: unknown keys {sorted(unknown)}")
        cs = str(t.get("colorspace", "sRGB"))
        interp = str(t.get("interpolation", "Linear")).lower()
        ext = str(t.get("extension", "REPEAT")).lower()
        if interp not in _INTERPOLATION:
            _fail(f"{name}['interpolation'] must be Closest, Linear, Cubic or Smart, got {t.get('interpolation')!r}")
        if ext not in _EXTENSION:
            _fail(f"{name}['extension'] must be REPEAT, EXTEND, CLIP or MIRROR, got {t.get('extension')!r}")
        out.append({"path": t["path"], "srgb": cs.lower() == "srgb", "interpolation": _INTERPOLATION[interp],
                    "extension": _EXTENSION[ext]})
    return out


def _register(v, name, allow_none=True):
    if v is None and allow_none:
        return -1
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= int(v) < REGISTERS:
        _fail(f"{name} must be a register in [0, {REGISTERS}), got {v!r}")
    return int(v)


def normalize_program(prog, name, textures):
    """{"program": [op dicts], "out": register} -> flat floats [out, op0 (21 floats), ...].

    Op dicts: {"op": one of OPS, "dst": register, "a"/"b"/"c": registers, "sub": Math op / blend type
    name, or an int (separate: channel; transform: 1 = normalize; bump: the height register),
    "clamp": bool (bump: invert), "texture" (image) or "index" (attribute channel offset, -1 = the
    default UV map; normal_map: offset of tangent xyz and sign), "count": ops before this one re-run
    at the moved shading point (image: coordinate derivatives; bump: the height), "value": up to 12
    floats (const: the colour; transform: 3x3 row-major, then the translation; bump: the filter width,
    absent = 1, the whole differential)}."""
    ops = prog.get("program")
    if not isinstance(ops, (list, tuple)) or not ops:
        _fail(f"{name}['program'] must be a non-empty list of op dicts")
    flat = []
    last = 0
    for i, op in enumerate(ops):
        oname = f"{name}['program'][{i}]"
        if not isinstance(op, dict) or op.get("op") not in OPS:
            _fail(f"{oname}['op'] must be one of {OPS}, got {op.get('op') if isinstance(op, dict) else op!r}")
        unknown = set(op) - {"op", "dst", "a", "b", "c", "sub", "clamp", "texture", "index", "count", "value"}
        if unknown:
            _fail(f"{oname}: unknown keys {sorted(unknown)}")
        code = OPS.index(op["op"])
        sub = op.get("sub", 0)
        if op["op"] == "math":
            if sub not in MATH_OPS:
                _fail(f"{oname}['sub'] must be one of {MATH_OPS}, got {sub!r}")
            sub = MATH_OPS.index(sub)
        elif op["op"] == "mix":
            if sub not in MIX_BLENDS:
                _fail(f"{oname}['sub'] must be one of {MIX_BLENDS}, got {sub!r}")
            sub = MIX_BLENDS.index(sub)
        elif isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or not 0 <= int(sub) < 256:
            _fail(f"{oname}['sub'] must be an int in [0, 256), got {sub!r}")
        dst = _register(op.get("dst"), f"{oname}['dst']", allow_none=False)
        regs = [_register(op.get(k), f"{oname}['{k}']") for k in ("a", "b", "c")]
        index = op.get("index", -1)
        if op["op"] == "image":
            index = _texture_index(op.get("texture"), oname, textures)
        elif isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < -1:
            _fail(f"{oname}['index'] must be an int >= -1, got {index!r}")
        count = op.get("count", 0)
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 0 <= count <= i:
            _fail(f"{oname}['count'] must be an int in [0, {i}], got {count!r}")
        value = np.zeros(12)
        v = np.asarray(op.get("value", []), dtype=np.float64).ravel()
        if v.size > 12 or not np.all(np.isfinite(v)):
            _fail(f"{oname}['value'] must be at most 12 finite numbers, got {v.tolist()}")
        value[:v.size] = v
        flat += [code, int(sub), dst, *regs, float(bool(op.get("clamp", False))), int(index), int(count), *value]
        last = dst
    out = _register(prog.get("out", last), f"{name}['out']", allow_none=False)
    return [float(out)] + [float(x) for x in flat]


def _image_program(value, name, textures, scalar):
    """The {"texture": index, "channel"} form as a program: the image at the default UV map."""
    t = _texture_index(value["texture"], name, textures)
    ch = _channel(value, name)
    ops = [{"op": "attribute", "dst": 0, "index": -1}, {"op": "image", "dst": 1, "a": 0, "texture": t, "count": 1}]
    out = 2 if ch == 1 else 1
    if scalar and ch == 0:
        ops.append({"op": "luminance", "dst": 3, "a": 1})
        out = 3
    return {"program": ops, "out": out}


def _input_program(value, name, textures, scalar):
    if not isinstance(value, dict) or ("texture" not in value and "program" not in value):
        _fail(f"{name} must be a value, {{'texture': index, 'channel': 'color' | 'alpha'}} or "
              f"{{'program': [ops], 'out': register}}")
    if "program" not in value:
        value = _image_program(value, name, textures, scalar)
    return normalize_program(value, name, textures)


def normalize_closure(c, name, textures=()):
    """One closure dict -> the complete dict the native renderer reads."""
    if not isinstance(c, dict):
        _fail(f"{name} must be a dict, got {type(c).__name__}")
    typ = c.get("type")
    if typ not in PARAMS:
        _fail(f"{name}['type'] must be one of {sorted(PARAMS)}, got {typ!r}")
    params = PARAMS[typ]
    unknown = set(c) - set(params) - {"type", "weight", "name", "distribution", "factors", "normal"}
    if typ == "glossy":
        unknown.discard("masking")
    if unknown:
        _fail(f"{name}: unknown keys {sorted(unknown)} for a {typ} closure (allowed: {sorted(params)})")
    out = dict(_FIELDS)
    out["kind"] = KINDS[typ]
    out["weight"] = _rgb(c.get("weight", 1.0), f"{name}['weight']")
    out["inputs"], out["factors"] = [], []
    if typ == "principled_v2":
        dist = c.get("distribution", "MULTI_GGX")
        if dist not in DISTRIBUTIONS_V2:
            _fail(f"{name}['distribution'] must be one of {sorted(DISTRIBUTIONS_V2)} for a principled_v2 closure, "
                  f"got {dist!r}")
        out["multiscatter"] = DISTRIBUTIONS_V2[dist]
    elif c.get("distribution") == "SHARP" and typ in ("glossy", "glass", "refraction"):
        out["sharp"] = True  # Cycles 3.x's Sharp: a perfect mirror / refraction that Filter Glossy leaves
    if typ == "glossy":  # Cycles 4's Multiscatter GGX (energy preserving); any other distribution: GGX
        out["multiscatter"] = c.get("distribution") == "MULTI_GGX"
        masking = c.get("masking", "separable")
        if masking not in MASKINGS:
            _fail(f"{name}['masking'] must be one of {sorted(MASKINGS)}, got {masking!r}")
        out["height_correlated"] = MASKINGS[masking]
    for j, f in enumerate(c.get("factors") or []):
        fname = f"{name}['factors'][{j}]"
        if not isinstance(f, dict) or ("texture" not in f and "program" not in f):
            _fail(f"{fname} must be a dict {{'texture': index, 'channel': 'color' | 'alpha', 'invert': bool}} "
                  f"or {{'program': [ops], 'out': register, 'invert': bool}}")
        out["factors"].append([float(bool(f.get("invert", False)))] + _input_program(f, fname, textures, True))
    if c.get("normal") is not None:
        out["inputs"].append([float(TEXTURE_PARAMS["normal"])] +
                             _input_program(c["normal"], f"{name}['normal']", textures, False))
    for key, (field, default) in params.items():
        value = c.get(key, default)
        if isinstance(value, dict):
            if field not in TEXTURE_PARAMS:
                _fail(f"{name}['{key}'] cannot be read from a texture")
            out["inputs"].append([float(TEXTURE_PARAMS[field])] +
                                 _input_program(value, f"{name}['{key}']", textures, not isinstance(default, tuple)))
            continue
        if isinstance(default, tuple):
            out[field] = _rgb(value, f"{name}['{key}']")
        else:
            out[field] = _scalar(value, f"{name}['{key}']")
            if field in ("roughness", "metallic", "transmission", "alpha", "specular_tint", "sheen_tint",
                         "transmission_roughness", "clearcoat_roughness", "subsurface", "sheen_roughness") \
                    and not 0 <= out[field] <= 1:
                _fail(f"{name}['{key}'] must be in [0, 1], got {out[field]}")
            if field in ("ior", "coat_ior") and not out[field] > 0:
                _fail(f"{name}['{key}'] must be > 0, got {out[field]}")
            if field in ("specular", "sheen", "clearcoat", "strength") and out[field] < 0:
                _fail(f"{name}['{key}'] must be >= 0, got {out[field]}")
    return out


def normalize_closures(closures, count, textures=()):
    """A list of `count` closure lists (None or [] = the two-colour form) -> complete dicts."""
    if closures is None:
        return None
    if not isinstance(closures, (list, tuple)):
        _fail("materials['closures'] must be a list with one list of closures per material")
    if len(closures) != count:
        _fail(f"materials['closures'] has {len(closures)} entries for {count} materials")
    out = []
    for i, lst in enumerate(closures):
        if lst is None:
            lst = []
        if isinstance(lst, dict):
            lst = [lst]
        if not isinstance(lst, (list, tuple)):
            _fail(f"materials['closures'][{i}] must be a list of closure dicts")
        out.append([normalize_closure(c, f"materials['closures'][{i}][{j}]", textures) for j, c in enumerate(lst)])
    return out
