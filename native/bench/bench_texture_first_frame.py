"""A fresh process's textured frame against Cycles' (issue 21 item 3): printed, never asserted.

    python3 native/bench/bench_texture_first_frame.py [--reps N] [--spp N] [--res W H] [--textures 1|3]
        [--python PYTHON_WITH_BPY]

Every render runs in a new Blender process (``blender -b`` for Debian's 3.4, or ``PYTHON -c`` with the bpy module
when --python is given), as a render farm starts one per frame: CesiumMilkTruck.glb of ../shared/scenes at frame 10
on a ground under a sun and a world, 160x120, 128 spp, no denoising, motion blur. With --textures 3 the ground
gets two more 2048x2048 sRGB JPEGs (the truck's own image turned and tinted, written here), so the frame reads
three. Per repetition, alternated so machine load hits all alike: Cycles; STBVH with Texture Filtering on and an
empty texture cache (cold: the linear copies are made); the same with the cache that run left (warm); STBVH with
Texture Filtering off. Printed: medians and min-max of the render call's wall time and of the whole process's
CPU seconds (steadier than wall time when other work loads the machine), STBVH's texture set-up
seconds (``stats["texture_seconds"]``: reading the images, finding or making the linear copies), the load
average, and time / Cycles.
"""

import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def _child(argv):
    """In Blender: build the scene, render once with the engine named, print one JSON line."""
    import bpy
    engine, filtering, spp, w, h, textures, extra_dir = argv[0], argv[1] == "1", int(argv[2]), int(argv[3]), \
        int(argv[4]), int(argv[5]), argv[6]
    for p in (os.path.join(ROOT, "blend_scenes"), os.path.join(ROOT, "addon"), os.path.join(ROOT, "build", "python")):
        sys.path.insert(0, p)
    import numpy as np
    for a, t in (("bool", bool), ("int", int), ("float", float), ("object", object)):
        if a not in np.__dict__:
            setattr(np, a, t)  # Debian Blender 3.4's glTF importer still uses these numpy aliases
    import scene_lib
    import shared_scenes
    from mathutils import Vector
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene_lib.register_addon()
    sc = bpy.context.scene
    bpy.ops.import_scene.gltf(filepath=os.path.join(shared_scenes.scenes_dir(), "CesiumMilkTruck.glb"))
    sc.frame_set(10)
    dg = bpy.context.evaluated_depsgraph_get()
    pts = [ob.evaluated_get(dg).matrix_world @ Vector(c) for ob in sc.objects if ob.type == "MESH"
           for c in ob.evaluated_get(dg).bound_box]
    lo = Vector([min(p[i] for p in pts) for i in range(3)])
    hi = Vector([max(p[i] for p in pts) for i in range(3)])
    centre, radius = (lo + hi) / 2, (hi - lo).length / 2
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    sc.collection.objects.link(cam)
    cam.location = centre + Vector((0.9, -2.2, 0.8)).normalized() * radius * 2.6
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
    sc.camera = cam
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy, sun.rotation_euler = 3.0, (0.6, 0.2, 0.8)
    sc.collection.objects.link(sun)
    sc.world = bpy.data.worlds.new("world")
    sc.world.use_nodes = True
    sc.world.node_tree.nodes["Background"].inputs[0].default_value = (0.3, 0.35, 0.4, 1.0)
    bpy.ops.mesh.primitive_plane_add(size=radius * 20, location=(centre.x, centre.y, lo.z))
    if textures == 3:
        ground = bpy.context.active_object
        mat = bpy.data.materials.new("ground")
        mat.use_nodes = True
        nt = mat.node_tree
        bsdf = nt.nodes["Principled BSDF"]
        coord = nt.nodes.new("ShaderNodeTexCoord")
        mix = nt.nodes.new("ShaderNodeMixRGB")
        mix.inputs[0].default_value = 0.5
        for k, name in enumerate(("ground_a.jpg", "ground_b.jpg")):
            tex = nt.nodes.new("ShaderNodeTexImage")
            tex.image = bpy.data.images.load(os.path.join(extra_dir, name))
            mapping = nt.nodes.new("ShaderNodeMapping")
            mapping.inputs["Scale"].default_value = (3.0 + 2 * k, 3.0 + 2 * k, 1.0)
            nt.links.new(coord.outputs["UV"], mapping.inputs["Vector"])
            nt.links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
            nt.links.new(tex.outputs["Color"], mix.inputs[1 + k])
        nt.links.new(mix.outputs["Color"], bsdf.inputs["Base Color"])
        ground.data.materials.append(mat)
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = w, h, 100
    sc.render.use_motion_blur = True
    c = sc.cycles
    c.device, c.samples, c.use_adaptive_sampling, c.use_denoising = "CPU", spp, False, False
    sc.stbvh.samples, sc.stbvh.use_denoising = spp, False
    sc.stbvh.texture_differentials = filtering
    sc.render.engine = engine
    t = time.perf_counter()
    bpy.ops.render.render(write_still=False)
    seconds = time.perf_counter() - t
    out = {"seconds": seconds}
    if engine == "STBVH":
        from stbvh_render import engine as stbvh_engine
        assert stbvh_engine.LAST["status"] == "finished", stbvh_engine.LAST
        st = stbvh_engine.LAST["stats"]["render"]
        out.update(texture_seconds=st.get("texture_seconds"), render_seconds=st.get("seconds"),
                   copies=st.get("texture_copies"))
    print("BENCH_RESULT " + json.dumps(out), flush=True)
    sys.stderr.flush()
    os._exit(0)  # bpy 4.5 as a module can hang at exit after a Cycles render (its threads): not measured anyway


