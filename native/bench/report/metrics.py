"""Errors against a reference: RMSE over the frame and over the motion-blurred pixels only."""
import numpy as np


def blur_mask(blurred, still, rel=0.02):
    """Pixels where a render differs from the same render without motion blur (same samples and
    seed, so static pixels are identical) by more than ``rel`` of its mean."""
    d = np.abs(blurred[..., :3] - still[..., :3]).max(axis=-1)
    return d > rel * float(blurred[..., :3].mean())


def relative_rmse(img, ref, mask=None):
    """RMSE over RGB (of the masked pixels) divided by the reference's mean there."""
    a, b = img[..., :3], ref[..., :3]
    if mask is not None:
        a, b = a[mask], b[mask]
    if a.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean((a - b) ** 2)) / max(1e-12, float(b.mean())))


def errors(img, ref, mask):
    return {"frame": relative_rmse(img, ref), "blur": relative_rmse(img, ref, mask)}
