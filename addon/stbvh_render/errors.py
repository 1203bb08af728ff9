"""The add-on's own error: a scene that cannot be rendered (no camera, a panoramic camera, ...).
Raised by the sync, reported by the engine.
"""


class RenderError(Exception):
    """A problem with the scene, reported to the artist (not a bug)."""
