#!/usr/bin/python3
"""Speed against error: build the scenes, render every configuration through the add-on and Cycles in
``blender -b``, and write the report with its tables and plots.

    /usr/bin/python3 native/bench/report/run_report.py [--mode quick|full] [--work DIR] [--scenes a,b]

Writes native/bench/report/REPORT_<mode>.md, plots_<mode>/*.png, results_<mode>.json (figures
without images) and paper_<mode>.txt (the output of ``bench_accel --paper``: the paper's Tables 2 and 3
on our scenes); the renders themselves go to --work (default build/bench_report_<mode>).
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))

import analysis  # noqa: E402
import jobs  # noqa: E402
import link_results  # noqa: E402
import machine  # noqa: E402
import metrics  # noqa: E402
import paper_tables  # noqa: E402
import plots  # noqa: E402
import report_md  # noqa: E402
import shared_scenes  # noqa: E402
from modes import CURVE_SCENE, MODES, PAPER_TABLES, SCENES, cycles_steps_count  # noqa: E402

BLENDER = os.environ.get("BLENDER", "blender")
#: The crop grid's renders (jobs.crop_jobs) and the reference.
CROPS = ("crop_baked_2", "crop_baked_5", "crop_baked_17", "crop_fixed_2", "crop_auto", "ref")


def blender_env():
    env = dict(os.environ)
    build_py = os.path.join(ROOT, "build", "python")
    if "STBVH_PYTHON_DIR" not in env and os.path.isdir(os.path.join(build_py, "stbvh")):
        env["STBVH_PYTHON_DIR"] = build_py
    return env


def run(cmd):
    p = subprocess.run(cmd, env=blender_env(), capture_output=True, text=True)
    if p.returncode != 0 or "Traceback" in p.stderr:
        sys.stdout.write(p.stdout[-3000:])
        sys.stderr.write(p.stderr[-3000:])
        raise SystemExit("failed: %s" % " ".join(cmd))
    for line in p.stdout.splitlines():
        if line.startswith("bench:"):
            print("  " + line, flush=True)


def make_scene(script, path, mode, frame):
    run([BLENDER, "-b", "--factory-startup", "--python", os.path.join(ROOT, "blend_scenes", script), "--",
         path, "--res-x", str(mode["res"][0]), "--res-y", str(mode["res"][1]),
         "--samples", str(mode["samples"]), "--frame", str(frame)])


def load(out_dir):
    """Every render's figures and image in a scene's directory: ({name: figures}, {name: image})."""
    results, images = {}, {}
    for fn in sorted(os.listdir(out_dir)):
        if fn.endswith(".npy"):
            name = fn[:-4]
            with open(os.path.join(out_dir, name + ".json")) as f:
                results[name] = json.load(f)
            images[name] = np.load(os.path.join(out_dir, fn))
    with open(os.path.join(out_dir, "plan_done.json")) as f:
        return results, images, json.load(f)


def render_stamp(out, work):
    """When, where and how long a scene's renders were made: its rendered.json, else the run's
    render_run.json in ``work`` (a run made before the stamps), else None."""
    for path in (os.path.join(out, "rendered.json"), os.path.join(work, "render_run.json")):
        if os.path.exists(path):
            with open(path) as f:
                return json.load(f)
    return None


def reusable(out, mode, with_curve):
    """Whether ``out`` holds a finished render set of this mode (plan_done.json written last)."""
    try:
        with open(os.path.join(out, "plan.json")) as f:
            plan = json.load(f)
    except OSError:
        return False
    return os.path.exists(os.path.join(out, "plan_done.json")) and plan == {"mode": mode, "curve": with_curve}


def bench_scene(name, script, frame, mode, work, with_curve, reuse=False):
    out = os.path.join(work, name)
    reused = reuse and reusable(out, json.loads(json.dumps(mode)), with_curve)
    if reuse and not reused:
        raise SystemExit("--reuse: %s holds no finished renders of this mode for scene %s" % (out, name))
    if reused:
        print("scene %s: reusing the renders in %s" % (name, out), flush=True)
    else:
        if os.path.isdir(out):
            shutil.rmtree(out)
        os.makedirs(out)
        blend = os.path.join(out, name + ".blend")
        print("scene %s" % name, flush=True)
        stamp, t0 = {"machine": machine.describe(ROOT, BLENDER)}, time.time()
        make_scene(script, blend, mode, frame)
        plan = os.path.join(out, "plan.json")
        with open(plan, "w") as f:
            json.dump({"mode": mode, "curve": with_curve}, f)
        run([BLENDER, "-b", blend, "--python", os.path.join(HERE, "render_configs.py"), "--", plan, out])
        with open(os.path.join(out, "rendered.json"), "w") as f:
            json.dump(dict(stamp, seconds=time.time() - t0), f)
    results, images, done = load(out)
    rows, mask = analysis.scene_rows(results, images, jobs.compared_names())
    baked, _ = analysis.scene_rows(results, images, [n for n in jobs.baked_names() if n in results])
    s = {"name": name, "reused": reused, "rendered": render_stamp(out, work), "rows": rows, "baked": baked,
         "baked_steps_1pct": analysis.steps_for(baked, method="baked"), "budget": done["budget"], "mask_pixels": int(mask.sum()),
         "steps_1pct": analysis.steps_for(rows), "auto_vs_fixed": analysis.auto_against_fixed(rows),
         "cycles_vs_stbvh": metrics.relative_rmse(images["cycles_ref"], images["ref"])}
    curve = None
    if with_curve:
        points, target, times = analysis.curve(results, images, mask, mode)
        curve = {"scene": name, "points": points, "target": target, "times": times,
                 "auto_tolerance": done["curve_auto_tolerance"], "cycles_k": done["curve_cycles_k"]}
    return s, images, mask, curve


def paper_step(mode_name, skip, reuse=False):
    """Run bench_accel --paper and save its output to paper_<mode>.txt (``reuse``: read the saved one);
    returns {command, output, mode, note}."""
    path = os.path.join(HERE, "paper_%s.txt" % mode_name)
    if reuse:
        command, output = paper_tables.load(path)
        if not output:
            raise SystemExit("--reuse-paper: no %s" % path)
        return {"command": command, "output": output, "mode": mode_name, "note": "saved output"}
    model = shared_scenes.model_path("Horse.glb")
    if skip or not model:
        note = "skipped (--no-paper)" if skip else "skipped: Horse.glb not in %s" % shared_scenes.scenes_dir()
        return {"command": None, "output": None, "note": note}
    print("paper tables: bench_accel --paper", flush=True)
    t0 = time.time()
    command, output = paper_tables.run(ROOT, PAPER_TABLES[mode_name], model)
    if output is None:
        return {"command": command, "output": None, "note": "not built (%s missing)" % command.split()[0]}
    paper_tables.save(path, command, output)
    return {"command": command, "output": output, "mode": mode_name, "note": "%.0f s" % (time.time() - t0)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=sorted(MODES), default="full")
    ap.add_argument("--work")
    ap.add_argument("--reuse", action="store_true",
                    help="use the finished renders in --work of an earlier run of the same mode and scenes "
                         "(re-analyse, run the paper's tables and rewrite the report without rendering)")
    ap.add_argument("--no-paper", action="store_true", help="skip bench_accel --paper (the paper's tables)")
    ap.add_argument("--reuse-paper", action="store_true",
                    help="quote the saved paper_<mode>.txt (from paper_tables.py --mode M) instead of running bench_accel")
    ap.add_argument("--scenes", help="comma-separated subset of %s (default all)" % ",".join(s[0] for s in SCENES))
    args = ap.parse_args()
    mode = MODES[args.mode]
    work = os.path.abspath(args.work or os.path.join(ROOT, "build", "bench_report_" + args.mode))
    os.makedirs(work, exist_ok=True)
    plot_dir = os.path.join(HERE, "plots_" + args.mode)
    os.makedirs(plot_dir, exist_ok=True)
    info = machine.describe(ROOT, BLENDER)
    t0 = time.time()
    wanted = set(args.scenes.split(",")) if args.scenes else None
    scenes, curve = [], None
    todo = [sc for sc in SCENES if not wanted or sc[0] in wanted]
    skipped = ["%s (%s not in %s)" % (sc[0], sc[3], shared_scenes.scenes_dir())
               for sc in todo if sc[3] and not shared_scenes.model_path(sc[3])]
    todo = [sc for sc in todo if not sc[3] or shared_scenes.model_path(sc[3])]
    for s in skipped:
        print("skipping scene", s)
    curve_scene = CURVE_SCENE if any(sc[0] == CURVE_SCENE for sc in todo) else todo[0][0]
    for name, script, frame, _ in todo:
        s, images, mask, c = bench_scene(name, script, frame, mode, work, name == curve_scene, args.reuse)
        scenes.append(s)
        if c:
            curve, cimages, cmask = c, images, mask
    paper = paper_step(args.mode, args.no_paper, args.reuse_paper)
    by_scene = {s["name"]: s["rows"] + s["baked"] for s in scenes}
    p = {"error against steps": plots.error_vs_steps(by_scene, os.path.join(plot_dir, "error_vs_steps.png")),
         "error against render time": plots.error_vs_time(by_scene, os.path.join(plot_dir, "error_vs_time.png")),
         "bytes against error": plots.bytes_vs_error(by_scene, os.path.join(plot_dir, "bytes_vs_error.png")),
         "convergence (%s)" % curve_scene: plots.convergence(curve["points"], curve["target"],
                                                            os.path.join(plot_dir, "convergence.png")),
         "crop grid (%s)" % curve_scene: plots.crop_grid(
             [cimages[n] for n in CROPS],
             ["2 vertex steps", "5 vertex steps", "17 vertex steps", "2 transform samples",
              "Auto %g" % curve["auto_tolerance"], "reference"], cmask,
             os.path.join(plot_dir, "%s_crops.png" % curve_scene))}
    command = "./dev bench quick" if args.mode == "quick" else "./dev bench"
    run_info = {"mode_name": args.mode, "skipped": skipped, "mode": mode, "machine": info, "scenes": scenes, "curve": curve,
                "command": command, "paper": paper, "ref_cycles_count": cycles_steps_count(mode["ref_cycles_steps"]),
                "seconds": time.time() - t0}
    report = os.path.join(HERE, "REPORT_%s.md" % args.mode)
    report_md.write(report, run_info, p)
    with open(os.path.join(HERE, "results_%s.json" % args.mode), "w") as f:
        json.dump({k: v for k, v in run_info.items() if k not in ("scenes", "paper")} |
                  {"scenes": [{k: v for k, v in s.items() if k != "auto_vs_fixed"} for s in scenes]},
                  f, indent=1, default=str)
    link_results.update(os.path.join(ROOT, "native", "bench", "RESULTS.md"))
    print("wrote %s (%.0f s)" % (report, time.time() - t0))


if __name__ == "__main__":
    main()
