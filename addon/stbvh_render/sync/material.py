"""Blender materials -> the renderer's closure lists (``stbvh.render`` materials format).

Table-driven: ``SHADERS`` maps each supported shader node to a closure type and its sockets to the
closure's keys; Mix Shader and Add Shader fold into closure weights. Anything the renderer does not
take is reported (material, node, input) through ``report(level, message)`` and the socket's
default value is used; a material is reported once per render. Kept apart from the mesh sync
(mesh.py), as Cycles' blender/ sync code keeps shaders (shader.cpp) apart from geometry.

:func:`translate` syncs ONE material (the viewport's update of a changed material);
:class:`MaterialTable` is the render's table of them, with the image table they share.
"""

import hashlib
import os
import shutil
import tempfile

from .. import compat
from . import nodes
from . import texture_nodes


# Closure keys that a node graph may drive (texture programs, run per shading point in the renderer),
# with the kind of value they take.
TEXTURABLE = {"color": "color", "base_color": "color", "roughness": "float", "metallic": "float",
              "specular": "float", "alpha": "float", "transmission": "float", "subsurface_color": "color",
              "emission": "color", "emission_strength": "float", "strength": "float",
              # Principled v2
              "specular_ior_level": "float", "transmission_weight": "float", "emission_color": "color"}


_FILE_EXT = {"PNG": ".png", "JPEG": ".jpg", "OPEN_EXR": ".exr", "OPEN_EXR_MULTILAYER": ".exr", "TARGA": ".tga",
             "TARGA_RAW": ".tga", "TIFF": ".tif", "HDR": ".hdr", "BMP": ".bmp", "WEBP": ".webp"}


# node type -> (closure type, {socket name: closure key})
SHADERS = {
    "BSDF_DIFFUSE": ("diffuse", {"Color": "color", "Roughness": "roughness"}),
    "BSDF_GLOSSY": ("glossy", {"Color": "color", "Roughness": "roughness"}),
    "BSDF_GLASS": ("glass", {"Color": "color", "Roughness": "roughness", "IOR": "ior"}),
    "BSDF_REFRACTION": ("refraction", {"Color": "color", "Roughness": "roughness", "IOR": "ior"}),
    "BSDF_TRANSPARENT": ("transparent", {"Color": "color"}),
    "EMISSION": ("emission", {"Color": "color", "Strength": "strength"}),
    "BSDF_PRINCIPLED": ("principled", {
        "Base Color": "base_color", "Metallic": "metallic", "Specular": "specular",
        "Specular Tint": "specular_tint", "Roughness": "roughness", "IOR": "ior",
        "Transmission": "transmission", "Transmission Roughness": "transmission_roughness",
        "Emission": "emission", "Emission Strength": "emission_strength", "Alpha": "alpha",
        "Sheen": "sheen", "Sheen Tint": "sheen_tint", "Clearcoat": "clearcoat",
        "Clearcoat Roughness": "clearcoat_roughness", "Subsurface": "subsurface",
        "Subsurface Color": "subsurface_color",
    }),
}

# Blender 4.x's Principled BSDF (v2: compat.is_principled_v2) -> Cycles 4's closure.
PRINCIPLED_V2 = ("principled_v2", {
    "Base Color": "base_color", "Metallic": "metallic", "Roughness": "roughness", "IOR": "ior", "Alpha": "alpha",
    "Subsurface Weight": "subsurface_weight", "Specular IOR Level": "specular_ior_level",
    "Specular Tint": "specular_tint", "Transmission Weight": "transmission_weight", "Coat Weight": "coat_weight", "Coat Roughness": "coat_roughness",
    "Coat IOR": "coat_ior", "Coat Tint": "coat_tint", "Sheen Weight": "sheen_weight",
    "Sheen Roughness": "sheen_roughness", "Sheen Tint": "sheen_tint", "Emission Color": "emission_color",
    "Emission Strength": "emission_strength",
})

