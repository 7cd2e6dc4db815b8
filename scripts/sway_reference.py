#!/usr/bin/env python3
"""Reference sway measures, computed with numpy and scipy for the tests of `comzmp sway`.

An independent implementation of the measures of comzmp_core::sway (docs/sway.md), from the
definitions in the literature, not from the Rust code:
  scipy.signal.butter + filtfilt (scipy's default odd padding) for the low-pass,
  scipy.signal.welch (hann, 50 % overlap, detrend='constant', density) for the spectra,
  numpy for everything else.

    python3 scripts/sway_reference.py FILE --ml COL --ap COL [--unit-m 0.01] \
        [--fml COL --fap COL --fv COL --force-sign -1 --com-height-m 0.87 --support-ml LO,HI] > reference.json

Writes the JSON keys of `comzmp sway --json`: "measures" (the COP's), and with the force columns
"com" (the COM by force integration, Zatsiorsky and King 1998, and its measures) and
"margin_of_stability" (Hof et al. 2005). Force integration, as published: the horizontal force
on the subject (10 Hz low-pass, less its mean) over the mass (mean vertical load / 9.8) integrated
twice (trapezoid) from the first sample; zeros of the force at the sample nearest each sign change;
between consecutive zeros the COM is that double integral plus the line through the COP at both
zeros; before the first and after the last zero the nearest segment continues. The reference
outputs kept in crates/comzmp-cli/tests/data/ were written by this script; the real-data CLI test
compares them.
"""
import argparse
import json

import numpy as np
from scipy import signal

CHI2_2DOF_95 = -2.0 * np.log(0.05)


def spectrum(x, fs, nperseg, fmax):
    f, p = signal.welch(x, fs=fs, window="hann", nperseg=nperseg, noverlap=nperseg // 2,
                        detrend="constant", scaling="density")
    band = (f > 0) & (f <= fmax)
    f, p = f[band], p[band]
    m0, m1, m2 = p.sum(), (f * p).sum(), (f * f * p).sum()
    cum = np.cumsum(p)
    return {
        "total_power": m0 * (fs / nperseg),
        "f50": float(f[np.argmax(cum >= 0.5 * m0)]),
        "f95": float(f[np.argmax(cum >= 0.95 * m0)]),
        "centroid": m1 / m0,
        "dispersion": np.sqrt(max(0.0, 1.0 - m1 * m1 / (m0 * m2))),
    }


def measures(ml, ap, fs, cutoff_hz=10.0, segment_s=20.0, fmax=5.0):
    if cutoff_hz > 0:
        b, a = signal.butter(2, cutoff_hz / (fs / 2))
        ml, ap = signal.filtfilt(b, a, ml), signal.filtfilt(b, a, ap)
    n = len(ml)
    T = (n - 1) / fs
    nperseg = int(min(max(round(segment_s * fs), 2), n))
    out = {"samples": n, "duration_s": T}
    for name, v in (("ml", ml), ("ap", ap)):
        s = spectrum(v, fs, nperseg, fmax)
        path = np.abs(np.diff(v)).sum()
        out.update({
            f"range_{name}_m": v.max() - v.min(),
            f"rms_{name}_m": np.sqrt(np.mean((v - v.mean()) ** 2)),
            f"path_length_{name}_m": path,
            f"mean_velocity_{name}_m_s": path / T,
            f"total_power_{name}_m2": s["total_power"],
            f"f50_{name}_hz": s["f50"],
            f"f95_{name}_hz": s["f95"],
            f"centroid_frequency_{name}_hz": s["centroid"],
            f"frequency_dispersion_{name}": s["dispersion"],
        })
    x, y = ml - ml.mean(), ap - ap.mean()
    path = np.hypot(np.diff(x), np.diff(y)).sum()
    cov = np.cov(np.vstack([x, y]))  # 1/(n-1)
    lam, vec = np.linalg.eigh(cov)
    major = vec[:, 1]
    angle = np.arctan2(major[1], major[0])
    if angle > np.pi / 2:
        angle -= np.pi
    elif angle <= -np.pi / 2:
        angle += np.pi
    out.update({
        "path_length_m": path,
        "mean_velocity_m_s": path / T,
        "mean_distance_m": np.mean(np.hypot(x, y)),
        "rms_distance_m": np.sqrt(np.mean(x * x + y * y)),
        "ellipse95_area_m2": np.pi * CHI2_2DOF_95 * np.sqrt(lam[0] * lam[1]),
        "ellipse95_semi_major_m": np.sqrt(CHI2_2DOF_95 * lam[1]),
        "ellipse95_semi_minor_m": np.sqrt(CHI2_2DOF_95 * lam[0]),
        "ellipse95_angle_rad": angle,
        "sway_area_per_s_m2_s": 0.5 * np.abs(x[:-1] * y[1:] - x[1:] * y[:-1]).sum() / T,
        "spectral_resolution_hz": fs / nperseg,
    })
    return {k: float(v) if not isinstance(v, int) else v for k, v in out.items()}


