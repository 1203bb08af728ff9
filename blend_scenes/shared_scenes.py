"""Where the real glTF models are: $STBVH_SCENES, else ../shared/scenes next to the checkout."""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def scenes_dir():
    return os.environ.get("STBVH_SCENES") or os.path.join(os.path.dirname(ROOT), "shared", "scenes")


def model_path(name):
    """The model's path, or None if it is not there."""
    path = os.path.join(scenes_dir(), name)
    return path if os.path.exists(path) else None