# (node type, socket) -> (value that is exact, what the renderer does otherwise): approximations
# that are reported when the input is not at that value.
APPROXIMATED = {
    ("BSDF_DIFFUSE", "Roughness"): (0.0, "Oren-Nayar roughness is rendered as Lambert (roughness 0)"),
    ("BSDF_PRINCIPLED", "Subsurface"): (0.0, "random-walk subsurface scattering is approximated by "
                                             "blending Subsurface Color into the diffuse colour"),
    ("BSDF_PRINCIPLED", "Sheen"): (0.0, None),           # supported: Cycles 3.4's sheen lobe
    ("BSDF_PRINCIPLED", "Clearcoat"): (0.0, None),       # supported: GGX clearcoat
    ("BSDF_PRINCIPLED", "Anisotropic"): (0.0, "anisotropy is ignored (isotropic GGX)"),
    ("BSDF_GLOSSY", "Anisotropy"): (0.0, "anisotropy is ignored (isotropic GGX)"),
    # Principled v2 (Blender 4.x)
    ("BSDF_PRINCIPLED", "Subsurface Weight"): (0.0, "random-walk subsurface scattering is approximated by a "
                                                    "Lambert diffuse of the base colour"),
    ("BSDF_PRINCIPLED", "Transmission Weight"): (0.0, "transmission is approximated by single-scatter GGX glass "
                                                      "split by the Fresnel at the shading normal"),
    ("BSDF_PRINCIPLED", "Diffuse Roughness"): (0.0, "Oren-Nayar diffuse roughness is rendered as Lambert (0)"),
    ("BSDF_PRINCIPLED", "Thin Film Thickness"): (0.0, "thin-film iridescence is not rendered (ignored)"),
}


# Inputs that are never used, whatever their value; reported only when linked ("Normal" is used).
IGNORED_LINKED = {"Clearcoat Normal", "Tangent", "Weight", "Subsurface Radius", "Subsurface IOR",
                  "Subsurface Anisotropy", "Anisotropic Rotation", "Coat Normal", "Subsurface Scale", "Thin Film IOR"}


# Distributions rendered as single-scatter GGX; others besides GGX/sharp are reported.
_EXACT_DISTRIBUTIONS = {"GGX", "SHARP"}


