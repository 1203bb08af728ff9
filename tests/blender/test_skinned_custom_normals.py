"""Custom split normals of several meshes skinned to one armature, against Cycles (issue 22).

The model (blend_scenes/skinned_hard_surface.py) has the property of the issue's character: boxes skinned to ONE
posed armature, each with custom split normals tilted 40 degrees off its flat faces, facing a sun. Measured as
test_shading_vs_cycles.py measures: 4x4 tile means, the tile RMSE against Cycles within 1.5x the two engines'
seed-to-seed noise, and here also the worst tile. The model is built directly and, as the issue's character came
to Blender, through Blender's own glTF exporter and importer.

The Cycles comparison stays on sharp frames: Cycles 3.4 drops custom normals as soon as deformation blur is on
(its 0.001-frame-shutter render differs from its own sharp one by tile RMSE 0.019 on the issue's model), so a
blurred Cycles render is no reference for them. STBVH keeps them with deformation blur: its render with a tiny
shutter equals its sharp render.
"""

import os

import bpy
import numpy as np
import pytest

import addon_testlib as lib
import skinned_hard_surface
from test_addon_engine import needs_renderer
from test_shading_vs_cycles import _render, _tile_means, bound, compare_with_cycles, grey_everything, \
    light_and_frame, tile_rmse

WORST_TILE = 0.05  # the "tiles off by > 0.05": none may be


def skinned_model(tmp_path, roundtrip=False, meshes=4):
    """The test model, grey, under a sun, framed from the front; motion blur off."""
    sc = lib.fresh_scene()
    skinned_hard_surface.build(sc, meshes)
    if roundtrip:
        skinned_hard_surface.roundtrip(sc, os.path.join(str(tmp_path), "skinned_hard_surface.glb"))
    grey_everything(sc)
    cam = light_and_frame(sc)
    frame_deformed(sc, cam)
    sc.render.use_motion_blur = False
    return sc


def frame_deformed(sc, cam):
    """Aim ``cam`` (from the front, -Y, slightly above) so that the posed meshes fill the frame (the objects'
    bound boxes are those of the rest pose)."""
    from mathutils import Vector
    dg = bpy.context.evaluated_depsgraph_get()
    pts = []
    for ob in _meshes(sc):
        ev = ob.evaluated_get(dg)
        me = ev.to_mesh()
        pts += [ev.matrix_world @ v.co for v in me.vertices]
        ev.to_mesh_clear()
    lo = Vector([min(p[i] for p in pts) for i in range(3)])
    hi = Vector([max(p[i] for p in pts) for i in range(3)])
    centre, size = (lo + hi) / 2, max(hi - lo)
    cam.location = centre + Vector((0.3 * size, -2.4 * size, 0.3 * size))
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()


def corner_normal_tilt(ob):
    """Mean angle in degrees between the evaluated mesh's corner normals and their faces' normals."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    me = ev.to_mesh()
    try:
        if hasattr(me, "calc_normals_split"):  # Blender < 4.1: loops[].normal after this; 4.1+: corner_normals
            me.calc_normals_split()
        corner = [tuple(c.vector) for c in me.corner_normals] if hasattr(me, "corner_normals") else \
            [tuple(l.normal) for l in me.loops]
        angles = [np.degrees(np.arccos(np.clip(np.dot(corner[li], tuple(p.normal)), -1.0, 1.0)))
                  for p in me.polygons for li in p.loop_indices]
    finally:
        ev.to_mesh_clear()
    return float(np.mean(angles))


def _meshes(sc):
    return [ob for ob in sc.objects if ob.type == "MESH"]


@needs_renderer
# The glTF model has edge-on faces whose custom normal faces away from the camera (N.V = -0.06): Cycles 3.4 tilts
# such a diffuse normal (ensure_valid_reflection), 4.x does not, and STBVH follows each (compat.tilts_diffuse_normals).
@pytest.mark.parametrize("roundtrip", [False, True], ids=["built", "gltf"])
def test_skinned_custom_normals_match_cycles(tmp_path, roundtrip):
    sc = skinned_model(tmp_path, roundtrip)
    obs = _meshes(sc)
    assert len(obs) >= 3 and all(ob.data.has_custom_normals for ob in obs)
    for ob in obs:  # the property: Blender's own (evaluated) corner normals are far off the flat faces
        assert corner_normal_tilt(ob) > 30.0, (ob.name, corner_normal_tilt(ob))
    rigs = {m.object.name for ob in obs for m in ob.modifiers if m.type == "ARMATURE"}
    assert len(rigs) == 1, rigs  # several meshes on ONE armature
    err, noise, ours, ref = compare_with_cycles(sc, tmp_path, "skinned_custom_normals_%s" % (
        "gltf" if roundtrip else "built"))
    diff = np.abs(_tile_means(ours) - _tile_means(ref))
    worst, off = float(diff.max()), int((diff.max(axis=-1) > WORST_TILE).sum())
    print("skinned custom normals (%s): tiles off by > %.2f: %d of %d" % (
        "glTF" if roundtrip else "built", WORST_TILE, off, diff.shape[0] * diff.shape[1]))
    assert err <= bound(noise), (err, noise)
    assert worst <= WORST_TILE, worst


@needs_renderer
def test_skinned_custom_normals_kept_with_deformation_blur(tmp_path):
    """STBVH's render with deformation blur and a tiny shutter is its sharp render (Cycles 3.4's is not)."""
    sc = skinned_model(tmp_path)
    sharp = _render(sc, "STBVH", str(tmp_path / "sharp.exr"))
    sc.render.use_motion_blur, sc.render.motion_blur_shutter = True, 0.002
    for ob in _meshes(sc):
        lib.fixed(ob, 3)
    tiny = _render(sc, "STBVH", str(tmp_path / "tiny.exr"))
    print("skinned custom normals: tiny shutter vs sharp %.6f" % tile_rmse(tiny, sharp))
    assert tile_rmse(tiny, sharp) < 2e-4
