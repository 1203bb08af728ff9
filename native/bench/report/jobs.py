"""The render jobs of one scene (see render_configs.py for a job's keys)."""
from modes import AUTO_TOLERANCES, CYCLES_STEPS, FIXED_STEPS


def stbvh(name, samples, **kw):
    return dict(name=name, engine="STBVH", samples=samples, **kw)


def cycles(name, samples, k, **kw):
    return dict(name=name, engine="CYCLES", samples=samples, cycles_steps=k, **kw)


def equal_samples_jobs(mode):
    """References, the no-blur render of the mask, and every method at the mode's samples.

    The references use another seed than everything else (so that their first samples are not the
    compared renders' samples). ``steps_ref`` and ``cycles_steps_ref`` are the references' step
    counts at the compared samples and seed: the difference to them is the motion error alone (the
    same sample pattern); ``nomb`` is the same without motion blur (the blurred-pixel mask)."""
    s, r = mode["samples"], mode["ref_samples"]
    jobs = [stbvh("ref", r, steps=mode["ref_steps"], seed=1),
            stbvh("steps_ref", s, steps=mode["ref_steps"]),
            stbvh("nomb", s, motion_blur=False),
            cycles("cycles_ref", r, mode["ref_cycles_steps"], seed=1),
            cycles("cycles_steps_ref", s, mode["ref_cycles_steps"])]
    jobs += [stbvh("fixed_%d" % n, s, steps=n) for n in FIXED_STEPS]
    jobs += [stbvh("auto_%g" % t, s, auto=t) for t in AUTO_TOLERANCES]
    jobs += [cycles("cycles_%d" % k, s, k) for k in CYCLES_STEPS]
    return jobs


def compared_names():
    return (["fixed_%d" % n for n in FIXED_STEPS] + ["auto_%g" % t for t in AUTO_TOLERANCES] +
            ["cycles_%d" % k for k in CYCLES_STEPS])


def equal_time_jobs(results, mode):
    """Each compared method again, with the samples that fit the scene's time budget (the median wall
    time at equal samples). STBVH's fixed cost is its wall time less its render seconds; Cycles' is
    estimated from its two reference-step renders at different samples (fixed + per sample x spp)."""
    s = mode["samples"]
    names = compared_names()
    budget = sorted(results[n]["wall_seconds"] for n in names)[len(names) // 2]
    a, b = results["cycles_steps_ref"], results["cycles_ref"]
    per_sample = max(1e-9, (b["wall_seconds"] - a["wall_seconds"]) / (mode["ref_samples"] - s))
    cycles_fixed = max(0.0, a["wall_seconds"] - s * per_sample)
    jobs = []
    for n in names:
        rec = results[n]
        job = dict(rec["job"], name=n + "_eqtime")
        if job["engine"] == "STBVH":
            fixed = rec["wall_seconds"] - rec["render_seconds"]
            per = rec["render_seconds"] / s
        else:
            fixed = min(cycles_fixed, 0.9 * rec["wall_seconds"])
            per = (rec["wall_seconds"] - fixed) / s
        job["samples"] = int(max(1, min(4 * mode["ref_samples"], round((budget - fixed) / per))))
        jobs.append(job)
    return budget, jobs


def curve_jobs(mode, auto_tolerance, cycles_k):
    """Error against time as samples grow: stbvh and per_segment at Auto, Cycles at cycles_k."""
    jobs = []
    for spp in mode["curve_samples"]:
        jobs.append(stbvh("curve_stbvh_%d" % spp, spp, auto=auto_tolerance, method="stbvh"))
        jobs.append(stbvh("curve_per_segment_%d" % spp, spp, auto=auto_tolerance, method="per_segment"))
        jobs.append(cycles("curve_cycles_%d" % spp, spp, cycles_k))
    return jobs


def baked_jobs(mode):
    """The fixed step counts again with rigid objects baked at their vertex steps (linear vertex motion,
    the paper's model) instead of instanced (slerped transforms): what a vertex step buys."""
    return [stbvh("baked_%d" % n, mode["samples"], steps=n, bake=True) for n in FIXED_STEPS]


def baked_names():
    return ["baked_%d" % n for n in FIXED_STEPS]


def crop_jobs(mode, auto_tolerance):
    """The crop grid's renders at the reference's samples (and seed): 2, 5 and 17 vertex steps (rigid
    objects baked, where the steps show), 2 transform samples (instanced) and Auto."""
    r = mode["ref_samples"]
    return ([stbvh("crop_baked_%d" % n, r, steps=n, seed=1, bake=True) for n in (2, 5, 17)] +
            [stbvh("crop_fixed_2", r, steps=2, seed=1), stbvh("crop_auto", r, auto=auto_tolerance, seed=1)])
