"""Build the large real test scene: a parade of the ../shared/scenes models over a displaced, textured ground.

    blender -b --factory-startup --python blend_scenes/make_parade.py -- out.blend [--res-x W --res-y H
        --samples N --frame F --instanced 0|1 --seed S]

Issue 21's scale: about 160k triangles in about 75 meshes, more than 60 of them moving, with mixed step counts:

| group | copies | motion | meshes made distinct by | steps |
|---|---:|---|---|---|
| CesiumMan (skinned walk, textured) | 6 | walks forward | a Subdivision level (0/1) and a cloud Displace, applied under the armature | Auto / 5 / 9 |
| CesiumMilkTruck (textured, wheels spin) | 3 | drives forward | the body subdivided and displaced (applied) | body 3, wheels Auto |
| Fox (skinned run, textured) | 5 | runs forward | subdivided and displaced (applied) | 5 |
| RobotExpressive (skinned hands, rigid parts on bones, face morphs) | 2 | dances | its own clip offset | Scene Default (3) |
| Horse (morph gallop) | 3 | gallops forward | a non-uniform scale (shape keys keep modifiers from being applied) | 9 |
| Flamingo (morph wing flap) | 3 | flies over | a non-uniform scale | 3 |
| rocks (displaced icospheres) | 12 | static | their own displacement seed | 1 |
| ground (a 100×100 grid, displaced, a packed generated texture) | 1 | static | | 1 |

Every copy starts its clip at its own frame offset. The ground's texture is generated here (1024², packed into the
file), so the scene needs nothing but the models. Lit by a sun and a blue world; shutter 0.5 frames.

``--instanced 1`` is the second variant: each model is imported once and the other copies are linked duplicates of
its objects (shared meshes: rigid parts become instances of one prototype; skinned and morphing copies still
deform alone), and the rocks share one mesh. Its copies all share the first copy's subdivided meshes, so it has
more triangles (about 260k).

The models' licences (../shared/scenes/README.md): CesiumMan and CesiumMilkTruck (c) 2017 Cesium, CC-BY 4.0; Fox
CC0 model by PixelMannen, rigging and animation @tomkranis CC-BY 4.0; RobotExpressive by Tomas Laulhe (Quaternius)
CC0; Horse and Flamingo by mirada from ro.me.
"""
import math
import os
import random
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scene_lib  # noqa: E402
import shared_scenes  # noqa: E402
import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

DEFAULTS = {"res_x": 640, "res_y": 360, "samples": 16, "frame": 30, "instanced": 0, "seed": 7}

#: (model file, copies, target height in metres, forward speed in metres per frame, clip name or None, steps)
#: steps: ("AUTO", tol) / ("FIXED", n) / None for the scene default, per copy in turn.
GROUPS = (
    ("CesiumMan.glb", 6, 1.8, 0.035, None, (("AUTO", 0.002), ("FIXED", 5), ("FIXED", 9))),
    ("CesiumMilkTruck.glb", 3, 2.4, 0.12, None, (("FIXED", 3),)),
    ("Fox.glb", 5, 0.7, 0.09, "Run", (("FIXED", 5),)),
    ("RobotExpressive.glb", 2, 1.6, 0.0, None, (None,)),
    ("Horse.glb", 3, 1.7, 0.15, None, (("FIXED", 9),)),
    ("Flamingo.glb", 3, 1.0, 0.1, None, (("FIXED", 3),)),
)
#: Groups whose meshes get an applied Subdivision (level per copy, cycling) and Displace.
SUBDIVIDED = {"CesiumMan.glb": (1, 0), "CesiumMilkTruck.glb": (1,), "Fox.glb": (1,)}


def import_model(path):
    """The objects one glTF import adds (Blender's importer, after the numpy shim the models' README asks for)."""
    for alias, typ in (("bool", bool), ("int", int), ("float", float), ("object", object)):
        if alias not in np.__dict__:
            setattr(np, alias, typ)
    if not os.path.exists(path):
        raise SystemExit("model not found: %s" % path)
    before = set(bpy.data.objects)
    assert bpy.ops.import_scene.gltf(filepath=path) == {"FINISHED"}
    return [ob for ob in bpy.data.objects if ob not in before]


