"""Blender never goes down (issue 10), in real Blender 3.4: NaN in an animated camera or light value, an
object without polygons, 10,000 objects, Esc in every phase (export, build, render), an exception in the
middle of a progressive render, a scene over the memory limit. Each case: a clear report (engine.LAST and
the operator's ERROR), Blender alive (the next render in the same session works), and the output file is
written only if the frame finished. What Cycles does in the same case is noted per test."""

import math
import os

import bpy
import pytest

import addon_testlib as lib
import scene_lib
from test_addon_engine import _engine, _native, needs_renderer, run_render, simple_scene


def _render_to(sc, path):
    sc.render.image_settings.file_format = "PNG"
    sc.render.filepath = str(path)
    return run_render(write_still=True)


def _alive_afterwards(tmp_path):
    """The same session renders a good frame and writes it."""
    sc = simple_scene()
    out = tmp_path / "after.png"
    assert _render_to(sc, out) is None
    assert _engine().LAST["status"] == "finished" and out.exists()


@needs_renderer
def test_nan_in_animated_camera_lens_is_reported(tmp_path):
    """A NaN keyframe on the lens: Blender evaluates lens = NaN. Cycles renders garbage/black silently."""
    sc = simple_scene()
    cam = sc.camera.data
    cam.lens = 35.0
    cam.keyframe_insert("lens", frame=1)
    scene_lib.action_fcurves(cam)[0].keyframe_points[0].co[1] = float("nan")
    sc.frame_set(1)
    out = tmp_path / "nan_cam.png"
    err = _render_to(sc, out)
    last = _engine().LAST
    assert last["status"] == "error" and err is not None, last
    assert "lens" in last["error"], last["error"]
    assert not out.exists()
    _alive_afterwards(tmp_path)


@needs_renderer
def test_nan_in_animated_light_energy_is_reported(tmp_path):
    """A light whose energy is animated to NaN. Cycles: the light contributes NaN pixels (fireflies/black)."""
    sc = simple_scene()
    sun = bpy.data.objects["Sun"].data
    sun.keyframe_insert("energy", frame=1)
    scene_lib.action_fcurves(sun)[0].keyframe_points[0].co[1] = float("nan")
    sc.frame_set(1)
    out = tmp_path / "nan_light.png"
    err = _render_to(sc, out)
    last = _engine().LAST
    if last["status"] == "finished":  # a light that is skipped with a warning is also a clear outcome
        assert any("Sun" in m for _, m in last["reports"]), last["reports"]
        assert out.exists()
    else:
        assert last["status"] == "error" and err is not None and "energy" in last["error"], last
        assert not out.exists()
    _alive_afterwards(tmp_path)


@needs_renderer
def test_object_without_polygons_renders_the_rest(tmp_path):
    """A mesh of loose vertices and edges only. Cycles skips it silently."""
    sc = simple_scene()
    me = bpy.data.meshes.new("Loose")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1), (1, 2)], [])
    sc.collection.objects.link(bpy.data.objects.new("Loose", me))
    out = tmp_path / "loose.png"
    assert _render_to(sc, out) is None
    last = _engine().LAST
    assert last["status"] == "finished" and out.exists()
    assert "Loose" not in last["steps"] or last["steps"]["Loose"] >= 1