def _make_extra_images(folder):
    """Two more 2048x2048 sRGB JPEGs from the truck's image (turned, tinted), with Debian's Blender."""
    script = (
        "import bpy, struct, json\n"
        "b = open(%r, 'rb').read()\n"
        "n = struct.unpack('<I', b[12:16])[0]\n"
        "j = json.loads(b[20:20 + n])\n"
        "v = j['bufferViews'][j['images'][0]['bufferView']]\n"
        "o = 20 + n + 8 + v.get('byteOffset', 0)\n"
        "open(%r, 'wb').write(b[o:o + v['byteLength']])\n"
        "import numpy as np\n"
        "im = bpy.data.images.load(%r)\n"
        "px = np.empty(len(im.pixels), np.float32); im.pixels.foreach_get(px)\n"
        "px = px.reshape(im.size[1], im.size[0], 4)\n"
        "for k, (rot, tint) in enumerate(((1, (1.0, 0.8, 0.6)), (2, (0.6, 0.9, 1.0)))):\n"
        "    q = np.rot90(px, rot).copy(); q[..., :3] *= tint\n"
        "    out = bpy.data.images.new('g%%d' %% k, im.size[0], im.size[1])\n"
        "    out.pixels.foreach_set(q.ravel())\n"
        "    out.filepath_raw = %r + '/ground_%%s.jpg' %% 'ab'[k]; out.file_format = 'JPEG'\n"
        "    out.save()\n") % (os.path.join(ROOT, "..", "shared", "scenes", "CesiumMilkTruck.glb"),
                               os.path.join(folder, "truck.jpg"), os.path.join(folder, "truck.jpg"), folder)
    subprocess.run(["blender", "-b", "--factory-startup", "-noaudio", "--python-expr", script], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _run(python, args, env):
    if python:
        code = "import sys; sys.argv = ['x'] + %r; __file__ = %r; exec(open(__file__).read())" % (["--child"] + args, __file__)
        cmd = [python, "-c", code]
    else:
        cmd = ["blender", "-b", "--factory-startup", "-noaudio", "--python", __file__, "--", "--child"] + args
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    res = subprocess.run(["nice", "-n", "10"] + cmd, capture_output=True, text=True, env=env, timeout=900)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    for line in res.stdout.splitlines():
        if line.startswith("BENCH_RESULT "):
            out = json.loads(line[len("BENCH_RESULT "):])
            # CPU seconds of the whole process (start, scene, render): steadier than wall time on a loaded machine
            out["process_cpu"] = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
            return out
    raise RuntimeError("no result from %s:\n%s\n%s" % (cmd, res.stdout[-3000:], res.stderr[-3000:]))


def main(argv):
    def opt(name, default, n=1, kind=int):
        if name not in argv:
            return default
        i = argv.index(name)
        vals = [kind(v) for v in argv[i + 1:i + 1 + n]]
        return vals[0] if n == 1 else tuple(vals)
    reps, spp, res, textures = opt("--reps", 3), opt("--spp", 128), opt("--res", (160, 120), 2), opt("--textures", 1)
    python = opt("--python", None, kind=str)
    work = tempfile.mkdtemp(prefix="stbvh_bench_tex_")
    if textures == 3:
        _make_extra_images(work)
    cache = os.path.join(work, "cache")
    env = dict(os.environ)
    env["STBVH_TEXTURE_CACHE"] = cache
    runs = {"cycles": [], "stbvh_cold": [], "stbvh_warm": [], "stbvh_unfiltered": []}
    tex = {k: [] for k in runs}
    cpu = {k: [] for k in runs}
    loads = []
    try:
        for rep in range(reps):
            for key in runs:
                if key == "stbvh_cold":
                    shutil.rmtree(cache, ignore_errors=True)
                engine = "CYCLES" if key == "cycles" else "STBVH"
                r = _run(python, [engine, "0" if key == "stbvh_unfiltered" else "1", str(spp), str(res[0]),
                                  str(res[1]), str(textures), work], env)
                runs[key].append(r["seconds"])
                cpu[key].append(r["process_cpu"])
                if r.get("texture_seconds") is not None:
                    tex[key].append(r["texture_seconds"])
                loads.append(os.getloadavg()[0])
                print("rep %d %-16s %.2f s, process CPU %.2f s%s" % (rep, key, r["seconds"], r["process_cpu"],
                      "" if engine == "CYCLES" else
                      "  textures %.3f s, render phase %.2f s, copies %s" % (
                          r["texture_seconds"], r["render_seconds"], r["copies"])), flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    med = {k: statistics.median(v) for k, v in runs.items()}
    print("\nFresh process per render, CesiumMilkTruck frame 10, %d JPEG texture(s), %dx%d, %d spp, %s; "
          "%d repetitions, load average %.1f-%.1f (median, min-max):" % (
              textures, res[0], res[1], spp, python or "blender 3.4", reps, min(loads), max(loads)))
    for k, v in runs.items():
        t = ""
        if tex[k]:
            mt = statistics.median(tex[k])
            t = "; textures %.3f s (%.3f-%.3f) = %.1f%% of the frame" % (mt, min(tex[k]), max(tex[k]), 100 * mt / med[k])
        mc = statistics.median(cpu[k])
        print("  %-16s %.2f s (%.2f-%.2f); time / Cycles %.2f; process CPU %.2f s (%.2f-%.2f), / Cycles %.2f%s" % (
            k, med[k], min(v), max(v), med[k] / med["cycles"], mc, min(cpu[k]), max(cpu[k]),
            mc / statistics.median(cpu["cycles"]), t))


if __name__ == "__main__" or (len(sys.argv) > 1 and "--child" in sys.argv):
    if "--child" in sys.argv:
        _child(sys.argv[sys.argv.index("--child") + 1:])
    else:
        main(sys.argv[1:])
