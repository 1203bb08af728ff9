"""The report's figures (matplotlib, Agg backend, small PNGs)."""
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MARKERS = {"fixed": "o", "auto": "*", "cycles": "s", "baked": "^"}


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def error_vs_steps(scenes, path):
    """Motion error over the blurred pixels (equal samples and seed) against fixed steps, per scene."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, rows in scenes.items():
        fx = [r for r in rows if r["method"] == "fixed" and r["motion"]["blur"] > 1e-5]
        line, = ax.loglog([r["steps"] for r in fx], [100 * r["motion"]["blur"] for r in fx], "o-",
                          label="%s (STBVH)" % name)
        bk = [r for r in rows if r["method"] == "baked" and r["motion"]["blur"] > 1e-5]
        if bk:
            ax.loglog([r["steps"] for r in bk], [100 * r["motion"]["blur"] for r in bk], "^-.",
                      color=line.get_color(), label="%s (STBVH, rigid baked)" % name)
        cy = [r for r in rows if r["method"] == "cycles" and r["motion"]["blur"] > 1e-5]
        ax.loglog([r["steps"] for r in cy], [100 * r["motion"]["blur"] for r in cy], "s--",
                  color=line.get_color(), alpha=0.6, label="%s (Cycles)" % name)
    ax.axhline(1.0, color="grey", lw=0.8, ls=":")
    ax.set_ylim(bottom=1e-3)
    ax.set_xlabel("motion steps")
    ax.set_ylabel("motion RMSE, blurred pixels (% of mean)")
    ax.legend(fontsize=7)
    return _save(fig, path)


def error_vs_time(scenes, path):
    """Total error (against the reference) against wall time per render, one panel per scene."""
    fig, axes = plt.subplots(1, len(scenes), figsize=(3.2 * len(scenes), 3.2), squeeze=False)
    for ax, (name, rows) in zip(axes[0], scenes.items()):
        for m, mk in MARKERS.items():
            rs = [r for r in rows if r["method"] == m]
            ax.loglog([r["wall"] for r in rs], [100 * r["error"]["blur"] for r in rs], mk,
                      label="%s, equal spp" % m)
            eq = [r["eqtime"] for r in rs if "eqtime" in r]
            ax.loglog([e["wall"] for e in eq], [100 * e["error"]["blur"] for e in eq], mk,
                      mfc="none", label="%s, equal time" % m)
        ax.set_title(name)
        ax.set_xlabel("wall seconds per render")
    axes[0][0].set_ylabel("RMSE, blurred pixels (% of mean)")
    axes[0][0].legend(fontsize=6)
    return _save(fig, path)


def bytes_vs_error(scenes, path):
    """STBVH bytes against the motion error (fixed steps and Auto)."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, rows in scenes.items():
        for m in ("fixed", "auto", "baked"):
            rs = [r for r in rows if r["method"] == m and r["bytes"]]
            ax.loglog([max(r["motion"]["blur"], 1e-4) * 100 for r in rs],
                      [r["bytes"] / 1024 for r in rs], MARKERS[m], label="%s %s" % (name, m))
    ax.set_xlabel("motion RMSE, blurred pixels (% of mean; 0 drawn at 0.01)")
    ax.set_ylabel("BVH KiB")
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def convergence(curves, target, path):
    fig, ax = plt.subplots(figsize=(6, 4))
    for m, pts in curves.items():
        ax.loglog([p[0] for p in pts], [100 * p[1] for p in pts], "o-", label=m)
        for t, e, spp in pts:
            ax.annotate(str(spp), (t, 100 * e), fontsize=6)
    ax.axhline(100 * target, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("wall seconds per render (labels: spp)")
    ax.set_ylabel("RMSE, blurred pixels (% of mean)")
    ax.legend()
    return _save(fig, path)


def _srgb(img):
    x = np.clip(img[..., :3], 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def crop_grid(images, labels, mask, path, pad=4):
    """The same crop (the blurred pixels' bounding box) of each image, side by side."""
    ys, xs = np.nonzero(mask)
    h, w = mask.shape
    y0, y1 = max(0, ys.min() - pad), min(h, ys.max() + pad + 1)
    x0, x1 = max(0, xs.min() - pad), min(w, xs.max() + pad + 1)
    fig, axes = plt.subplots(1, len(images), figsize=(2.2 * len(images), 2.4))
    for ax, img, lab in zip(axes, images, labels):
        ax.imshow(_srgb(img[y0:y1, x0:x1]), interpolation="nearest")
        ax.set_title(lab, fontsize=8)
        ax.axis("off")
    return _save(fig, path)
