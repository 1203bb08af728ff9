"""Where the real glTF models are: $STBVH_SCENES, else ../shared/scenes next to the checkout, else next to the
checkout it was cloned from (a fresh clone elsewhere, as CI's, finds the workplace's models that way)."""
import os
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _origin_checkout():
    """The local checkout this one was cloned from (its origin remote, when that is a directory), or None."""
    try:
        url = subprocess.run(["git", "-C", ROOT, "config", "--get", "remote.origin.url"], capture_output=True,
                             text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return url if url and os.path.isdir(url) else None


def scenes_dir():
    if os.environ.get("STBVH_SCENES"):
        return os.environ["STBVH_SCENES"]
    here = os.path.join(os.path.dirname(ROOT), "shared", "scenes")
    origin = _origin_checkout()
    if not os.path.isdir(here) and origin is not None:
        there = os.path.join(os.path.dirname(os.path.abspath(origin)), "shared", "scenes")
        if os.path.isdir(there):
            return there
    return here


def model_path(name):
    """The model's path, or None if it is not there."""
    path = os.path.join(scenes_dir(), name)
    return path if os.path.exists(path) else None
