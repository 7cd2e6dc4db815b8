"""Identify a session's balance controller and draw its phase portrait, from Python.

    pip install ./crates/comzmp-py
    python examples/python/identify_session.py                    # the demo session (simulated)
    python examples/python/identify_session.py path/session.toml --out results/

Without a manifest it simulates the demo's session (the paper's protocol, seed 1) into
comzmp-demo-py/session. It prints the tables of `comzmp identify`, writes results.json, and one
portrait per condition: the stable region of the identified controller with the measured loci
(COM position and velocity from each trial's valid start), coloured by motion type. In a notebook,
`comzmp.portrait(...)` shows itself.
"""
import argparse
import pathlib

import comzmp


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("session", nargs="?", help="session manifest (default: simulate the demo session)")
    ap.add_argument("--out", default="comzmp-demo-py", help="output folder (default: comzmp-demo-py)")
    ap.add_argument("--bootstrap", type=int, default=200, help="bootstrap replicates (default 200)")
    a = ap.parse_args()
    out = pathlib.Path(a.out)

    if a.session:
        session = comzmp.Session.load(a.session)
    else:
        session = comzmp.simulate(out / "session", seed=1, force=True).session

    results = comzmp.identify(session, bootstrap=a.bootstrap)
    print(results.table())
    results.write(out / "results")

    trials = session.process()
    for condition in results.conditions:
        p = results.parameters(condition)
        region = comzmp.StableRegion(
            p["omega"]["value"], p["zmp_min_m"]["value"], p["zmp_max_m"]["value"],
            k1=p["k1"]["value"], k2=p["k2"]["value"], reference=p["reference_m"]["value"],
        )
        loci = {}
        for t in trials:
            if t.condition == condition:
                v = t.arrays
                span = slice(t.valid_start, t.valid_end)
                loci.setdefault(f"({t.motion})", []).append(list(zip(v["x_m"][span], v["xd_m_s"][span])))
        share = region.share()["strip_share"]
        figure = comzmp.portrait(region, loci, title=f"{condition}: k1 {region.k1:.2f}, k2 {region.k2:.2f} s")
        path = out / f"portrait_{condition}.svg"
        figure.save(path)
        print(f"{condition}: {region.kind} region, {100 * share:.1f} % of the capture strip; portrait in {path}")


if __name__ == "__main__":
    try:
        main()
    except comzmp.Error as e:
        raise SystemExit(f"error: {e}")
