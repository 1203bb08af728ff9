"""The report's markdown: machine, tables, answers and plot links."""
import os

import paper_tables


def pct(x):
    return "—" if x is None or x != x else "%.2f" % (100 * x)


def kib(b):
    return "—" if not b else "%.0f" % (b / 1024)


def secs(x):
    return "—" if x is None else "%.2f" % x


def ms(x):
    return "—" if x is None else "%.1f" % (1000 * x)


def steps_text(r):
    if r["method"] == "auto":
        per = r.get("steps_per_object") or {}
        moving = sorted({n for n in per.values() if n > 1})
        return "Auto → %s" % ("/".join(map(str, moving)) or "1")
    return str(r["steps"])


def label(r):
    n = r["name"]
    if r["method"] == "auto":
        return "Auto tol %s" % n.split("_", 1)[1]
    if r["method"] == "cycles":
        return "Cycles motion_steps %s" % n.split("_", 1)[1]
    if r["method"] == "baked":
        return "STBVH fixed, rigid baked"
    return "STBVH fixed"


def equal_samples_table(rows):
    out = ["| method | steps | spp | wall s | build ms | render s | BVH KiB | RMSE frame % | RMSE blurred % "
           "| motion err frame % | motion err blurred % |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        out.append("| %s | %s | %d | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            label(r), steps_text(r), r["samples"], secs(r["wall"]), ms(r["build"]), secs(r["render"]),
            kib(r["bytes"]), pct(r["error"]["frame"]), pct(r["error"]["blur"]), pct(r["motion"]["frame"]),
            pct(r["motion"]["blur"])))
    return out


