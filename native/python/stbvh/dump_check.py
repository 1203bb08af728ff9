"""Checks a scene dump (.npz) before numpy reads any array, so a malformed or hostile file gives a
``ValueError`` naming the key, never a crash or a huge allocation (numpy allocates an array's full
declared shape before reading its data).

Every member must be a ``.npy`` without pickles whose declared bytes match the zip entry's size
(zipfile stops and checks the CRC at that size, so it bounds what decompression produces), whose dtype
kind is the one its key needs (keys the loader does not read may be any plain dtype), and the sum of all declared bytes must stay under ``max_bytes``.
The required keys must be present for ``geometry_count`` geometries.
"""

import json
import zipfile
import zlib

import numpy as np

# dtype kinds per key: f float, iu integer, U text
_KINDS = {"format": "U", "geometry_count": "iu", "camera_json": "U", "camera_transforms": "f",
          "materials_base_color": "f", "materials_emission": "f", "lights_json": "U", "settings_json": "U",
          "build_json": "U", "materials_closures_json": "U", "materials_textures_json": "U"}
_GEOM_KINDS = {"type": "U", "positions": "f", "indices": "iu", "time_range": "f", "materials": "iu",
               "radii": "f", "normals": "f", "visibility": "iu", "uvs": "f", "name": "U", "transforms": "f"}
_REQUIRED = ("format", "geometry_count", "camera_json", "camera_transforms", "materials_base_color",
             "materials_emission", "lights_json", "settings_json")
_GEOM_REQUIRED = ("type", "positions", "indices", "time_range")

#: Default cap on the dump's total declared array bytes.
DEFAULT_MAX_BYTES = 4 << 30


def _kind_for(key):
    if key in _KINDS:
        return _KINDS[key]
    if key.startswith("geom") and "_" in key:
        idx, _, field = key[4:].partition("_")
        if idx.isdigit() and field in _GEOM_KINDS:
            return _GEOM_KINDS[field]
    return None


def _header(zf, info, key):
    with zf.open(info) as f:
        try:
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
            elif version == (2, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
            else:
                raise ValueError(f"unsupported .npy version {version}")
            return shape, dtype, f.tell()
        except ValueError as e:
            raise ValueError(f"dump key {key!r}: not a valid .npy array ({e})") from None


def _verify(zf, info):
    """Decompress the member in 1 MiB chunks to its end, where zipfile checks the CRC (corruption found here,
    not later inside numpy)."""
    with zf.open(info) as f:
        while f.read(1 << 20):
            pass


def check_archive(path, max_bytes=DEFAULT_MAX_BYTES):
    """Raise ValueError unless `path` is a well-formed dump (see the module docstring)."""
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as e:
        raise ValueError(f"{path}: not a scene dump (.npz zip archive): {e}") from None
    with zf:
        infos = {}
        total = 0
        for info in zf.infolist():
            if not info.filename.endswith(".npy"):
                raise ValueError(f"{path}: unexpected member {info.filename!r} (a dump holds only .npy arrays)")
            key = info.filename[:-4]
            kind = _kind_for(key) or "biufcUS"  # keys load_dump does not read: any plain dtype, sizes still checked
            try:
                shape, dtype, header_len = _header(zf, info, key)
                _verify(zf, info)
            except (zipfile.BadZipFile, zlib.error, OSError, EOFError, RuntimeError, NotImplementedError) as e:
                raise ValueError(f"{path}: key {key!r} cannot be read: {e}") from None
            if dtype.hasobject or dtype.kind not in kind:
                raise ValueError(f"{path}: key {key!r} must have dtype kind {' or '.join(kind)}, got {dtype}")
            nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
            if header_len + nbytes != info.file_size:
                raise ValueError(f"{path}: key {key!r} declares shape {shape} ({nbytes} bytes) but holds "
                                 f"{info.file_size - header_len} bytes")
            total += nbytes
            if total > max_bytes:
                raise ValueError(f"{path}: arrays total more than {max_bytes} bytes (at key {key!r})")
            infos[key] = (shape, dtype)
        if "format" not in infos:
            raise ValueError(f"{path}: not an stbvh dump (missing key 'format')")
        for key in _REQUIRED:
            if key not in infos:
                raise ValueError(f"{path}: missing key {key!r}")
        shape, _ = infos["geometry_count"]
        if shape != ():
            raise ValueError(f"{path}: geometry_count must be a scalar, got shape {shape}")
        with zf.open("geometry_count.npy") as f:
            count = int(np.lib.format.read_array(f, allow_pickle=False))  # verified above: a few bytes
        if count < 0 or count > len(infos):
            raise ValueError(f"{path}: geometry_count = {count} does not match the archive ({len(infos)} keys)")
        for i in range(count):
            for field in _GEOM_REQUIRED:
                if f"geom{i}_{field}" not in infos:
                    raise ValueError(f"{path}: missing key 'geom{i}_{field}' (geometry_count = {count})")
        for key, (shape, _) in infos.items():
            if _kind_for(key) == "U" and shape != ():
                raise ValueError(f"{path}: key {key!r} must be a string scalar, got shape {shape}")


def load_json(z, key, kind):
    """The JSON text stored under `key` of an open dump, which must decode to `kind` (dict or list)."""
    value = json.loads(str(z[key]))
    if not isinstance(value, kind):
        raise ValueError(f"dump key {key!r} must hold a JSON {kind.__name__}, got {type(value).__name__}")
    return value