class _Translator:
    def __init__(self, name, report, images=None, layout=None):
        self.name, self.report = name, report
        self.images = images  # ImageTable (None: textures are reported, not read)
        self.layout = layout if layout is not None else texture_nodes.AttributeLayout()
        self.closures = []
        self.attributes = set()  # corner attribute keys (kind, name) the programs read; ("uv", "") = default map
        self.normals = []        # (node name, program) of linked Normal inputs

    def warn(self, node, what):
        self.report("WARNING", "Material '%s', node '%s': %s" % (self.name, node.name, what))

    def value(self, node, sock):
        """A socket's value; a linked input is reported and its default used."""
        src = nodes.linked_node(sock)
        if src is not None:
            self.warn(node, "input '%s' is linked to a %s node, which STBVH does not evaluate yet; "
                            "its default value is used" % (sock.name, src.bl_idname))
        return nodes.socket_value(sock)

    def program(self, sock, want):
        """The texture program of a linked input (None if unlinked or it cannot be compiled; reported)."""
        if nodes.linked_node(sock) is None or self.images is None:
            return None
        prog, keys = texture_nodes.compile_input(sock, want, self.warn, self.images, self.layout)
        if prog is not None:
            self.attributes |= keys
        return prog

    def shader(self, sock, weight, factors=()):
        node = nodes.linked_node(sock)
        if node is None or weight <= 0.0:
            return
        if node.type == "MIX_SHADER":
            prog = self.program(node.inputs["Fac"], "float")
            if prog:
                self.shader(node.inputs[1], weight, factors + ({**prog, "invert": True},))
                self.shader(node.inputs[2], weight, factors + ({**prog, "invert": False},))
                return
            fac = self.value(node, node.inputs["Fac"]) if self.images is None else nodes.socket_value(node.inputs["Fac"])
            fac = min(max(float(fac), 0.0), 1.0)
            self.shader(node.inputs[1], weight * (1.0 - fac), factors)
            self.shader(node.inputs[2], weight * fac, factors)
        elif node.type == "ADD_SHADER":
            self.shader(node.inputs[0], weight, factors)
            self.shader(node.inputs[1], weight, factors)
        elif node.type in SHADERS:
            self.closure(node, weight, factors)
        else:
            colour = node.inputs.get("Color")
            col = nodes.socket_value(colour) if colour is not None and hasattr(colour, "default_value") else nodes.GREY
            self.warn(node, "%s is not supported; rendered as a Diffuse BSDF of its colour" % node.bl_idname)
            self.closures.append({"type": "diffuse", "color": col, "weight": weight, "name": node.name,
                                  "factors": list(factors)})

    def closure(self, node, weight, factors=()):
        typ, sockets = SHADERS[node.type]
        if node.type == "BSDF_PRINCIPLED" and compat.is_principled_v2():
            typ, sockets = PRINCIPLED_V2
        c = {"type": typ, "weight": weight, "name": node.name}
        if factors:
            c["factors"] = list(factors)
        for sock in node.inputs:
            key = sockets.get(sock.name)
            if sock.name == "Normal" and getattr(sock, "enabled", True) and nodes.linked_node(sock) is not None:
                prog = self.program(sock, "vector")
                if prog is None and self.images is None:
                    self.warn(node, "input 'Normal' is linked but not used here (default used)")
                if prog is not None:
                    c["normal"] = prog
                    self.normals.append((node.name, prog))
                continue
            if key is None:
                if sock.name in IGNORED_LINKED and nodes.linked_node(sock) is not None:
                    self.warn(node, "input '%s' is linked but not used by STBVH (default used)" % sock.name)
                    continue
                if (node.type, sock.name) in APPROXIMATED and hasattr(sock, "default_value"):
                    self.check_approximation(node, sock, self.value(node, sock))
                continue
            if not hasattr(sock, "default_value"):
                continue
            if key in TEXTURABLE and self.images is not None and nodes.linked_node(sock) is not None:
                prog = self.program(sock, TEXTURABLE[key])
                c[key] = prog if prog is not None else nodes.socket_value(sock)
                continue
            v = self.value(node, sock)
            if (node.type, sock.name) in APPROXIMATED:
                self.check_approximation(node, sock, v)
            c[key] = v
        dist = getattr(node, "distribution", None)
        if typ == "principled_v2":
            c["distribution"] = dist  # GGX and Multiscatter GGX are both rendered as Cycles 4 does
        elif typ == "glossy" and dist == "MULTI_GGX":
            c["distribution"] = dist  # Cycles 4's energy-preserving Multiscatter GGX (Blender 4's default)
            if compat.blender_version() < (4, 0, 0):
                self.warn(node, "Cycles 3's Multiscatter GGX (a random walk) is rendered as Cycles 4's "
                                "(single scattering with energy preservation)")
        elif dist is not None and dist not in _EXACT_DISTRIBUTIONS:
            what = ("Multiscatter GGX is approximated by single-scatter GGX (darker at high roughness: "
                    "about 0.3%% at roughness 0.2, 18-22%% at 0.6 for a white metal; tests/native/test_bsdf.cpp)" if dist.startswith("MULTI")
                    else "the %s distribution is rendered as GGX" % dist)
            self.warn(node, what)
            c["distribution"] = dist
        elif dist == "SHARP":
            c["distribution"] = dist  # 3.x: roughness 0, and Filter Glossy leaves it sharp
        if typ == "glossy" and compat.blender_version() >= (4, 0, 0):
            c["masking"] = "height_correlated"  # Cycles 4's GGX (3.x's is separable: the default)
        self.closures.append(c)

    def check_approximation(self, node, sock, v):
        exact, what = APPROXIMATED[(node.type, sock.name)]
        if what is not None and isinstance(v, float) and abs(v - exact) > 1e-6:
            self.warn(node, "input '%s' = %g: %s" % (sock.name, v, what))


