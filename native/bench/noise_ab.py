"""Seed-to-seed noise of two builds of the module on a scene dump (blend_scenes/dump_scene.py): each build renders
the dump with seeds 0 and 1 in fresh processes; prints each build's RMSE between its two images and its mean, and
the difference of the means. With ab_render_dump.py's times it tells whether a change that saves rays costs noise.

    /usr/bin/python3 native/bench/noise_ab.py DUMP.npz BUILD_A/python BUILD_B/python [--samples 16] [--bounces 8]
"""

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

from ab_render_dump import CHILD  # the same child process, given a seed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dump")
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--bounces", type=int, default=8)
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="noise_ab_")
    means = {}
    for name, module in (("A", args.a), ("B", args.b)):
        images = []
        for seed in (0, 1):
            path = os.path.join(tmp, "%s%d.npy" % (name, seed))
            subprocess.run([sys.executable, "-c", CHILD, module, args.dump, str(args.samples), str(args.bounces),
                            "0", path, str(seed)], check=True, stdout=subprocess.DEVNULL)
            images.append(np.load(path)[..., :3].astype(np.float64))
        rmse = float(np.sqrt(((images[0] - images[1]) ** 2).mean()))
        means[name] = 0.5 * (images[0].mean() + images[1].mean())
        print("%s: seed-to-seed RMSE %.5f, mean %.5f" % (name, rmse, means[name]))
    print("mean B - A: %.6f" % (means["B"] - means["A"]))


if __name__ == "__main__":
    main()
