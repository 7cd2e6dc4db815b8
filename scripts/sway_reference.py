#!/usr/bin/env python3
"""Reference sway measures, computed with numpy and scipy for the tests of `comzmp sway`.

An independent implementation of the measures of comzmp_core::sway (docs/sway.md), from the
definitions in the literature, not from the Rust code:
  scipy.signal.butter + filtfilt (scipy's default odd padding) for the low-pass,
  scipy.signal.welch (hann, 50 % overlap, detrend='constant', density) for the spectra,
  numpy for everything else.

    python3 scripts/sway_reference.py FILE --ml COL --ap COL [--unit-m 0.01] > reference.json

Writes the JSON keys of `comzmp sway --json` (the "measures" object). The reference outputs kept in
crates/comzmp-cli/tests/data/ were written by this script; the real-data CLI test compares them.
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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file")
    ap.add_argument("--ml", required=True, help="medio-lateral column")
    ap.add_argument("--ap", required=True, help="antero-posterior column")
    ap.add_argument("--unit-m", type=float, default=1.0, help="metres per file unit (0.01 for cm)")
    ap.add_argument("--cutoff-hz", type=float, default=10.0)
    a = ap.parse_args()
    with open(a.file) as f:
        header = f.readline().split()
    data = np.loadtxt(a.file, skiprows=1)
    names = [h.split("[")[0] for h in header]
    t = data[:, 0]
    fs = (len(t) - 1) / (t[-1] - t[0])
    ml = data[:, names.index(a.ml)] * a.unit_m
    apv = data[:, names.index(a.ap)] * a.unit_m
    print(json.dumps(measures(ml, apv, fs, a.cutoff_hz), indent=2, sort_keys=True))


if __name__ == "__main__":
    main()
