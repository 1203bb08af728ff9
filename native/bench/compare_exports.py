"""Compare two export dumps of `sync_profile.py --dump` (every array of an ExportedScene): prints the keys only one
has and the arrays that differ (exactly: dtype, shape and bytes), and exits 1 if any do.

    python3 native/bench/compare_exports.py A.npz B.npz
"""
import sys

import numpy as np


def main(a_path, b_path):
    a, b = np.load(a_path, allow_pickle=False), np.load(b_path, allow_pickle=False)
    ka, kb = set(a.files), set(b.files)
    bad = 0
    for k in sorted(ka ^ kb):
        print("only in %s: %s" % ("A" if k in ka else "B", k))
        bad += 1
    for k in sorted(ka & kb):
        x, y = a[k], b[k]
        if x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
            print("differs: %s (%s %s / %s %s)" % (k, x.dtype, x.shape, y.dtype, y.shape))
            bad += 1
    print("%d arrays compared, %d differences" % (len(ka & kb), bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