#: File signatures of the formats a packed image is written as (its first bytes -> the file's extension).
_MAGIC = ((b"\xff\xd8\xff", ".jpg"), (b"\x89PNG\r\n\x1a\n", ".png"), (b"\x76\x2f\x31\x01", ".exr"),
          (b"#?RADIANCE", ".hdr"), (b"#?RGBE", ".hdr"), (b"II*\x00", ".tif"), (b"MM\x00*", ".tif"), (b"BM", ".bmp"))


def packed_extension(data, image):
    """The extension of a packed image's temporary file, from its bytes' signature (WebP: RIFF....WEBP), else
    from its file path, else from ``image.file_format`` (whose getter makes Blender decode the whole image
    into its cache, held for the rest of the render: 16 MB for a 2048x2048 texture, 100 MB on the parade,
    issue 21; so only for formats without a signature, e.g. Targa)."""
    for magic, ext in _MAGIC:
        if data.startswith(magic):
            return ext
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return ".webp"
    ext = os.path.splitext(image.filepath)[1].lower()
    if ext in set(_FILE_EXT.values()) | {".jpeg", ".tiff"}:
        return ext
    return _FILE_EXT.get(image.file_format, ".png")


class ImageTable:
    """The images a render reads, deduplicated, as the renderer's texture dicts. Packed images are
    written to a temporary file once (one file for packed images with the same bytes); generated images are read through ``image.pixels`` once and
    written with ``write_exr(path, pixels [H, W, 4] top-down)``. An image file that does not exist is
    :meth:`missing` (rendered magenta, as Cycles)."""

    def __init__(self, write_exr=None):
        self.textures = []
        self._index = {}
        self._files = {}
        self._packed = {}  # (BLAKE2 digest of a packed image's bytes, file format) -> its temporary file
        self._missing = set()  # name_full of images whose file does not exist
        self._write_exr = write_exr
        self._tmp = None

    def cleanup(self):
        """Remove the temporary files (packed and generated images); call after the render, also on
        error or cancel. Texture paths written before are invalid afterwards. Returns the folder
        removed (None if there was none)."""
        removed = self._tmp
        if removed is not None:
            shutil.rmtree(removed, ignore_errors=True)
            self._tmp = None
            self._files = {k: v for k, v in self._files.items() if v is None or not v.startswith(removed)}
            self._packed = {}
        return removed

    def _tmpdir(self):
        if self._tmp is None:
            self._tmp = tempfile.mkdtemp(prefix="stbvh_images_")
        return self._tmp

    def _file(self, image, warn):
        key = image.name_full
        if key in self._files:
            return self._files[key]
        path = None
        safe = "".join(ch if ch.isalnum() else "_" for ch in image.name)
        if image.packed_file is not None:
            data = bytes(image.packed_file.data)
            # Packed copies of one file (a model imported several times) share one temporary file, so the
            # renderer decodes and holds those texels once (issue 21: 15 packed images, 4 distinct, on the parade)
            ext = packed_extension(data, image)
            digest = (hashlib.blake2b(data, digest_size=16).digest(), ext)
            path = self._packed.get(digest)
            if path is None:
                path = self._packed[digest] = os.path.join(self._tmpdir(), safe + ext)
                with open(path, "wb") as f:
                    f.write(data)
            del data
        elif image.source == "FILE":
            import bpy
            path = bpy.path.abspath(image.filepath, library=image.library)
            if not os.path.isfile(path):
                warn("image '%s' file '%s' does not exist; it renders magenta (1, 0, 1), as in Cycles"
                     % (image.name, path))
                self._missing.add(key)
                path = None
        elif image.source == "GENERATED" and self._write_exr is not None:
            import numpy as np
            w, h = image.size
            px = np.empty(w * h * 4, np.float32)
            image.pixels.foreach_get(px)
            path = os.path.join(self._tmpdir(), safe + ".exr")
            self._write_exr(path, px.reshape(h, w, 4)[::-1].copy())
        else:
            warn("image '%s' (source %s) cannot be read; the input's default value is used" % (image.name, image.source))
        self._files[key] = path
        return path

    def missing(self, image):
        """Whether ``image`` (after :meth:`add`) is a file that does not exist: Cycles shows it magenta."""
        return image is not None and image.name_full in self._missing

    def add(self, node, warn):
        """Texture index of an Image Texture node (None if its image cannot be read; see :meth:`missing`)."""
        image = node.image
        path = self._file(image, warn)
        if path is None:
            return None
        cs = image.colorspace_settings.name
        if image.source == "GENERATED" and not image.is_float:
            cs = "sRGB"  # image.pixels of byte images are the stored (display-encoded) values
        desc = {"path": path, "colorspace": "sRGB" if cs == "sRGB" else "Non-Color",
                "interpolation": node.interpolation, "extension": getattr(node, "extension", "REPEAT"),
                "name": image.name}
        key = (desc["path"], desc["colorspace"], desc["interpolation"], desc["extension"])
        if key not in self._index:
            if cs not in ("sRGB", "Non-Color", "Linear", "Raw", "Linear Rec.709", "Filmic Log", "XYZ"):
                warn("image '%s' colour space %s is read as linear" % (image.name, cs))
            self._index[key] = len(self.textures)
            self.textures.append({k: v for k, v in desc.items()})
        return self._index[key]


