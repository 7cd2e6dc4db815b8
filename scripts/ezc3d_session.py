#!/usr/bin/env python3
"""Write a session as another program would: every trial of a comzmp-simulated session rebuilt from
its numbers with ezc3d (a new C3D: one COM point, three TYPE 2 force plates as analog channels, the
events) and a
manifest written here in the documented schema (docs/session.md). `comzmp run` must read it as is.

Usage: python3 scripts/ezc3d_session.py SIMULATED_DIR OUT_DIR
       python3 scripts/ezc3d_session.py check SIMULATED_DIR RESULTS.json
         (the identified values against the simulation's truth.json: omega within 0.5 %, the limits
         within 1 mm, k1 and k2 within 1 %; exit 1 otherwise)
"""
import json
import sys
import tomllib
from pathlib import Path

import ezc3d
import numpy as np


def rebuild(src: Path, dst: Path) -> None:
    old = ezc3d.c3d(str(src))
    p = old["parameters"]
    new = ezc3d.c3d()
    new["parameters"]["POINT"]["RATE"]["value"] = [float(p["POINT"]["RATE"]["value"][0])]
    new["parameters"]["POINT"]["LABELS"]["value"] = list(p["POINT"]["LABELS"]["value"])
    new["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    new["parameters"]["ANALOG"]["RATE"]["value"] = [float(p["ANALOG"]["RATE"]["value"][0])]
    labels = list(p["ANALOG"]["LABELS"]["value"])
    new["parameters"]["ANALOG"]["LABELS"]["value"] = labels
    new["parameters"]["ANALOG"]["UNITS"]["value"] = list(p["ANALOG"]["UNITS"]["value"])
    # ezc3d returns the analog data scaled; write it with unit scales and zero offsets.
    n = len(labels)
    new["parameters"]["ANALOG"]["SCALE"]["value"] = [1.0] * n
    new["parameters"]["ANALOG"]["OFFSET"]["value"] = [0] * n
    new["parameters"]["ANALOG"]["GEN_SCALE"]["value"] = [1.0]
    new["data"]["points"] = old["data"]["points"][:3, :, :]
    new["data"]["analogs"] = old["data"]["analogs"]
    fp = p["FORCE_PLATFORM"]
    for key in ["USED", "TYPE", "ZERO", "CHANNEL"]:
        new.add_parameter("FORCE_PLATFORM", key, np.array(fp[key]["value"]).astype(int).tolist())
    for key in ["CORNERS", "ORIGIN"]:
        new.add_parameter("FORCE_PLATFORM", key, np.array(fp[key]["value"], dtype=float))
    ev = p.get("EVENT")
    if ev is not None and int(np.array(ev["USED"]["value"]).ravel()[0]) > 0:
        new.add_parameter("EVENT", "USED", np.array(ev["USED"]["value"]).astype(int).tolist())
        new.add_parameter("EVENT", "LABELS", list(ev["LABELS"]["value"]))
        new.add_parameter("EVENT", "CONTEXTS", list(ev["CONTEXTS"]["value"]))
        new.add_parameter("EVENT", "TIMES", np.array(ev["TIMES"]["value"], dtype=float))
    new.write(str(dst))


def check(sim: Path, results: Path) -> None:
    truth = json.loads((sim / "truth.json").read_text())["conditions"]
    got = json.loads(results.read_text())["conditions"]
    bad = []
    for label, c in got.items():
        t = truth[label]
        for key, tol, relative in [("omega", 0.005, True), ("zmp_min_m", 0.001, False),
                                   ("zmp_max_m", 0.001, False), ("k1", 0.01, True), ("k2", 0.01, True)]:
            v, tv = c[key]["value"], t[key]
            err = abs(v - tv) / abs(tv) if relative else abs(v - tv)
            print(f"{label:22} {key:10} truth {tv:9.4f} identified {v:9.4f}")
            if err > tol:
                bad.append(f"{label} {key}: {v} vs {tv}")
    if bad:
        print("outside the promised accuracy: " + "; ".join(bad))
        sys.exit(1)


def main() -> None:
    if sys.argv[1] == "check":
        check(Path(sys.argv[2]), Path(sys.argv[3]))
        return
    src, out = Path(sys.argv[1]), Path(sys.argv[2])
    manifest = tomllib.loads((src / "session.toml").read_text())
    (out / "c3d").mkdir(parents=True, exist_ok=True)
    s = manifest["subject"]
    lines = [
        "# Written by scripts/ezc3d_session.py with ezc3d",
        "[subject]",
        f"mass_kg = {s['mass_kg']}",
        "[lab]",
        f"lateral_axis = \"{manifest.get('lab', {}).get('lateral_axis', 'x')}\"",
        "[com]",
        "source = \"point\"",
        "point = \"CentreOfMass\"",
        "[plates]",
        "feet = [1, 2]",
        "assist = 3",
    ]
    for i, t in enumerate(manifest["trial"]):
        name = f"c3d/trial_{i:03d}.c3d"
        rebuild(src / t["file"], out / name)
        lines += ["", "[[trial]]", f"file = \"{name}\"", f"motion = \"{t['motion']}\"",
                  f"condition = \"{t['condition']}\""]
    (out / "session.toml").write_text("\n".join(lines) + "\n")
    print(f"{len(manifest['trial'])} trials rewritten by ezc3d {ezc3d.__version__ if hasattr(ezc3d, '__version__') else ''} into {out}")


if __name__ == "__main__":
    main()
