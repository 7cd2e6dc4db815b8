#!/usr/bin/env python3
"""Cross-check comzmp's C3D writer with ezc3d (the reference reader).

For every C3D file under ../shared/data/c3d (or under the folders given as arguments, such as the
output of `comzmp simulate`): `comzmp convert FILE --to c3d` writes a copy; ezc3d must
read the copy, and its points, analog channels and force-plate COPs must equal what ezc3d reads from
the original (where ezc3d can read the original: it cannot read SGI/MIPS files) and what comzmp reads
(`comzmp convert --to csv`). Exits 1 on any difference. Run from the repository root after
`cargo build --release`; needs `pip install ezc3d numpy`.
"""
import glob
import os
import subprocess
import sys
import tempfile

import ezc3d
import numpy as np

BIN = os.path.join("target", "release", "comzmp")
DATA = os.path.join("..", "shared", "data", "c3d")


def run(*args):
    subprocess.run([BIN, *args], check=True)


def ezc3d_read(path):
    c = ezc3d.c3d(path, extract_forceplat_data=True)
    pts = np.array(c["data"]["points"][:3], dtype=float)  # 3 x points x frames, file units
    unit = c["parameters"]["POINT"]["UNITS"]["value"]
    scale = {"mm": 1e-3, "m": 1.0, "cm": 1e-2}.get(unit[0].strip() if unit else "mm", 1e-3)
    cops = [np.array(p["center_of_pressure"][:2], dtype=float) * 1e-3 for p in c["data"]["platform"]]
    forces = [np.array(p["force"], dtype=float) for p in c["data"]["platform"]]
    return pts * scale, np.array(c["data"]["analogs"][0], dtype=float), cops, forces


def ours(path, tmp):
    out = os.path.join(tmp, "ours.csv")
    run("convert", path, "--to", "csv", "-o", out)
    a = np.genfromtxt(out, delimiter=",", skip_header=1)
    a = np.atleast_2d(a)[:, 1:]
    n = a.shape[1] // 3
    return a.reshape(a.shape[0], n, 3).transpose(2, 1, 0)  # 3 x points x frames, m


def close(a, b, rel, name, what):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        print(f"FAIL {name}: {what}: shapes {a.shape} vs {b.shape}")
        return False
    m = np.isfinite(a) & np.isfinite(b) & (a != 0) & (b != 0)
    if not m.any():
        return True
    err = np.max(np.abs(a[m] - b[m]) / (1e-3 + np.abs(b[m])))
    ok = err <= rel
    print(f"{'ok  ' if ok else 'FAIL'} {name}: {what}: max relative difference {err:.2e}")
    return ok


def main():
    roots = sys.argv[1:] or [DATA]
    files = sorted(f for r in roots for f in glob.glob(os.path.join(r, "**", "*.[cC]3[dD]"), recursive=True))
    if not files:
        print(f"no C3D files under {', '.join(roots)}")
        return 1
    good = True
    with tempfile.TemporaryDirectory() as tmp:
        for f in files:
            name = os.path.relpath(f, DATA) if f.startswith(DATA) else f
            copy = os.path.join(tmp, "copy.c3d")
            run("convert", f, "--to", "c3d", "-o", copy)
            cp, ca, cc, cf = ezc3d_read(copy)
            mine = ours(f, tmp)
            good &= close(cp, mine, 1e-6, name, "points, ezc3d(copy) vs comzmp(original)")
            try:
                op, oa, oc, of = ezc3d_read(f)
            except Exception as e:  # ezc3d cannot read SGI/MIPS files
                print(f"note {name}: ezc3d cannot read the original ({type(e).__name__}); copy checked against comzmp only")
                continue
            good &= close(cp, op, 1e-6, name, "points, ezc3d(copy) vs ezc3d(original)")
            good &= close(ca, oa, 1e-6, name, "analog, ezc3d(copy) vs ezc3d(original)")
            for k, (x, y) in enumerate(zip(cf, of)):
                good &= close(x, y, 1e-5, name, f"plate {k + 1} force, ezc3d(copy) vs ezc3d(original)")
            # comzmp's per-plate COP (no ZERO baseline, as ezc3d) against ezc3d's on the original.
            cop_csv = os.path.join(tmp, "cop.csv")
            run("cop", f, "--zero", "never", "--min-fz-n", "20", "-o", cop_csv)
            ours_cop = np.atleast_2d(np.genfromtxt(cop_csv, delimiter=",", skip_header=1))
            for k in range(len(oc)):
                mx, my = ours_cop[:, 1 + 5 * k + 3], ours_cop[:, 1 + 5 * k + 4]
                loaded = np.isfinite(mx) & (np.abs(of[k][2]) >= 20.0)
                if loaded.any():
                    err = max(np.max(np.abs(mx[loaded] - oc[k][0][loaded])), np.max(np.abs(my[loaded] - oc[k][1][loaded])))
                    ok = err <= 1e-6
                    good &= ok
                    print(f"{'ok  ' if ok else 'FAIL'} {name}: plate {k + 1} COP, comzmp vs ezc3d(original): max difference {err:.2e} m over {loaded.sum()} loaded samples")
            for k, (x, y) in enumerate(zip(cc, oc)):
                # The COP of an unloaded plate is noise over noise: compare where |Fz| >= 20 N.
                loaded = np.abs(of[k][2]) >= 20.0
                good &= close(x[:, loaded], y[:, loaded], 1e-5, name, f"plate {k + 1} COP (loaded samples), ezc3d(copy) vs ezc3d(original)")
    print("all files agree" if good else "DIFFERENCES FOUND")
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
