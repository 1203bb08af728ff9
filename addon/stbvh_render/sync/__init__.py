"""Blender data -> the exported scene, one module per kind of thing synced, as Cycles' intern/cycles/blender/.

``scene`` syncs a whole frame (motion sampled by ``motion.sampler``); ``objects`` decides instancing and
builds prototypes; ``mesh``, ``hair``, ``light``, ``camera``, ``world`` and ``material`` (with
``texture_nodes`` and the shared ``nodes`` helpers) read one datablock each, so that a viewport update can
re-sync one changed object, light or material alone. Nothing here imports ``stbvh``, ``engine`` or ``ui``.
This package's ``__init__`` imports nothing (no import order or circle through it).
"""
