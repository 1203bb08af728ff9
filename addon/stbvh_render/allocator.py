"""Freed memory handed back to the system between a render's phases (issue 21 item 6).

Blender's allocator keeps the pages a phase freed (the sync's arrays, the builder's temporaries) for later
allocations of the same thread's arena, so the renderer's threads, which allocate in other arenas, would grow
the process beside them. Debian's Blender 3.4 runs on jemalloc: ``arena.<all>.purge`` returns them; a process on
glibc's malloc (the bpy module) gets ``malloc_trim(0)``. Nothing here changes what is allocated.
"""

import ctypes

#: jemalloc's MALLCTL_ARENAS_ALL: every arena.
_ALL_ARENAS = 4096


def return_freed_memory():
    """Return the process's freed pages to the system; which allocator did it ("jemalloc", "glibc"), or None
    where neither is found. Never raises."""
    try:
        process = ctypes.CDLL(None)
    except OSError:
        return None
    try:
        mallctl = process.mallctl
    except AttributeError:
        mallctl = None
    if mallctl is not None:
        name = ("arena.%d.purge" % _ALL_ARENAS).encode()
        if mallctl(name, None, None, None, ctypes.c_size_t(0)) == 0:
            return "jemalloc"
        return None
    try:
        process.malloc_trim(ctypes.c_size_t(0))
    except AttributeError:
        return None
    return "glibc"