def equal_time_table(rows, budget):
    out = ["Budget: %.2f s wall per render (the median at equal samples)." % budget, "",
           "| method | steps | spp | wall s | RMSE frame % | RMSE blurred % |", "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        e = r.get("eqtime")
        if e:
            out.append("| %s | %s | %d | %s | %s | %s |" % (label(r), steps_text(r), e["samples"], secs(e["wall"]),
                                                          pct(e["error"]["frame"]), pct(e["error"]["blur"])))
    return out


def renders_text(scenes):
    """When the scenes were rendered: scenes with the same stamp together."""
    groups = {}
    for s in scenes:
        groups.setdefault(repr(s.get("rendered")), (s.get("rendered"), []))[1].append(s["name"])
    out = []
    for st, names in groups.values():
        if not st:
            out.append("%s: unknown" % ", ".join(names))
            continue
        mm = st["machine"]
        took = st.get("note") or "%.0f min" % (st["seconds"] / 60)
        out.append("%s at %s, commit %s, load %s, %s" % (", ".join(names), mm["date"], mm["commit"],
                                                      " ".join(mm["load"]), took))
    return "; ".join(out)


def paper_section(paper):
    """The paper's Tables 2 and 3 on our scenes (bench_accel --paper), or why they are missing."""
    L = ["", "## The paper's Tables 2 and 3 on our scenes", ""]
    if not paper or not paper.get("output"):
        return L + ["Not in this run: %s." % (paper or {}).get("note", "not run")]
    out = paper["output"]
    L += ["Command: `%s` (native/bench/paper_scenes.h, paper_table.h); the whole output is in "
          "[paper_%s.txt](paper_%s.txt). The machine was shared and loaded (the load averages below): "
          "absolute Mrays/s and build rates are low and noisy; the ratios are measured side by side in one run "
          "(interleaved slices), render ratios are medians over runs." % (
              paper["command"], paper.get("mode", "full"), paper.get("mode", "full")), ""]
    L += ["```"] + paper_tables.header_lines(out) + ["```", "", "Scenes:", ""]
    L += ["- %s" % l for l in paper_tables.scene_lines(out)]
    L += ["", paper_tables.tables(out)]
    return L


def write(path, run, plots):
    m, mode = run["machine"], run["mode"]
    rel = lambda p: os.path.relpath(p, os.path.dirname(path))  # noqa: E731
    L = ["# Speed against error (%s run)" % run["mode_name"], "",
         "Written by `%s` (native/bench/report/run_report.py). Do not edit by hand." % run["command"], "",
         "- Machine: %s, %s cores; %s; %s" % (m["cpu"], m["cores"], m["compiler"], m["blender"]),
         "- Date: %s; commit %s; load average at start %s (when this report was written)" % (
             m["date"], m["commit"], " ".join(m["load"])),
         "- Renders: %s." % renders_text(run["scenes"]),
         "- **Timings were taken on a shared, loaded machine** (2 cores, up to 5 agents building and "
         "testing at once): compare figures within one table, not across runs.",
         "- Frames %dx%d; compared renders %d spp; references %d spp with %d steps (STBVH) and Cycles "
         "motion_steps %d (%d steps); one render of each configuration (no repeats)." % (
             mode["res"][0], mode["res"][1], mode["samples"], mode["ref_samples"], mode["ref_steps"],
             mode["ref_cycles_steps"], run["ref_cycles_count"]),
         "",
         "## How the errors are measured", "",
         "- Every render goes through the add-on in `blender -b` (`bpy.ops.render.render`), Cycles with the "
         "conventions note's recipe (CPU, no denoise, no adaptive sampling, clamps 0). *wall s* is the whole "
         "render call (motion sampling, export, BVH build, rendering); *build ms*, *render s* and *BVH KiB* are "
         "the add-on's `engine.LAST` figures (Cycles does not expose them to Python: —).",
         "- *RMSE* is against the engine's own reference (STBVH against STBVH, Cycles against Cycles: their "
         "shading differs slightly, Principled diffuse), as a percentage of the reference's mean; *frame* over "
         "all pixels, *blurred* over the pixels where the reference's steps at the compared samples differ from "
         "the same render without motion blur (same samples and seed, so static pixels are identical) by "
         "more than 2% of the mean. References use another seed than the compared renders; their own noise "
         "is part of every RMSE (a floor of about the reference's noise).",
         "- *motion err* is against the reference's step count rendered at the same samples and seed: the "
         "sample pattern is the same, so it is the motion error alone (equal samples). *RMSE* includes "
         "the noise; the equal-time table renders every method again with the samples that fit the budget.",
         "- Fixed steps set the add-on's Override Steps (every moving object); Auto sets every mesh to Auto "
         "with the tolerance in world units and 65 dense samples; Cycles motion_steps k gives 2^k+1 steps.",
         "- **What a step is.** A deforming mesh (the walker's skin, the crowd's bodies) is baked: N steps are "
         "N vertex positions per vertex, linearly interpolated between steps (the paper's model). A rigid "
         "moving object (the rotor's blades, the train's wheels and body) is an *instance* of a static "
         "prototype since instancing landed (issue 11): for it, \"fixed N\" means N *transform samples*, "
         "interpolated decomposed (linear translation and scale, slerped rotation) as Cycles interpolates an "
         "object's transform between its motion steps. So for rigid parts STBVH's steps and Cycles' steps buy "
         "the same thing (an arc between samples, not a chord), and the BVH bytes of a rigid object grow with "
         "the transform samples (instance data and the top-level tree), not with its triangles. The steps "
         "column shows the count per object (Auto: the distinct counts above 1). On the convergence "
         "scene, the rows *STBVH fixed, rigid baked* switch instancing off (the add-on's Instance Rigid "
         "Objects), so that rigid objects are baked at N vertex steps: what a vertex step buys.",
         ""]
    L += ["## Answers (%s run)" % run["mode_name"], "",
          "| scene | blurred pixels | fixed steps for motion err ≤ 1% (blurred) | the same, rigid objects baked "
          "| Cycles vs STBVH reference RMSE % |",
          "|---|---:|---:|---:|---:|"]
    for s in run["scenes"]:
        baked = "—" if not s.get("baked") else s["baked_steps_1pct"] or "> %d" % max(r["steps"] for r in s["baked"])
        L.append("| %s | %d | %s | %s | %s |" % (s["name"], s["mask_pixels"], s["steps_1pct"] or "> %d" % mode["ref_steps"],
                                                 baked, pct(s["cycles_vs_stbvh"])))
    L += ["", "Auto against the cheapest fixed count with no larger motion error (blurred pixels):", "",
          "| scene | Auto | steps | motion err % | wall s | KiB | cheapest fixed | motion err % | wall s | KiB |",
          "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for s in run["scenes"]:
        for a, f in s["auto_vs_fixed"]:
            L.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
                s["name"], label(a), steps_text(a), pct(a["motion"]["blur"]), secs(a["wall"]), kib(a["bytes"]),
                f["steps"] if f else "none", pct(f["motion"]["blur"]) if f else "—", secs(f["wall"]) if f else "—",
                kib(f["bytes"]) if f else "—"))
    c = run["curve"]
    L += ["", "Convergence on the %s scene (blurred pixels, each against its own reference): time to "
          "reach %.2f%% RMSE (the largest final error, so every method reaches it):" % (c["scene"], 100 * c["target"]), ""]
    tc = c["times"].get("cycles")
    for meth, t in c["times"].items():
        ratio = "" if meth == "cycles" or not (t and tc) else " (%.2f× Cycles' time)" % (t / tc)
        L.append("- %s: %s s%s" % (meth, secs(t), ratio))
    L += ["", "stbvh and per_segment return the same hits, so their images are identical and only their "
          "times differ; the error includes the reference's own noise."]
    L += ["", "Settings: STBVH and per_segment at Auto tolerance %g; Cycles at motion_steps %d." % (
        c["auto_tolerance"], c["cycles_k"]), "", "| method | spp | wall s | RMSE blurred % |", "|---|---:|---:|---:|"]
    for meth, pts in c["points"].items():
        for t, e, spp in pts:
            L.append("| %s | %d | %s | %s |" % (meth, spp, secs(t), pct(e)))
    L += ["", "## Plots", ""] + ["- %s: [%s](%s)" % (k, os.path.basename(p), rel(p)) for k, p in plots.items()]
    L += ["", "The crop grid shows the rotor with its blades baked at 2, 5 and 17 vertex steps (linear vertex "
          "motion: chords), instanced with 2 transform samples (slerped: arcs) and at Auto (tolerance %g) "
          "beside the reference, all at the reference's samples (%d)." % (c["auto_tolerance"], mode["ref_samples"]),
          "", "Budget note: in the equal-time tables a method whose fixed cost (motion sampling, export, "
          "build) exceeds the budget gets 1 sample; that is what it gives for that budget."]
    for s in run["scenes"]:
        L += ["", "## Scene: %s" % s["name"], "", "### Equal samples", ""] + equal_samples_table(s["rows"] + s.get("baked", []))
        L += ["", "### Equal time", ""] + equal_time_table(s["rows"], s["budget"])
    L += paper_section(run.get("paper"))
    L += ["", "## Not in this report", ""]
    L += ["- Scene %s: skipped (set STBVH_SCENES to the glTF models' folder)." % s for s in run.get("skipped", [])]
    L += [
          "- Cycles' BVH bytes and build time (not exposed to Python in Blender 3.4).",
          "- Repeats: each configuration is rendered once; timings are single measurements on a shared machine.",
          "", "CesiumMan (walker scene) is © 2017 Cesium, CC-BY 4.0.", ""]
    with open(path, "w") as f:
        f.write("\n".join(L))
