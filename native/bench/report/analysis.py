"""Tables and answers from the rendered images and figures of one run."""
import math

import numpy as np

from metrics import blur_mask, errors
from modes import cycles_steps_count


def method_of(name):
    return name.split("_")[0]


def steps_label(rec):
    """The step count a row stands for: fixed N, Cycles 2^k + 1, Auto's chosen steps per object."""
    job = rec["job"]
    if job.get("steps"):
        return job["steps"]
    if job["engine"] == "CYCLES":
        return cycles_steps_count(job["cycles_steps"])
    steps = [n for n in rec.get("steps", {}).values() if n > 1]
    return max(steps) if steps else 1


def scene_rows(results, images, names):
    """One row per compared method: cost, error against the engine's own reference (frame and blurred
    pixels) and the motion error alone (against the reference's steps at equal samples and seed)."""
    mask = blur_mask(images["steps_ref"], images["nomb"])
    rows = []
    for n in names:
        rec = results[n]
        cyc = rec["job"]["engine"] == "CYCLES"
        ref = images["cycles_ref" if cyc else "ref"]
        sref = images["cycles_steps_ref" if cyc else "steps_ref"]
        row = {"name": n, "method": method_of(n), "steps": steps_label(rec),
               "steps_per_object": rec.get("steps"), "wall": rec["wall_seconds"],
               "render": rec.get("render_seconds"), "build": rec.get("build_seconds"),
               "bytes": rec.get("bvh_bytes"), "samples": rec["job"]["samples"],
               "error": errors(images[n], ref, mask), "motion": errors(images[n], sref, mask)}
        eq = results.get(n + "_eqtime")
        if eq is not None:
            row["eqtime"] = {"samples": eq["job"]["samples"], "wall": eq["wall_seconds"],
                             "error": errors(images[n + "_eqtime"], ref, mask)}
        rows.append(row)
    return rows, mask


def steps_for(rows, limit=0.01, method="fixed"):
    """The fewest fixed (or baked) steps whose motion error over the blurred pixels is at most ``limit``."""
    ok = [r["steps"] for r in rows if r["method"] == method and r["motion"]["blur"] <= limit]
    return min(ok) if ok else None


def auto_against_fixed(rows):
    """Each Auto row beside the cheapest fixed count whose motion error is not larger."""
    fixed = sorted((r for r in rows if r["method"] == "fixed"), key=lambda r: r["steps"])
    out = []
    for a in (r for r in rows if r["method"] == "auto"):
        match = next((f for f in fixed if f["motion"]["blur"] <= a["motion"]["blur"]), None)
        out.append((a, match))
    return out


def time_to_error(points, target):
    """Seconds to reach ``target`` error on a curve [(seconds, error)], interpolated in log-log;
    None if the curve never gets there."""
    pts = sorted(points)
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        if e0 >= target >= e1 and e0 > e1 > 0:
            f = (math.log(e0) - math.log(target)) / (math.log(e0) - math.log(e1))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
    if pts and pts[0][1] <= target:
        return pts[0][0]
    return None


def curve(results, images, mask, mode):
    """{method: [(wall seconds, blur-pixel error)]} of the convergence renders, each against its own
    engine's reference, and the target: the largest final error (every method reaches it)."""
    out = {}
    for m in ("stbvh", "per_segment", "cycles"):
        pts = []
        for spp in mode["curve_samples"]:
            n = "curve_%s_%d" % (m, spp)
            ref = images["cycles_ref" if m == "cycles" else "ref"]
            pts.append((results[n]["wall_seconds"], errors(images[n], ref, mask)["blur"], spp))
        out[m] = pts
    target = max(p[-1][1] for p in out.values())
    times = {m: time_to_error([(t, e) for t, e, _ in p], target) for m, p in out.items()}
    return out, target, times


def mean_or_nan(xs):
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else float("nan")