@needs_renderer
def test_10000_objects(tmp_path):
    """10,000 small cubes sharing one mesh. Cycles renders them (its export takes seconds)."""
    sc = simple_scene()
    base = bpy.data.objects["Lamp"].data
    coll = sc.collection
    for i in range(10_000):
        ob = bpy.data.objects.new("C%d" % i, base)
        ob.location = ((i % 100) * 0.05 - 2.5, 1.0 + (i // 100) * 0.05, -0.8)
        ob.scale = (0.01, 0.01, 0.01)
        coll.objects.link(ob)
    out = tmp_path / "many.png"
    assert _render_to(sc, out) is None
    last = _engine().LAST
    assert last["status"] == "finished" and out.exists()
    st = last["stats"]["accel"]
    # The cubes share the lamp's emissive mesh: one prototype, the lamp and 10,000 cubes its instances (each
    # a light-set entry).
    assert st["prototypes"] == 1 and st["instances"] == 10_001, st


@needs_renderer
@pytest.mark.parametrize("phase", ["Sampling motion", "Building BVH", "Rendering"])
def test_esc_in_every_phase(tmp_path, phase):
    """Esc (test_break) as soon as `phase` starts. Cycles stops and keeps what it has; nothing is written."""
    engine = _engine()
    sc = simple_scene(samples=256)
    seen = []

    def esc():
        current = engine.LAST["stats"].get("phase", "")
        seen.append(current)
        return current.startswith(phase)
    engine.TEST_BREAK = esc
    try:
        out = tmp_path / "esc.png"
        _render_to(sc, out)
    finally:
        engine.TEST_BREAK = None
    assert any(p.startswith(phase) for p in seen), (phase, sorted(set(seen)))
    assert engine.LAST["status"] == "cancelled", engine.LAST
    assert engine.LAST["error"] is None
    _alive_afterwards(tmp_path)


@needs_renderer
def test_exception_in_the_middle_of_a_progressive_render(tmp_path, monkeypatch):
    """The renderer raises after its first progressive pass. Cycles has no such path (a C++ crash kills Blender)."""
    engine = _engine()
    addon_native = _native()
    stbvh = addon_native.import_stbvh()
    real = stbvh.rendering.render_full

    def failing(accel, camera, materials, lights, settings, progress=None, **kw):
        calls = [0]

        def wrapped(fraction, image):
            calls[0] += 1
            if calls[0] == 2:
                raise RuntimeError("injected failure mid-render")
            return progress(fraction, image)
        return real(accel, camera, materials, lights, dict(settings, pass_seconds=1e-3), progress=wrapped, **kw)
    monkeypatch.setattr(stbvh.rendering, "render_full", failing)
    sc = simple_scene(samples=64)
    out = tmp_path / "mid.png"
    err = _render_to(sc, out)
    monkeypatch.undo()
    last = engine.LAST
    assert last["status"] == "error" and "injected failure" in last["error"], last
    assert err is not None and "injected failure" in err
    assert not out.exists()
    _alive_afterwards(tmp_path)


@needs_renderer
def test_scene_over_the_memory_limit_is_refused(tmp_path, monkeypatch):
    """Memory Limit (render setting) below the estimate: MemoryError with estimate and limit, reported.
    Cycles has no limit: an oversized scene is killed by the OOM killer (Blender and unsaved work lost)."""
    engine = _engine()
    addon_native = _native()
    monkeypatch.setattr(addon_native, "memory_limit_bytes", lambda percent: 1000)
    sc = simple_scene()
    out = tmp_path / "mem.png"
    err = _render_to(sc, out)
    last = engine.LAST
    assert last["status"] == "error" and "MemoryError" in last["error"], last
    assert "estimated" in last["error"] and "memory limit" in last["error"]
    assert err is not None and not out.exists()
    assert sc.stbvh.memory_limit == 50  # the render setting's default: half of the machine's memory
    monkeypatch.undo()
    _alive_afterwards(tmp_path)


@needs_renderer
def test_film_over_the_memory_limit_is_refused(tmp_path, monkeypatch):
    """A small scene (a few KiB to build) at 1024 x 1024: the film alone (48 MiB: 4 floats x 3 copies per pixel)
    exceeds an 8 MiB limit, refused before any pixel is allocated and nothing written. Cycles has no limit."""
    engine = _engine()
    addon_native = _native()
    monkeypatch.setattr(addon_native, "memory_limit_bytes", lambda percent: 8 << 20)
    sc = simple_scene(res=(1024, 1024), samples=1)
    out = tmp_path / "film.png"
    err = _render_to(sc, out)
    last = engine.LAST
    assert last["status"] == "error" and "MemoryError" in last["error"], last
    assert "render refused" in last["error"] and "film 1024 x 1024" in last["error"], last["error"]
    assert last["stats"]["accel"]["primitives"] > 0  # the build passed the same limit
    assert err is not None and not out.exists()
    monkeypatch.undo()
    _alive_afterwards(tmp_path)


def test_native_module_built_for_another_python_is_reported(tmp_path, monkeypatch):
    """A _native module this Python cannot initialise (as one built for another Python version: ImportError
    at import, here a shared object without PyInit__native_*), both on sys.path and bundled: an error naming
    the import failure, and Blender lives. Cycles: built into Blender, no such case."""
    import shutil
    import sys

    import stbvh
    engine = _engine()
    pkg = tmp_path / "stbvh"
    shutil.copytree(os.path.dirname(stbvh.__file__), pkg)
    cpu = next(f for f in os.listdir(pkg) if f.startswith("_cpu"))
    natives = [f for f in os.listdir(pkg) if f.startswith("_native_")]
    assert natives
    for f in natives:
        shutil.copy(pkg / cpu, pkg / f)  # a valid shared object, but not this module
    before = {k for k in sys.modules if k == "stbvh" or k.startswith("stbvh.")}
    for k in before:
        monkeypatch.delitem(sys.modules, k)
    monkeypatch.setitem(sys.modules, engine.__package__ + ".stbvh", None)  # the bundled copy: unimportable
    monkeypatch.setattr(sys, "path", [str(tmp_path)] + sys.path)
    try:
        simple_scene()
        err = run_render()
        assert engine.LAST["status"] == "error", engine.LAST
        assert "native module" in engine.LAST["error"] and "PyInit__native_" in engine.LAST["error"], engine.LAST
        assert err is not None
    finally:
        for k in [k for k in sys.modules if (k == "stbvh" or k.startswith("stbvh.")) and k not in before]:
            del sys.modules[k]
        monkeypatch.undo()
    _alive_afterwards(tmp_path)
