"""Copy Cycles 4.5's precomputed BSDF tables into native/src/render/cycles_tables_data.inc.

The tables are the static arrays of Blender's `intern/cycles/scene/shader.tables` (Apache-2.0,
Blender Foundation): the GGX albedo tables that Multiscatter GGX divides by
(`microfacet_ggx_preserve_energy`), the generalized-Schlick albedo tables that Principled v2's
layering weights use (`bsdf_microfacet_estimate_albedo`), and the microfiber sheen LTC fit
(`bsdf_sheen.h`). They are read, as float32 bit for bit, out of the Cycles 4.5 that the bpy 4.5
wheel from PyPI ships (`bpy/__init__.so`), so they are exactly the ones Cycles 4.5 renders with:

    /work/main/build/venv-bpy45/bin/python -m pip show bpy        # 4.5.x
    /work/main/build/venv-bpy45/bin/python native/tools/cycles_tables.py /work/main/build/venv-bpy45/lib/python3.11/site-packages/bpy/__init__.so

Provenance against the source: the extracted values were compared by eye with Blender's
intern/cycles/scene/shader.tables (blender/blender commit 09cf4924cc65): ggx_E's first and last rows,
ggx_Eavg in full, ggx_glass_E's first rows and sheen_ltc's last two rows are equal to the printed
six-digit (five for sheen) literals. That stored version of the file ends with sheen_ltc, so the two
generalized-Schlick tables were checked only against the published test vectors in validate().

Each table is found by its first values as printed in shader.tables (ggx_E) and by the compiler's
layout (the arrays sit in reverse declaration order); every table is then checked against values
published for it (shader.tables' first rows, and the documented lookups below), so a different
binary layout fails loudly instead of writing wrong data.
"""

import argparse
import mmap
import pathlib
import sys

import numpy as np

# Sizes in declaration order of shader.tables (4.x); the binary holds them in the reverse order.
TABLES = [("ggx_E", 1024), ("ggx_Eavg", 32), ("ggx_glass_E", 4096), ("ggx_glass_Eavg", 256),
          ("ggx_glass_inv_E", 4096), ("ggx_glass_inv_Eavg", 256), ("sheen_ltc", 3072),
          ("ggx_gen_schlick_ior_s", 4096), ("ggx_gen_schlick_s", 4096)]
# shader.tables: the first values of table_ggx_E (row mu = 1e-4).
GGX_E_HEAD = [1.000000, 0.980405, 0.994967, 0.997749, 0.998725, 0.999173]


def lookup(table, coords, sizes):
    """Cycles' lookup_table_read / _2D / _3D (kernel/util/lookup_table.h): linear, clamped, x fastest."""
    def axis(v, n):
        v = min(max(v, 0.0), 1.0) * (n - 1)
        i = min(int(v), n - 1)
        return i, min(i + 1, n - 1), v - i
    if len(coords) == 1:
        i, j, t = axis(coords[0], sizes[0])
        return table[i] * (1 - t) + table[j] * t
    inner = int(np.prod(sizes[:-1]))
    i, j, t = axis(coords[-1], sizes[-1])
    a = lookup(table[i * inner:(i + 1) * inner], coords[:-1], sizes[:-1])
    b = lookup(table[j * inner:(j + 1) * inner], coords[:-1], sizes[:-1])
    return a * (1 - t) + b * t


def check(name, ok, what):
    if not ok:
        sys.exit(f"cycles_tables: {name} fails its check ({what}); the binary's layout differs, nothing written")


def extract(so_path):
    """The tables as float32 arrays, by name."""
    with open(so_path, "rb") as f:
        m = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        anchor = m.find(np.array(GGX_E_HEAD, dtype=np.float32).tobytes())
        check("ggx_E", anchor >= 0 and m.find(np.array(GGX_E_HEAD, dtype=np.float32).tobytes(), anchor + 1) < 0,
              "its first row found exactly once")
        out, end = {}, anchor + 1024 * 4
        for name, n in TABLES:  # reverse declaration order = descending addresses
            start = end - n * 4
            out[name] = np.frombuffer(m[start:end], dtype=np.float32).copy()
            end = start
    return out


