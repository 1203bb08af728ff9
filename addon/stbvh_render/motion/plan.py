"""Step plans: how many motion steps an object gets (fixed, scene default, override, or Auto with its
tolerance), from the scene's and the object's STBVH settings.
"""


class StepPlan:
    """How many steps an object gets: fixed n, or Auto over a dense grid."""

    def __init__(self, mode, steps, tolerance=0.0, unit="WORLD"):
        self.mode = mode          # "FIXED" or "AUTO"
        self.steps = max(1, int(steps))  # fixed count, or dense sample count for AUTO
        self.tolerance = float(tolerance)
        self.unit = unit

    @property
    def sample_count(self):
        return self.steps

    def __repr__(self):
        if self.mode == "AUTO":
            return "StepPlan(AUTO, dense=%d, tol=%g %s)" % (self.steps, self.tolerance, self.unit)
        return "StepPlan(FIXED, %d)" % self.steps


def scene_steps(scene):
    """(default steps, override steps) of the scene's settings (3, 0 without the add-on's settings)."""
    scene_settings = getattr(scene, "stbvh", None)
    return getattr(scene_settings, "default_steps", 3), getattr(scene_settings, "override_steps", 0)


def plan_for(ob, scene, shutter, parent=None, steps=None):
    """The :class:`StepPlan` of an (original) object under the scene settings (``steps``: the scene's
    :func:`scene_steps`, read once by callers that plan many objects).

    Instances use the instancer's settings when their own object is left at
    the scene default.
    """
    if not shutter.enabled:
        return StepPlan("FIXED", 1)
    default, override = scene_steps(scene) if steps is None else steps
    s = getattr(ob, "stbvh", None)
    if override > 0:
        return StepPlan("FIXED", override if (s is None or s.use_motion_blur) else 1)
    if (s is None or s.steps_mode == "DEFAULT") and parent is not None:
        ps = getattr(parent, "stbvh", None)
        if ps is not None and ps.steps_mode != "DEFAULT":
            s = ps
    if s is None:
        return StepPlan("FIXED", default)
    if not s.use_motion_blur:
        return StepPlan("FIXED", 1)
    if s.steps_mode == "FIXED":
        return StepPlan("FIXED", s.steps)
    if s.steps_mode == "AUTO":
        return StepPlan("AUTO", max(2, s.auto_max_steps), s.auto_tolerance, s.auto_tolerance_unit)
    return StepPlan("FIXED", default)
