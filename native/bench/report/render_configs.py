"""Inside ``blender -b scene.blend --python render_configs.py -- plan.json out_dir``: render every job
of one scene through the add-on (or Cycles) and keep its image and figures, in one Blender process:
the equal-samples jobs, then the equal-time jobs (their samples come from the first jobs' times),
then, if the plan asks, the convergence jobs and the crop grid's renders.

A job is a dict: name, engine ("STBVH" or "CYCLES"), samples, motion_blur (bool), and the motion
setting: ``steps`` (the add-on's Override Steps: every moving object and the camera), ``auto`` (every
mesh object set to Auto with this tolerance in world units), or ``cycles_steps`` (every object's
Cycles motion_steps); ``method`` is the add-on's BVH method (stbvh, per_segment); ``seed`` (0);
``bake`` (False): rigid objects baked at their vertex steps instead of instanced (Instance Rigid Objects off).
Writes ``<name>.npy`` (float32 [H, W, 4], rows top-down) and ``<name>.json``: wall seconds of the
whole render call and, for STBVH, the add-on's ``engine.LAST`` figures (steps per object, BVH bytes,
build and render seconds).
"""
import json
import os
import sys
import time

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
for _p in (os.environ.get("STBVH_PYTHON_DIR"), os.path.join(ROOT, "build", "python")):
    if _p and os.path.isdir(os.path.join(_p, "stbvh")):  # the build's module, as addon/register.py
        sys.path.insert(0, _p)
        break
sys.path.insert(0, os.path.join(ROOT, "addon"))
sys.path.insert(0, HERE)

import jobs  # noqa: E402
from modes import AUTO_TOLERANCES, cycles_steps_count  # noqa: E402


def ensure_addon():
    import stbvh_render
    if not hasattr(bpy.types.Scene, "stbvh"):
        stbvh_render.register()
    return stbvh_render


def meshes(scene):
    return [ob for ob in scene.objects if ob.type in ("MESH", "CURVES")]


def snapshot(scene):
    """Each mesh's own step settings, restored before every job so jobs do not leak into each other."""
    return {ob.name: (ob.stbvh.steps_mode, ob.stbvh.auto_tolerance, ob.stbvh.auto_tolerance_unit,
                      ob.stbvh.auto_max_steps) for ob in meshes(scene)}


def restore(scene, saved):
    for ob in meshes(scene):
        s = ob.stbvh
        s.steps_mode, s.auto_tolerance, s.auto_tolerance_unit, s.auto_max_steps = saved[ob.name]


def configure_stbvh(scene, job):
    s = scene.stbvh
    s.samples = job["samples"]
    s.seed = job.get("seed", 0)
    s.threads = 0
    s.bvh_method = job.get("method", "stbvh")
    s.instance_rigid = not job.get("bake", False)
    s.override_steps = 0
    if job.get("steps"):
        s.override_steps = job["steps"]
    if job.get("auto"):
        for ob in meshes(scene):
            ob.stbvh.steps_mode = "AUTO"
            ob.stbvh.auto_tolerance = job["auto"]
            ob.stbvh.auto_tolerance_unit = "WORLD"
            ob.stbvh.auto_max_steps = job.get("dense", 65)


def configure_cycles(scene, job):
    """The conventions note's recipe (denoise, adaptive and clamps off; same bounces and filter)."""
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = job["samples"]
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.max_bounces = 12
    c.diffuse_bounces = scene.stbvh.max_bounces
    c.pixel_filter_type = "BLACKMAN_HARRIS"
    c.filter_width = 1.5
    c.seed = job.get("seed", 0)
    for ob in scene.objects:
        if hasattr(ob, "cycles"):
            ob.cycles.motion_steps = job.get("cycles_steps", 1)
            ob.cycles.use_motion_blur = True
            ob.cycles.use_deform_motion = True


def render(scene, job, out_dir, saved):
    restore(scene, saved)
    scene.render.use_motion_blur = bool(job.get("motion_blur", True))
    scene.render.threads_mode = "AUTO"
    scene.view_settings.view_transform = "Standard"
    if job["engine"] == "CYCLES":
        configure_cycles(scene, job)
    else:
        scene.render.engine = "STBVH"
        configure_stbvh(scene, job)
    im = scene.render.image_settings
    im.file_format, im.color_depth, im.color_mode = "OPEN_EXR", "32", "RGBA"
    exr = os.path.join(out_dir, job["name"] + ".exr")
    scene.render.filepath = exr
    from stbvh_render import engine
    engine.LAST.clear()
    t0 = time.perf_counter()
    assert bpy.ops.render.render(write_still=True) == {"FINISHED"}
    wall = time.perf_counter() - t0
    rec = {"job": job, "wall_seconds": wall}
    if job["engine"] == "STBVH":
        if engine.LAST.get("status") != "finished":
            raise SystemExit("render %s: %s" % (job["name"], engine.LAST.get("error")))
        st = engine.LAST["stats"]
        acc = st.get("accel", {})
        # both levels: the top tree, plus (instanced rigid objects) prototypes and the instances' transform data
        bvh = acc.get("bytes", 0) + acc.get("prototype_bytes", 0) + acc.get("instance_bytes", 0)
        rec.update(steps=dict(engine.LAST["steps"]), bvh_bytes=bvh,
                   build_seconds=acc.get("build_seconds"), render_seconds=st.get("render_seconds"),
                   instances=acc.get("instances", 0))
    img = bpy.data.images.load(exr)
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    os.remove(exr)
    np.save(os.path.join(out_dir, job["name"] + ".npy"), px.reshape(h, w, 4)[::-1])
    with open(os.path.join(out_dir, job["name"] + ".json"), "w") as f:
        json.dump(rec, f)
    print("bench: %-28s %6.2fs" % (job["name"], wall), flush=True)
    return rec


def curve_settings(results):
    """Auto at the middle tolerance; Cycles at the fewest motion_steps giving at least Auto's steps."""
    tol = AUTO_TOLERANCES[len(AUTO_TOLERANCES) // 2]
    most = max(list(results["auto_%g" % tol]["steps"].values()) + [2])
    k = next((k for k in range(1, 8) if cycles_steps_count(k) >= most), 7)
    return tol, k


def main():
    plan_path, out_dir = sys.argv[sys.argv.index("--") + 1:][:2]
    ensure_addon()
    with open(plan_path) as f:
        plan = json.load(f)
    mode = plan["mode"]
    scene = bpy.context.scene
    saved = snapshot(scene)
    results = {j["name"]: render(scene, j, out_dir, saved) for j in jobs.equal_samples_jobs(mode)}
    budget, eq = jobs.equal_time_jobs(results, mode)
    for j in eq:
        render(scene, j, out_dir, saved)
    summary = {"budget": budget}
    if plan.get("curve"):
        tol, k = curve_settings(results)
        summary.update(curve_auto_tolerance=tol, curve_cycles_k=k)
        for j in jobs.curve_jobs(mode, tol, k) + jobs.baked_jobs(mode) + jobs.crop_jobs(mode, tol):
            render(scene, j, out_dir, saved)
    with open(os.path.join(out_dir, "plan_done.json"), "w") as f:
        json.dump(summary, f)


if __name__ == "__main__":
    main()