G = 9.8


def com_by_force_integration(force, cop, mass, fs):
    b, a = signal.butter(2, min(10.0, 0.4 * fs) / (fs / 2))
    f = signal.filtfilt(b, a, force, padtype="odd", padlen=int(round(1.0 * fs)))
    f = f - f.mean()
    n = len(f)
    dt = 1.0 / fs
    pos = f > 0
    change = np.nonzero((f[:-1] == 0) | (pos[:-1] != pos[1:]))[0]
    near = np.where(np.abs(f[change]) <= np.abs(f[change + 1]), change, change + 1)
    zeros = [int(near[0])]
    for z in near[1:]:
        if z != zeros[-1]:
            zeros.append(int(z))
    from scipy.integrate import cumulative_trapezoid
    v = cumulative_trapezoid(f / mass, dx=dt, initial=0.0)
    p = cumulative_trapezoid(v, dx=dt, initial=0.0)
    t = np.arange(n) * dt
    x = np.zeros(n)
    for k in range(len(zeros) - 1):
        ia, ib = zeros[k], zeros[k + 1]
        beta = ((cop[ib] - p[ib]) - (cop[ia] - p[ia])) / (t[ib] - t[ia])
        alpha = cop[ia] - p[ia] - beta * t[ia]
        lo = 0 if k == 0 else ia
        hi = n - 1 if k + 2 == len(zeros) else ib
        x[lo:hi + 1] = p[lo:hi + 1] + alpha + beta * t[lo:hi + 1]
    return x


def margins(com, fs, height, edges, threshold=0.0):
    w0 = np.sqrt(G / height)
    if len(com) > 2:
        v = np.empty_like(com)
        v[1:-1] = (com[2:] - com[:-2]) / (2.0 / fs)
        v[0] = (com[1] - com[0]) * fs
        v[-1] = (com[-1] - com[-2]) * fs
    xcom = com + v / w0
    lo, hi = edges
    to_lo, to_hi = xcom - lo, hi - xcom
    return {
        "status": "estimated",
        "lower_edge_m": lo,
        "upper_edge_m": hi,
        "min_to_lower_m": float(to_lo.min()),
        "min_to_lower_at_s": float(np.argmin(to_lo) / fs),
        "time_below_threshold_lower_s": float(np.count_nonzero(to_lo < threshold) / fs),
        "min_to_upper_m": float(to_hi.min()),
        "min_to_upper_at_s": float(np.argmin(to_hi) / fs),
        "time_below_threshold_upper_s": float(np.count_nonzero(to_hi < threshold) / fs),
        "min_m": float(min(to_lo.min(), to_hi.min())),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file")
    ap.add_argument("--ml", required=True, help="medio-lateral column")
    ap.add_argument("--ap", required=True, help="antero-posterior column")
    ap.add_argument("--unit-m", type=float, default=1.0, help="metres per file unit (0.01 for cm)")
    ap.add_argument("--cutoff-hz", type=float, default=10.0)
    ap.add_argument("--fml", help="medio-lateral force column")
    ap.add_argument("--fap", help="antero-posterior force column")
    ap.add_argument("--fv", help="vertical force column")
    ap.add_argument("--force-sign", type=float, default=1.0, help="-1 where the file gives the force on the plate")
    ap.add_argument("--com-height-m", type=float)
    ap.add_argument("--support-ml", help="LO,HI (m)")
    a = ap.parse_args()
    with open(a.file) as f:
        header = f.readline().split()
    data = np.loadtxt(a.file, skiprows=1)
    names = [h.split("[")[0] for h in header]
    t = data[:, 0]
    fs = (len(t) - 1) / (t[-1] - t[0])
    ml = data[:, names.index(a.ml)] * a.unit_m
    apv = data[:, names.index(a.ap)] * a.unit_m
    out = {"measures": measures(ml, apv, fs, a.cutoff_hz)}
    if a.fml:
        col = lambda c: data[:, names.index(c)]
        mass = np.mean(np.abs(col(a.fv))) / G
        cml = com_by_force_integration(a.force_sign * col(a.fml), ml, mass, fs)
        cap = com_by_force_integration(a.force_sign * col(a.fap), apv, mass, fs)
        out["com"] = {"mass_kg": float(mass), "measures": measures(cml, cap, fs, a.cutoff_hz)}
        if a.com_height_m and a.support_ml:
            b, aa = signal.butter(2, a.cutoff_hz / (fs / 2))
            cml_f = signal.filtfilt(b, aa, cml) if a.cutoff_hz > 0 else cml
            lo, hi = (float(v) for v in a.support_ml.split(","))
            out["margin_of_stability_ml"] = margins(cml_f, fs, a.com_height_m, (lo, hi))
    print(json.dumps(out, indent=2, sort_keys=True))


if __name__ == "__main__":
    main()