def pick_clip(objects, clip):
    """Play the glTF animation named `clip` on every object that has it among its NLA tracks."""
    for ob in objects:
        ad = ob.animation_data
        if ad is None:
            continue
        for track in ad.nla_tracks:
            for strip in track.strips:
                if strip.action is not None and strip.action.name.split(".")[0].startswith(clip):
                    ad.action = strip.action


def new_actions(before):
    return [a for a in bpy.data.actions if a not in before]


def offset_actions(actions, frames):
    """Shift every key (and its handles) of `actions` by `frames`, so copies do not move in step."""
    for act in actions:
        for fc in scene_lib.all_fcurves(act):
            for kp in fc.keyframe_points:
                kp.co.x += frames
                kp.handle_left.x += frames
                kp.handle_right.x += frames


def world_height(objects):
    """Height of the objects' mesh vertices in world space at the current frame."""
    zs = []
    for ob in objects:
        if ob.type == "MESH":
            zs += [(ob.matrix_world @ Vector(c)).z for c in ob.bound_box]
    return (max(zs) - min(zs)) if zs else 1.0


def apply_first(ob, modifier):
    """Move `modifier` to the top of `ob`'s stack and apply it (under an armature, so the weights follow)."""
    with bpy.context.temp_override(object=ob, active_object=ob, selected_objects=[ob]):
        bpy.ops.object.modifier_move_to_index(modifier=modifier.name, index=0)
        bpy.ops.object.modifier_apply(modifier=modifier.name)


def vary_mesh(ob, level, rng):
    """Make `ob`'s mesh its own: an applied Subdivision of `level` and a cloud Displace with its own seed
    (meshes with shape keys, which keep modifiers from being applied, or shared ones are left alone)."""
    if ob.data.shape_keys is not None or ob.data.users > 1:
        return
    if level > 0:
        sub = ob.modifiers.new("Subdivide", "SUBSURF")
        sub.levels = sub.render_levels = level
        apply_first(ob, sub)
    tex = bpy.data.textures.new("Vary_%s" % ob.name, "CLOUDS")
    tex.noise_scale = rng.uniform(0.2, 0.6)
    d = ob.modifiers.new("Vary", "DISPLACE")
    d.texture = tex
    d.texture_coords = "LOCAL"
    d.strength = rng.uniform(0.004, 0.012) / max(max(ob.matrix_world.to_scale()), 1e-6)
    apply_first(ob, d)


def animate_root(root, start, speed, frames):
    """Linear location keys: `root` moves `speed` metres per frame along +y over `frames`."""
    f0, f1 = frames
    end = (start[0], start[1] + speed * (f1 - f0), start[2])
    scene_lib.linear_keys(root, "location", [(f0, start), (f1, end)])


def set_group_steps(objects, steps):
    """The copy's steps on every mesh; the truck's wheels (children of empties) at Auto, as fast rotations."""
    for ob in objects:
        if ob.type != "MESH":
            continue
        if ob.name.startswith("Wheels"):
            scene_lib.set_steps(ob, "AUTO", tolerance=0.002, dense=33)
        elif steps is None:
            scene_lib.set_steps(ob, "DEFAULT")
        elif steps[0] == "AUTO":
            scene_lib.set_steps(ob, "AUTO", tolerance=steps[1], dense=33)
        else:
            scene_lib.set_steps(ob, "FIXED", steps=steps[1])


def add_copy(path, first, rng):
    """One copy of a model: imported anew (distinct data), or linked duplicates of the `first` copy's objects.
    Returns (its objects, its new actions, the empty that carries it)."""
    acts = set(bpy.data.actions)
    if first is None:
        objects = import_model(path)
    else:
        mapping = {}
        for ob in first:
            dup = ob.copy()  # linked duplicate: shares the mesh
            if ob.animation_data is not None and ob.animation_data.action is not None:
                dup.animation_data.action = ob.animation_data.action.copy()
            if ob.type == "MESH" and ob.data.shape_keys is not None and ob.data.shape_keys.animation_data:
                pass  # shared shape keys: the copy morphs with the first one
            bpy.context.scene.collection.objects.link(dup)
            mapping[ob] = dup
        for ob, dup in mapping.items():
            if ob.parent in mapping:
                dup.parent = mapping[ob.parent]
            for m in dup.modifiers:
                if m.type == "ARMATURE" and m.object in mapping:
                    m.object = mapping[m.object]
        objects = list(mapping.values())
    root = bpy.data.objects.new("Copy_" + os.path.basename(path).split(".")[0], None)
    bpy.context.scene.collection.objects.link(root)
    for ob in objects:
        if ob.parent is None:
            ob.parent = root
    return objects, new_actions(acts), root


