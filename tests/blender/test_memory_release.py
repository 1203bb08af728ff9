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
