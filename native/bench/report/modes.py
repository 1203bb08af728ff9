"""The two sizes of the report: ``quick`` (about 5 minutes on 2 cores) and ``full`` (under an hour).

The full run was planned at 320x240, 64 spp and 1024-spp references (estimated 1.5-2 hours). On the
shared 2-core machine (load average 14-18 on 2 cores: each process got about a tenth of a core) a
first start at 256x192, 32 spp and 512-spp references had not finished its first reference render
after 8 minutes, so the full run is sized to 192x144 (4x the quick run's pixels), 16 spp and 256-spp
references, with 129-step references and a 256-spp point on the convergence curve. The references'
noise adds about 3% to an RMSE at 16 spp (sqrt(1 + 16/256)); the motion errors (same samples and seed
as their reference) do not depend on it."""

#: Per mode: frame size, samples of the compared renders, of the references, the reference's steps
#: (and the Cycles motion_steps giving the same count, see cycles_steps_count) and the spp list of
#: the convergence curve.
MODES = {
    "quick": {"res": (96, 72), "samples": 16, "ref_samples": 256, "ref_steps": 65,
              "ref_cycles_steps": 6, "curve_samples": [4, 16, 64]},
    "full": {"res": (192, 144), "samples": 16, "ref_samples": 256, "ref_steps": 129,
             "ref_cycles_steps": 7, "curve_samples": [4, 16, 64, 256]},
}

#: Per mode: rays per scene, runs (the render ratios are medians over runs) and repeats (each slice of
#: rays is timed as the best of that many passes, which filters out preemption) of the paper's tables
#: (``bench_accel --paper``); not part of MODES, so that a mode's finished renders stay reusable.
PAPER_TABLES = {"quick": {"rays": 5000, "runs": 5, "repeat": 1}, "full": {"rays": 30000, "runs": 5, "repeat": 2}}

#: The fixed step counts, Auto tolerances (world units) and Cycles motion_steps of the issue.
FIXED_STEPS = [2, 3, 5, 9, 17, 33, 65]
AUTO_TOLERANCES = [0.01, 0.003, 0.001]
CYCLES_STEPS = [1, 2, 3, 4, 5]

#: The scenes: (name, make script in blend_scenes/, frame, the model it needs from ../shared/scenes).
SCENES = [("demo", "make_demo.py", 12, None), ("rotor", "make_rotor.py", 5, None),
          ("walker", "make_walker.py", 20, "CesiumMan.glb"), ("crowd", "make_crowd.py", 6, None),
          ("spinner", "make_spinner.py", 5, None)]

#: The scene of the convergence curve and the crop grid.
CURVE_SCENE = "rotor"


def cycles_steps_count(k):
    """Cycles' motion_steps k gives 2^k + 1 time samples (blender/object.cpp: (2 << (k - 1)) + 1)."""
    return (2 << (k - 1)) + 1
