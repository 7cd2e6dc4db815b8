#!/usr/bin/env python3
"""A best-case Python pipeline for the point fit of a session (issue 17's baseline), and the
benchmark that times it beside `comzmp identify` on the same session.

    python3 scripts/python_baseline.py SESSION.toml            # the baseline's fit and its time
    python3 scripts/python_baseline.py bench [--trials-per-type 16] [--runs 5]
        # simulates the paper's session (128 trials) with target/release/comzmp, then times
        # `comzmp identify --bootstrap 0 --no-loto` and this baseline on it, alternately, best of
        # --runs each, and prints the ratio (wall time, this machine, the same run)

What the baseline does, as a notebook user would with the usual tools and no intervals: ezc3d reads
each trial (points and analogs, no force-plate extraction); numpy computes each TYPE 2 plate's
wrench and COP in the lab frame and the net COP of the foot plates (the ZMP), vectorised; scipy's
`sosfiltfilt` filters the COM and the ZMP at 2 Hz (order 2, the paper's), the ZMP at the analog
rate then taken at the point rate; numpy's gradient gives the derivatives; the valid start is the
file's "Valid start" event, with 0.5 s guards after it and before the end. The fit is the same
active-set idea as comzmp's structured method: label each sample S1/S2/S3 by the controller's
command against the limits, refit (limits: the median ZMP of S1 and S3; k1, k2 and the reference:
least squares on S2; omega: least squares of the acceleration on x - xZ), until the labels settle.
It has none of comzmp's checks (errors-in-variables, per-trial references, residual diagnostics):
it is the floor of what a Python pipeline costs, not a replacement.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import ezc3d
import numpy as np
from scipy import signal

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "comzmp"
GUARD_S = 0.5


def plate_cop(c, analog, number):
    """Lab-frame vertical force (N, up positive) and COP (m) of TYPE 2 plate `number` (1-based)."""
    fp = c["parameters"]["FORCE_PLATFORM"]
    k = number - 1
    ch = np.asarray(fp["CHANNEL"]["value"])[:, k].astype(int) - 1
    corners = np.asarray(fp["CORNERS"]["value"])[:, :, k] * 1e-3
    origin = np.asarray(fp["ORIGIN"]["value"])[:, k] * 1e-3
    units = c["parameters"]["ANALOG"]["UNITS"]["value"]
    to_si = np.array([1e-3 if units[i].strip().lower() == "nmm" else 1.0 for i in ch])
    w = analog[ch] * to_si[:, None]  # Fx Fy Fz Mx My Mz at the transducer, plate frame
    f, m = w[:3], w[3:]
    x = corners[:, 0] - corners[:, 1]
    y = corners[:, 0] - corners[:, 3]
    x, y = x / np.linalg.norm(x), y / np.linalg.norm(y)
    r = np.column_stack([x, y, np.cross(x, y)])  # lab_from_plate
    if origin[2] > 0:
        origin = -origin
    ms = m + np.cross(f.T, origin).T  # moment about the surface centre
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = np.vstack([-ms[1] / f[2], ms[0] / f[2], np.zeros_like(f[2])])
    cop_lab = r @ cop + corners.mean(axis=1)[:, None]
    fz_lab = (r @ f)[2]
    if fz_lab[np.argmax(np.abs(fz_lab))] < 0:  # the file stores the action on the plate
        fz_lab = -fz_lab
    return fz_lab, cop_lab


def trial_series(path, session):
    """Filtered lateral COM x, xd, xdd and ZMP at the point rate, and the valid span."""
    c = ezc3d.c3d(str(path))
    pts = c["data"]["points"]
    labels = [s.strip() for s in c["parameters"]["POINT"]["LABELS"]["value"]]
    axis = "xyz".index(session["lab"]["lateral_axis"].lstrip("-"))
    com = pts[:3, labels.index(session["com"]["point"])] * 1e-3
    analog = c["data"]["analogs"][0]
    point_hz = float(c["parameters"]["POINT"]["RATE"]["value"][0])
    analog_hz = float(c["parameters"]["ANALOG"]["RATE"]["value"][0])
    spf = int(round(analog_hz / point_hz))
    load = np.zeros(analog.shape[1])
    moment = np.zeros(analog.shape[1])
    for k in session["plates"]["feet"]:
        fz, cop = plate_cop(c, analog, k)
        fz = np.where(fz >= 20.0, fz, 0.0)
        load += fz
        moment += fz * np.nan_to_num(cop[axis])
    with np.errstate(invalid="ignore", divide="ignore"):
        zmp = moment / load
    zmp = np.interp(np.arange(zmp.size), np.flatnonzero(np.isfinite(zmp)), zmp[np.isfinite(zmp)])
    sos = signal.butter(2, 2.0, fs=point_hz, output="sos")
    x = signal.sosfiltfilt(sos, com[axis])
    zmp_f = signal.sosfiltfilt(signal.butter(2, 2.0, fs=analog_hz, output="sos"), zmp)[::spf][: x.size]
    dt = 1.0 / point_hz
    xd = np.gradient(x, dt)
    xdd = np.gradient(xd, dt)
    ev = c["parameters"].get("EVENT", {})
    times = np.asarray(ev.get("TIMES", {}).get("value", np.zeros((2, 0))))
    names = [s.strip() for s in ev.get("LABELS", {}).get("value", [])]
    start = 0
    if "Valid start" in names:
        t = times[:, names.index("Valid start")]
        start = int(round((t[0] * 60 + t[1]) * point_hz))
    lo, hi = start + int(GUARD_S * point_hz), x.size - int(GUARD_S * point_hz)
    return x[lo:hi], xd[lo:hi], xdd[lo:hi], zmp_f[lo:hi]


def fit(x, xd, xdd, zmp):
    """The active-set fit: omega, limits, k1, k2 and the reference."""
    w2 = np.linalg.lstsq((x - zmp)[:, None], xdd, rcond=None)[0][0]
    w = np.sqrt(w2)
    lo, hi = np.quantile(zmp, [0.02, 0.98])
    k1, k2, ref = 2.0, 0.5, 0.0
    labels = None
    for _ in range(50):
        u = ref + k1 * (x - ref) + k2 * xd
        new = np.where(u >= hi, 1, np.where(u <= lo, 3, 2))
        if labels is not None and np.array_equal(new, labels):
            break
        labels = new
        if (labels == 1).any():
            hi = np.median(zmp[labels == 1])
        if (labels == 3).any():
            lo = np.median(zmp[labels == 3])
        s2 = labels == 2
        a = np.column_stack([np.ones(s2.sum()), x[s2], xd[s2]])
        c0, k1, k2 = np.linalg.lstsq(a, zmp[s2], rcond=None)[0]
        ref = c0 / (1.0 - k1) if abs(1.0 - k1) > 1e-9 else 0.0
    return {"omega": w, "zmp_min_m": lo, "zmp_max_m": hi, "k1": k1, "k2": k2, "reference_m": ref}


def baseline(manifest):
    session = tomllib.loads(Path(manifest).read_text())
    base = Path(manifest).parent
    by_condition = {}
    for t in session["trial"]:
        series = trial_series(base / t["file"], session)
        by_condition.setdefault(t.get("condition", "default"), []).append(series)
    out = {}
    for cond, trials in by_condition.items():
        out[cond] = fit(*(np.concatenate(parts) for parts in zip(*trials)))
    return out


def timed(f):
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def bench(a):
    with tempfile.TemporaryDirectory() as tmp:
        sim = Path(tmp) / "session"
        subprocess.run([str(BIN), "simulate", "--out", str(sim), "--seed", "1", "--trials-per-type", str(a.trials_per_type)],
                       check=True, capture_output=True)
        # The files just written reach the disk before any run is timed (their write-back would
        # slow whichever side runs first), and one untimed run of each reads them into the cache.
        os.sync()
        manifest = str(sim / "session.toml")
        size = sum(p.stat().st_size for p in sim.rglob("*.c3d"))
        n = len(list(sim.rglob("*.c3d")))
        run = lambda: subprocess.run([str(BIN), "identify", manifest, "--bootstrap", "0", "--no-loto"],
                                     check=True, capture_output=True)
        run()
        baseline(manifest)
        # Alternated, so that both sides see the same machine (a shared host's load comes and goes).
        ours, theirs = [], []
        for _ in range(a.runs):
            ours.append(timed(run))
            theirs.append(timed(lambda: baseline(manifest)))
        ours, theirs = min(ours), min(theirs)
        print(f"session: {n} trials, {size / 1e6:.1f} MB of C3D (comzmp simulate, seed 1)")
        print(f"comzmp identify --bootstrap 0 --no-loto: {ours * 1e3:.0f} ms (best of {a.runs}, wall, process start included)")
        print(f"Python baseline (ezc3d, numpy, scipy sosfiltfilt, active-set fit): {theirs * 1e3:.0f} ms (best of {a.runs})")
        print(f"ratio: comzmp is {theirs / ours:.1f}x faster")


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "bench":
        ap = argparse.ArgumentParser()
        ap.add_argument("bench")
        ap.add_argument("--trials-per-type", type=int, default=16)
        ap.add_argument("--runs", type=int, default=5)
        bench(ap.parse_args())
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("session")
    a = ap.parse_args()
    t = time.perf_counter()
    res = baseline(a.session)
    print(f"{(time.perf_counter() - t) * 1e3:.0f} ms")
    for cond, p in res.items():
        print(cond, {k: round(float(v), 4) for k, v in p.items()})


if __name__ == "__main__":
    main()