def translate(mat, report, images=None, attributes=None, layout=None):
    """Closure list of a material datablock (None = the default grey material). ``images``: an
    ImageTable collecting the textures (None: linked inputs are reported, not compiled).
    ``attributes``: a set that receives the corner attribute keys (kind, name) its texture programs
    read (("uv", "") = the mesh's render UV map); ``layout``: the render's AttributeLayout."""
    if mat is None:
        return [{"type": "diffuse", "color": nodes.GREY}]
    name = mat.name_full
    if not mat.use_nodes or mat.node_tree is None:
        return [{"type": "diffuse", "color": tuple(float(c) for c in mat.diffuse_color[:3])}]
    t = _Translator(name, report, images, layout)
    out = nodes.output_node(mat.node_tree, "OUTPUT_MATERIAL")
    if out is None:
        report("WARNING", "Material '%s' has no Material Output node; rendered black" % name)
        return []
    for extra in ("Volume", "Displacement"):
        sock = out.inputs.get(extra)
        if nodes.linked_node(sock) is not None:
            t.warn(out, "input '%s' is linked; STBVH renders surfaces only (ignored)" % extra)
    t.shader(out.inputs["Surface"], 1.0)
    if len({repr(p) for _, p in t.normals}) > 1:
        report("WARNING", "Material '%s': closures %s have different Normal inputs; STBVH shades every "
                          "closure with the first one's" % (name, [n for n, _ in t.normals]))
    if attributes is not None:
        attributes.update(t.attributes)
    return t.closures


def summary(closures):
    """(albedo-like base colour, constant emission) of a closure list, for dumps and the viewport."""
    base, emit = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    for c in closures:
        w = c.get("weight", 1.0)
        def val(key, default):
            v = c.get(key, default)
            if isinstance(v, dict):  # computed per shading point: a mid value for dumps and the viewport
                return (0.5, 0.5, 0.5) if isinstance(default, tuple) else 0.5
            return v
        if c["type"] == "emission":
            col, s = val("color", (1.0, 1.0, 1.0)), val("strength", 1.0)
            emit = [e + w * x * s for e, x in zip(emit, col)]
        elif c["type"] in ("principled", "principled_v2"):
            col = val("base_color", nodes.GREY)
            base = [b + w * x for b, x in zip(base, col)]
            e = val("emission_color" if c["type"] == "principled_v2" else "emission", (0.0, 0.0, 0.0))
            s = val("emission_strength", 1.0)
            alpha = val("alpha", 1.0)
            emit = [a + w * (alpha[0] if isinstance(alpha, tuple) else alpha) * x * s for a, x in zip(emit, e)]
        elif c["type"] != "transparent":
            base = [b + w * x for b, x in zip(base, val("color", nodes.GREY))]
    return tuple(base), tuple(emit)


