"""Shutter and sample times: Blender's motion blur settings as a :class:`Shutter`, the map from shutter
time tau in [0, 1] to frames (as Cycles' ``BlenderSync::sync_motion``), equidistant step times and their
rounded keys, and the rolling shutter settings.
"""

import math

import numpy as np

from .. import compat


#: Sample times are compared after rounding to this many decimals.
TIME_DECIMALS = 9


class Shutter:
    """Maps shutter time tau in [0, 1] to a Blender frame.

    ``enabled`` False means a sharp image at ``frame`` (every object 1 step).
    """

    def __init__(self, frame, shutter=0.5, position="CENTER", enabled=True):
        self.frame = float(frame)
        self.shutter = float(shutter)
        self.position = position
        self.enabled = bool(enabled) and self.shutter > 0.0

    @property
    def delta(self):
        """Offset of the shutter centre from the current frame."""
        if not self.enabled:
            return 0.0
        return {"START": 0.5 * self.shutter, "END": -0.5 * self.shutter}.get(self.position, 0.0)

    def frame_of(self, tau):
        """Blender frame (float) of shutter time ``tau``."""
        if not self.enabled:
            return self.frame
        return self.frame + self.delta + (2.0 * float(tau) - 1.0) * 0.5 * self.shutter

    def __repr__(self):
        return "Shutter(frame=%g, shutter=%g, position=%s, enabled=%s)" % (
            self.frame, self.shutter, self.position, self.enabled)


def shutter_position(scene):
    """Shutter position START/CENTER/END (:func:`compat.shutter_position`)."""
    return compat.shutter_position(scene)


def shutter_from_scene(scene, view_layer=None):
    """The :class:`Shutter` of Blender's own motion blur settings."""
    enabled = bool(scene.render.use_motion_blur)
    enabled = enabled and compat.view_layer_motion_blur(view_layer)
    frame = scene.frame_current + scene.frame_subframe
    return Shutter(frame, scene.render.motion_blur_shutter, shutter_position(scene), enabled)


def rolling_shutter_owner(scene):
    """Where the rolling-shutter settings live: ``scene.cycles`` with the Cycles add-on, else ``scene.stbvh``."""
    cycles = getattr(scene, "cycles", None)
    if cycles is not None and hasattr(cycles, "rolling_shutter_type"):
        return cycles
    return scene.stbvh


def rolling_shutter(scene):
    """(type "NONE" | "TOP", duration) of the scene's rolling shutter."""
    owner = rolling_shutter_owner(scene)
    return str(owner.rolling_shutter_type), float(owner.rolling_shutter_duration)


def split_frame(frame):
    """(integer frame, subframe in [0, 1)) as ``frame_set`` wants them."""
    base = math.floor(frame)
    sub = frame - base
    if sub >= 1.0:  # rounding
        base, sub = base + 1, 0.0
    return int(base), float(max(0.0, sub))


_STEP_TIMES = {}


def step_times(n):
    """The n equidistant shutter times of an object with n steps (a fresh array; the grids are cached)."""
    n = max(1, int(n))
    times = _STEP_TIMES.get(n)
    if times is None:
        times = _STEP_TIMES[n] = np.array([0.5]) if n == 1 else np.linspace(0.0, 1.0, n)
    return times.copy()


def time_key(tau):
    return round(float(tau), TIME_DECIMALS)


_TIME_KEYS = {}


def step_time_keys(n):
    """[time_key(t) for t in step_times(n)] (cached; a fresh list)."""
    n = max(1, int(n))
    keys = _TIME_KEYS.get(n)
    if keys is None:
        keys = _TIME_KEYS[n] = [time_key(t) for t in step_times(n)]
    return list(keys)
