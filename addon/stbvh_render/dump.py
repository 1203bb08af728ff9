"""Scene dumps (the Dump Scene operator, blend_scenes/dump_scene.py): the current frame exported and
written in the renderer's dump format, outside render() (the scene's own frame_set, frame restored).
"""

import importlib

from . import errors
from . import native
from .sync import scene as scene_sync


def scene_frame_setter(scene):
    """frame_set for use outside render(): scene.frame_set (the frame is restored by the sampler)."""
    def frame_set(frame, subframe=0.0):
        scene.frame_set(int(frame), subframe=float(subframe))
    return frame_set


def dump_scene(scene, depsgraph, path, report=None):
    """Export the current frame and write it in the renderer's dump format; returns a summary."""
    ex = scene_sync.export_frame(depsgraph, scene_frame_setter(scene), report=report, write_exr=native.write_exr)
    stbvh = native.import_stbvh()
    try:
        render_dump = importlib.import_module(stbvh.__name__ + ".render_dump")
    except ImportError as e:
        raise errors.RenderError("This build of stbvh has no scene dump support (%s)" % e) from e
    ex.settings.update(scene_sync.render_settings(scene, depsgraph.view_layer))
    camera, materials, lights, settings = native.renderer_inputs(ex)
    geoms = []
    for g in ex.geometries:
        d = {"type": g["type"], "indices": g["triangles"], "materials": g["materials"],
             "time_range": g["time_range"], "name": g["name"], "radii": g["radii"],
             "visibility": g.get("visibility")}
        if "instance" in g:  # object space plus the transform samples, as the render builds it
            p = ex.prototypes[g["instance"]["prototype"]]
            d.update(positions=p["positions"], normals=p["normals"], uvs=p.get("uvs"),
                     transforms=g["instance"]["matrices"])
        else:
            d.update(positions=g["positions"], normals=g.get("normals"), uvs=g.get("uvs"))
        geoms.append(d)
    s = scene.stbvh
    render_dump.save_dump(path, geoms, camera, materials, lights, settings,
                          build={"method": s.bvh_method, "width": int(s.bvh_width)})
    return scene_sync.steps_summary(ex)
