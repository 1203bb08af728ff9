"""Rendering entry points (issue 3 replaces this file)."""


def render(accel, camera, materials, lights, settings, progress=None):
    raise NotImplementedError("stbvh.render is not built yet")


def write_image(path, image):
    raise NotImplementedError("stbvh.write_image is not built yet")