def _has_program(closure):
    return any(isinstance(v, dict) for v in closure.values()) or bool(closure.get("factors"))


class MaterialTable:
    """Global material list; maps per-object slots (material datablocks) to global indices (0 = the
    default grey). Each material is translated (and reported) once."""

    def __init__(self, report=None, write_exr=None):
        self.report = report or (lambda level, msg: print("STBVH %s: %s" % (level, msg)))
        self.images = ImageTable(write_exr)
        self.layout = texture_nodes.AttributeLayout()
        self.params = [self._entry(None)]
        self.index = {}

    @property
    def textures(self):
        """The renderer's texture dicts (materials["textures"])."""
        return self.images.textures

    def cleanup(self):
        """Remove the temporary image files (see ImageTable.cleanup); the folder removed or None."""
        return self.images.cleanup()

    def _entry(self, mat):
        attributes = set()
        closures = translate(mat, self.report, self.images, attributes, self.layout)
        base, emit = summary(closures)
        return {"name": mat.name_full if mat is not None else "<default>", "closures": closures,
                "base_color": base, "emission": emit, "attributes": attributes,
                "programs": any(_has_program(c) for c in closures)}

    def attributes(self, mesh):
        """(corner attribute keys, any texture program) of a mesh's materials."""
        keys, programs = set(), False
        for m in mesh.slots:
            p = self.params[self.get(m)]
            keys |= p["attributes"]
            programs |= p["programs"]
        return keys, programs

    def get(self, mat):
        """Global index of a material datablock (None = the default material)."""
        if mat is None:
            return 0
        key = mat.name_full
        i = self.index.get(key)
        if i is None:
            i = len(self.params)
            self.params.append(self._entry(mat))
            self.index[key] = i
        return i

    def update(self, mat):
        """Translate ONE changed material again in place (the viewport's material edit): True if done, False
        if the table does not hold it or its corner attributes or texture programs changed (the meshes'
        corner layout depends on them: the caller syncs the scene again)."""
        i = self.index.get(mat.name_full)
        if i is None:
            return False
        entry = self._entry(mat)
        old = self.params[i]
        if entry["attributes"] != old["attributes"] or entry["programs"] != old["programs"]:
            return False
        self.params[i] = entry
        return True

    def triangle_materials(self, mesh):
        """Global material index per triangle of a MeshArrays."""
        import numpy as np
        if not mesh.slots:
            return np.zeros(len(mesh.triangles), dtype=np.int32)
        lut = np.array([self.get(m) for m in mesh.slots], dtype=np.int32)
        idx = np.clip(mesh.material_index, 0, len(lut) - 1)
        return lut[idx]


def tangent_uv_maps(materials):
    """UV map names ('' = the render map) whose tangents the Normal Map nodes (tangent space) of
    `materials` (datablocks, None allowed) read: the mesh export computes only those."""
    names = set()
    for mat in materials:
        if mat is None or not mat.use_nodes or mat.node_tree is None:
            continue
        stack, seen = [mat.node_tree], set()
        while stack:
            tree = stack.pop()
            if tree.name_full in seen:
                continue
            seen.add(tree.name_full)
            for n in tree.nodes:
                if n.type == "NORMAL_MAP" and n.space == "TANGENT":
                    names.add(n.uv_map)
    return names