def place_models(rng, frames, instanced):
    """Every group's copies, spread over the road; returns the number of copies."""
    scene = bpy.context.scene
    lane = 0
    for file, copies, height, speed, clip, steps_cycle in GROUPS:
        path = shared_scenes.model_path(file) or os.path.join(shared_scenes.scenes_dir(), file)
        first = None
        for c in range(copies):
            objects, actions, root = add_copy(path, first if instanced else None, rng)
            if clip is not None:
                pick_clip(objects, clip)
            offset_actions(actions, rng.randint(0, 20))
            scene.frame_set(frames[0])
            root.scale = (1, 1, 1)
            bpy.context.view_layer.update()
            s = height / max(world_height(objects), 1e-6)
            sx = s * rng.uniform(0.9, 1.1) if "Horse" in file or "Flamingo" in file else s
            root.scale = (sx, s, s)
            root.rotation_euler = (0, 0, math.radians(rng.uniform(-10, 10)))
            x = (lane % 9 - 4) * 2.6 + rng.uniform(-0.4, 0.4)
            y = -12 + 3.0 * (lane // 9) + rng.uniform(-0.5, 0.5)
            z = 2.5 if "Flamingo" in file else 0.0
            animate_root(root, (x, y, z), speed, frames)
            bpy.context.view_layer.update()
            levels = SUBDIVIDED.get(file)
            if levels is not None and (first is None or not instanced):
                for ob in objects:
                    if ob.type == "MESH":
                        vary_mesh(ob, levels[c % len(levels)], rng)
            set_group_steps(objects, steps_cycle[c % len(steps_cycle)])
            if first is None:
                first = objects
            lane += 1
    return lane


def ground_texture(size=1024, seed=0):
    """A packed, generated sRGB texture: paving stones of varied tone with dark joints."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    cells = 16
    cx, cy = np.floor(x * cells).astype(int), np.floor(y * cells).astype(int)
    tone = rng.uniform(0.35, 0.7, (cells, cells))[cy, cx]
    fx, fy = (x * cells) % 1.0, (y * cells) % 1.0
    joint = np.minimum(np.minimum(fx, 1 - fx), np.minimum(fy, 1 - fy)) < 0.04
    grain = rng.normal(0.0, 0.04, (size, size))
    v = np.clip(np.where(joint, 0.12, tone + grain), 0, 1)
    rgba = np.stack([v * 0.95, v * 0.9, v * 0.8, np.ones_like(v)], axis=-1).astype(np.float32)
    img = bpy.data.images.new("ParadeGround", size, size)
    img.pixels.foreach_set(rgba.ravel())
    # pack() of a generated image stores its blank source, so the pixels go through a PNG first
    path = os.path.join(bpy.app.tempdir or "/tmp", "parade_ground_%d.png" % seed)
    img.filepath_raw, img.file_format = path, "PNG"
    img.save()
    img.source = "FILE"
    img.pack()
    os.remove(path)
    return img


def textured_material(name, image, scale=8.0):
    """Principled BSDF whose base colour is `image`, tiled `scale` times over the UVs."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    bsdf = nt.nodes["Principled BSDF"]
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image
    mapping = nt.nodes.new("ShaderNodeMapping")
    mapping.inputs["Scale"].default_value = (scale, scale, 1)
    uv = nt.nodes.new("ShaderNodeTexCoord")
    nt.links.new(uv.outputs["UV"], mapping.inputs["Vector"])
    nt.links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.8
    return mat


def add_ground(rng):
    """A 100×100-quad grid, 40 m wide, displaced by clouds (applied) and textured."""
    import bmesh
    bm = bmesh.new()
    bm.loops.layers.uv.new("UVMap")  # create_grid's calc_uvs fills an existing layer
    bmesh.ops.create_grid(bm, x_segments=100, y_segments=100, size=20.0, calc_uvs=True)
    ob = scene_lib.mesh_object("Ground", bm, [textured_material("Ground", ground_texture(seed=rng.randint(0, 99)))])
    tex = bpy.data.textures.new("GroundRelief", "CLOUDS")
    tex.noise_scale = 3.0
    d = ob.modifiers.new("Relief", "DISPLACE")
    d.texture, d.strength, d.texture_coords = tex, 0.25, "GLOBAL"
    apply_first(ob, d)
    scene_lib.set_steps(ob, "FIXED", steps=1)
    return ob


def add_rocks(rng, count, instanced):
    """`count` displaced icospheres along the road sides; with `instanced`, one mesh shared by all."""
    mat = scene_lib.material("Rock", (0.3, 0.28, 0.25))
    shared = None
    for i in range(count):
        if shared is None or not instanced:
            ob = scene_lib.mesh_object("Rock", scene_lib.bm_sphere(0.6, subdiv=3), [mat])
            tex = bpy.data.textures.new("RockRelief", "CLOUDS")
            tex.noise_scale = rng.uniform(0.3, 0.8)
            d = ob.modifiers.new("Relief", "DISPLACE")
            d.texture, d.strength = tex, rng.uniform(0.2, 0.45)
            apply_first(ob, d)
            shared = ob.data
        else:
            ob = bpy.data.objects.new("Rock", shared)
            bpy.context.scene.collection.objects.link(ob)
        side = -1 if i % 2 else 1
        ob.location = (side * rng.uniform(11, 14), -14 + 2.6 * (i // 2) + rng.uniform(-0.5, 0.5), 0.1)
        ob.rotation_euler = (rng.uniform(0, 3), rng.uniform(0, 3), rng.uniform(0, 3))
        ob.scale = (rng.uniform(0.7, 1.6),) * 3
        scene_lib.set_steps(ob, "FIXED", steps=1)


def build_parade(res, samples, frame, instanced=False, seed=7):
    rng = random.Random(seed)
    scene = scene_lib.empty_scene("Parade")
    frames = (1, 60)
    place_models(rng, frames, instanced)
    add_ground(rng)
    add_rocks(rng, 12, instanced)
    scene_lib.camera((0.0, -25.0, 5.5), (0.0, -6.0, 0.6), lens=30)
    scene_lib.light("SUN", (0, 0, 20), 3.5, rotation=(math.radians(40), 0, math.radians(30)), name="Sun")
    scene_lib.world((0.45, 0.55, 0.75), 0.6)
    scene_lib.render_settings(scene, res=res, samples=samples, shutter=0.5, frames=frames, frame=frame)
    return scene


def census(scene):
    """(triangles at the current frame, meshes, moving meshes per the STBVH steps setting, distinct step counts)."""
    dg = bpy.context.evaluated_depsgraph_get()
    tris = meshes = moving = 0
    steps = set()
    for ob in scene.objects:
        if ob.type != "MESH":
            continue
        ev = ob.evaluated_get(dg)
        m = ev.to_mesh()
        m.calc_loop_triangles()
        tris += len(m.loop_triangles)
        ev.to_mesh_clear()
        meshes += 1
        st = ob.stbvh
        n = {"FIXED": st.steps, "AUTO": "auto", "DEFAULT": scene.stbvh.default_steps}[st.steps_mode]
        if n != 1:
            moving += 1
            steps.add(n)
    return tris, meshes, moving, steps


if __name__ == "__main__":
    out, opts = scene_lib.parse_args(DEFAULTS)
    scene_lib.register_addon()
    sc = build_parade((opts["res_x"], opts["res_y"]), opts["samples"], opts["frame"],
                      instanced=bool(opts["instanced"]), seed=opts["seed"])
    print("PARADE triangles=%d meshes=%d moving=%d steps=%s" % (census(sc)[:3] + (sorted(map(str, census(sc)[3])),)))
    scene_lib.save(out)