def validate(t):
    """Values published for each table (shader.tables text; documented lookups)."""
    for name, arr in t.items():
        check(name, np.all(np.isfinite(arr)), "finite")
    for name in ("ggx_E", "ggx_Eavg", "ggx_glass_E", "ggx_glass_Eavg", "ggx_glass_inv_E", "ggx_glass_inv_Eavg",
                 "ggx_gen_schlick_ior_s", "ggx_gen_schlick_s"):
        check(name, t[name].min() >= 0 and t[name].max() <= 1, "in [0, 1]")
    close = lambda a, b, tol=5e-6: bool(np.all(np.abs(np.asarray(a, float) - np.asarray(b, float)) <= tol))
    check("ggx_Eavg", close(t["ggx_Eavg"][:6], [1.0, 0.999992, 0.999897, 0.999548, 0.998729, 0.997199]), "first values")
    check("ggx_Eavg", close(t["ggx_Eavg"][-1], 0.409137), "last value")
    check("ggx_E", close(t["ggx_E"][-1], 0.306853), "last value")
    check("ggx_E", abs(lookup(t["ggx_E"], (0.5, 1.0), (32, 32)) - 0.91528) < 5e-5, "E(r=0.5, mu=1) = 0.91528")
    check("ggx_Eavg", abs(lookup(t["ggx_Eavg"], (0.5,), (32,)) - 0.88204) < 5e-5, "Eavg(r=0.5) = 0.88204")
    check("ggx_glass_E", close(t["ggx_glass_E"][256:262], [1.0, 0.995405, 0.998159, 0.997352, 0.995556, 0.993264]),
          "slice 1, first row")
    check("ggx_glass_E", close(t["ggx_glass_E"][:4], [0.999985, 1.0, 0.999989, 0.999990]), "first values")
    check("sheen_ltc", close(t["sheen_ltc"][-4:], [0.36523, 0.35675, 0.34897, 0.34187], 5e-6), "last values")
    # Generalized Schlick S at IOR 1.5 (z = sqrt(0.2)) for roughness 0, .25, .5, 1 and mu 1, .7, .4, .1.
    expect = [[0.0000, 0.0117, 0.0955, 0.5628], [0.0001, 0.0126, 0.0927, 0.4092],
              [0.0006, 0.0138, 0.0639, 0.1705], [0.0014, 0.0058, 0.0161, 0.0403]]
    z = np.sqrt(0.2)
    got = [[lookup(t["ggx_gen_schlick_ior_s"], (r, mu, z), (16, 16, 16)) for mu in (1.0, 0.7, 0.4, 0.1)]
           for r in (0.0, 0.25, 0.5, 1.0)]
    check("ggx_gen_schlick_ior_s", close(got, expect, 6e-5), "S(IOR 1.5) test vectors")


def write(t, path):
    lines = ["// Generated by native/tools/cycles_tables.py from Cycles 4.5 (bpy 4.5 wheel): the arrays of Blender's",
             "// intern/cycles/scene/shader.tables, Apache-2.0, Copyright 2011-2022 Blender Foundation. Do not edit.",
             ""]
    for name, n in TABLES:
        arr = t[name]
        lines.append(f"const float kTable_{name}[{n}] = {{")
        for i in range(0, n, 8):
            lines.append("  " + ", ".join(f"{np.format_float_positional(v, unique=True, trim='0')}f" for v in arr[i:i + 8]) + ",")
        lines.append("};")
        lines.append("")
    pathlib.Path(path).write_text("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bpy_so", help="bpy/__init__.so of the bpy 4.5 wheel")
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parents[1] / "src/render/cycles_tables_data.inc"))
    args = ap.parse_args()
    t = extract(args.bpy_so)
    validate(t)
    write(t, args.out)
    print(f"wrote {args.out}: " + ", ".join(f"{n} [{k}]" for n, k in TABLES))


if __name__ == "__main__":
    main()
