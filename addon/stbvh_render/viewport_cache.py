"""What the Rendered viewport keeps between full syncs, so that adding or deleting an object reads and builds
that object alone: the unchanged objects' mesh arrays (:class:`KeptMeshes`) and the built BVHs of unchanged
prototypes (:func:`reused_prototypes`).

A kept mesh is dropped when ``depsgraph.updates`` lists its object's geometry (a material slot assignment
is one) or its mesh datablock; every one is dropped after an undo or redo (Blender reloads the datablocks) and when an update
names any ID type whose change could reach a mesh without its object being listed (node groups, textures,
armatures, materials: their corner attributes and tangents depend on them). Only objects of their own are
kept, never instances (collection, particle and geometry-nodes instances: keyed by their instancer).
Nothing here reads mesh data or imports ``stbvh``.
"""

import copy

from .sync import mesh as mesh_sync
from .sync import objects as objects_sync

#: ID types whose updates never change an object's mesh (viewport._IGNORED and the containers an add or
#: delete lists: the objects' own updates say what changed in them).
NEUTRAL = {"Screen", "WindowManager", "WorkSpace", "Window", "Brush", "Palette", "Text", "Collection", "Scene",
           "Camera", "Light", "World"}
#: Datablocks an object's mesh is read from (an update of one drops the objects using it).
DATA = {"Mesh", "Curve", "Curves", "TextCurve", "MetaBall", "PointCloud", "Volume", "GreasePencil"}

#: Undos and redos seen (``undo_post``/``redo_post``, :func:`on_undo`): a KeptMeshes made before one is emptied.
UNDO_GENERATION = [0]


def on_undo(*_args):
    """``bpy.app.handlers.undo_post`` and ``redo_post``: every kept mesh is stale."""
    UNDO_GENERATION[0] += 1


def object_key(inst):
    """The kept key of a depsgraph instance: its original object's full name, or None for an instance."""
    if inst.is_instance:
        return None
    return inst.object.original.name_full


class KeptMeshes:
    """MeshArrays of objects read by earlier viewport syncs, by original object name (with their data's name,
    to drop them when it is listed). :func:`motion.sampler.sample_scene` calls :meth:`get` and :meth:`put`."""

    def __init__(self):
        self.meshes = {}  # object name -> (data name, MeshArrays without slots)
        self.seen = set()  # the objects asked for since the last invalidate (prune keeps only those)
        self.generation = UNDO_GENERATION[0]
        self.hits = self.misses = 0

    def clear(self):
        self.meshes.clear()

    def invalidate(self, depsgraph):
        """Drop what ``depsgraph.updates`` (the updates the next sync answers) may have changed."""
        self.seen.clear()
        if self.generation != UNDO_GENERATION[0]:
            self.generation = UNDO_GENERATION[0]
            self.clear()
            return
        drop_objects, drop_data = set(), set()
        for u in depsgraph.updates:
            kind = type(u.id).__name__
            if kind in NEUTRAL:
                continue
            if kind == "Object":
                if u.is_updated_geometry:  # (Blender 4.5 lists every object's shading on an add)
                    drop_objects.add(u.id.original.name_full)
                continue
            if kind in DATA:
                drop_data.add(u.id.original.name_full)
                continue
            self.clear()  # a material, node group, texture, armature, image...: any mesh may depend on it
            return
        for name in [n for n, (data, _) in self.meshes.items() if n in drop_objects or data in drop_data]:
            del self.meshes[name]

    def get(self, inst):
        """The kept MeshArrays of ``inst``'s object with its material slots read now, or None."""
        key = object_key(inst)
        self.seen.add(key)
        entry = self.meshes.get(key) if key is not None else None
        if entry is None:
            self.misses += 1
            return None
        self.hits += 1
        return mesh_sync.with_slots(entry[1], inst.object)

    def put(self, inst, arrays):
        """Keep what was read for ``inst`` (objects of their own only)."""
        key = object_key(inst)
        if key is None or key in self.meshes:
            return
        data = inst.object.original.data
        objects_sync.geometry_digest(arrays)  # hashed once, kept with the arrays
        kept = copy.copy(arrays)
        kept.slots = None  # no datablocks held between syncs
        self.meshes[key] = (data.name_full if data is not None else "", kept)


    def prune(self):
        """After a sync: forget the objects it did not ask for (deleted or hidden ones list no update)."""
        for name in [n for n in self.meshes if n not in self.seen]:
            del self.meshes[name]


def reused_prototypes(old_keys, old_accels, new_keys):
    """One entry per new prototype: the built BVH of the old prototype with the same content key
    (:func:`sync.objects.prototype_content_key`), or None (built again)."""
    built = {}
    if old_keys is not None and old_accels is not None:
        built = {k: a for k, a in zip(old_keys, old_accels) if k is not None and a is not None}
    return [built.get(k) if k is not None else None for k in new_keys]
