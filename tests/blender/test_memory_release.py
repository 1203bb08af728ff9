"""Memory of a final render (issue 21 item 6): what the add-on does not hold twice.

- Packed images with the same bytes (a model imported several times) are written to one temporary file and
  become one texture, so the renderer decodes and holds their texels once.
- ``native.build_accel(release=True)`` (the final render's build) drops each exported array once the native
  scene holds its copy: the instances' tracks, the prototypes' arrays and the baked positions; what the render
  still reads stays. Without ``release`` (the viewport, dumps) nothing is dropped.
"""

import os
from types import SimpleNamespace

import bpy
import pytest

import addon_testlib as lib
from test_addon_engine import needs_renderer
from test_instancing import export, wheel_scene
from test_materials_cycles import checker_image


def _node(image):
    return SimpleNamespace(image=image, interpolation="Linear", extension="REPEAT")


def test_packed_copies_of_one_image_share_one_file_and_one_texture():
    from stbvh_render.sync import material
    lib.fresh_scene()
    a = checker_image("mr_a", packed=True)
    b = bpy.data.images.load(a.filepath_raw, check_existing=False)  # a second import of the same file
    b.pack()
    c = checker_image("mr_c", n=8, packed=True)  # other bytes
    assert bytes(a.packed_file.data) == bytes(b.packed_file.data) != bytes(c.packed_file.data)
    warnings = []
    table = material.ImageTable()
    try:
        ia, ib, ic = (table.add(_node(im), warnings.append) for im in (a, b, c))
        assert ia == ib != ic
        assert len(table.textures) == 2
        paths = {t["path"] for t in table.textures}
        assert len(paths) == 2 and all(os.path.isfile(p) for p in paths)
        assert len(os.listdir(os.path.dirname(next(iter(paths))))) == 2  # one file per distinct content
        assert warnings == []
    finally:
        table.cleanup()


@pytest.mark.parametrize("fmt, ext", [("PNG", ".png"), ("JPEG", ".jpg"), ("OPEN_EXR", ".exr")])
def test_a_packed_image_is_written_without_blender_decoding_it(fmt, ext):
    """The temporary file's type comes from the packed bytes: ``image.file_format`` would make Blender decode
    the whole image into its cache for the rest of the render (16 MB for a 2048x2048 texture)."""
    from stbvh_render.sync import material
    lib.fresh_scene()
    src = checker_image("mr_fmt", n=8)
    src.file_format = fmt
    src.filepath_raw = os.path.splitext(src.filepath_raw)[0] + ext
    src.save()
    img = bpy.data.images.load(src.filepath_raw, check_existing=False)
    img.pack()
    img.filepath_raw = ""  # as the glTF importer leaves embedded images: no name to go by
    assert img.packed_file is not None and not img.has_data  # nothing decoded yet
    table = material.ImageTable()
    try:
        table.add(_node(img), lambda what: pytest.fail(what))
        path = table.textures[0]["path"]
        assert path.endswith(ext) and os.path.isfile(path)
        with open(path, "rb") as f:
            assert f.read() == bytes(img.packed_file.data)
        assert not img.has_data  # the sync did not make Blender decode it
    finally:
        table.cleanup()


def test_packed_extension_reads_the_signature_then_the_path():
    from stbvh_render.sync import material
    none = SimpleNamespace(filepath="", file_format="TARGA")
    assert material.packed_extension(b"\xff\xd8\xff\xe0rest", none) == ".jpg"
    assert material.packed_extension(b"\x89PNG\r\n\x1a\nrest", none) == ".png"
    assert material.packed_extension(b"RIFF\0\0\0\0WEBPVP8 ", none) == ".webp"
    assert material.packed_extension(b"#?RADIANCE\n", none) == ".hdr"
    assert material.packed_extension(b"\0\0\2\0", SimpleNamespace(filepath="//t/a.TGA", file_format="PNG")) == ".tga"
    assert material.packed_extension(b"\0\0\2\0", none) == ".tga"  # no signature, no path: file_format


@needs_renderer
def test_build_with_release_drops_what_the_native_scene_copied():
    from stbvh_render import native
    stbvh = native.import_stbvh()
    sc = wheel_scene()
    ex = export(sc)
    wheel = next(g for g in ex.geometries if g["name"] == "Wheel")
    floor = next(g for g in ex.geometries if g["name"] == "Floor")
    assert "instance" in wheel and "instance" not in floor

    kept = native.build_accel(stbvh, ex)  # without release (viewport, dumps): everything stays
    assert ex.prototypes[0]["positions"] is not None and floor["positions"] is not None
    assert wheel["positions"].shape[0] == 3  # still baked on demand

    ex = export(sc)
    wheel = next(g for g in ex.geometries if g["name"] == "Wheel")
    floor = next(g for g in ex.geometries if g["name"] == "Floor")
    released = native.build_accel(stbvh, ex, release=True)
    assert ex.prototypes[0]["positions"] is None and ex.prototypes[0]["normals"] is None
    assert floor["positions"] is None
    with pytest.raises(KeyError, match="not kept after the native build"):
        wheel["positions"]
    # what the render reads stays, and the two builds are the same scene
    assert floor["triangles"] is not None and wheel["instance"]["matrices"].shape == (3, 4, 4)
    for key in ("instances", "transform_samples", "prototypes"):
        assert dict(released.stats)[key] == dict(kept.stats)[key]
