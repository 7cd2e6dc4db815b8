"""Benchmarks of the Python package (a plain script; run from the repository root after
`pip install ./crates/comzmp-py ezc3d`):

    python crates/comzmp-py/benches/bench.py

- read_c3d with force plates against ezc3d.c3d(path, extract_forceplat_data=True), per sample
  file of ../shared/data/c3d (the best of at least 3 runs, more within half a second);
- StableRegion.contains on 10^6 random states;
- `import comzmp` in a fresh interpreter (best of 10).
"""
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

import comzmp

ROOT = pathlib.Path(__file__).resolve().parents[3]
DATA = ROOT.parent / "shared" / "data" / "c3d"


def best(f, runs, budget_s=0.5):
    """The best time of at least `runs` runs, more (up to 500) while under `budget_s` in total."""
    times = []
    while len(times) < runs or (sum(times) < budget_s and len(times) < 500):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    try:
        import ezc3d
    except ImportError:
        ezc3d = None
    files = sorted(p for p in DATA.rglob("*") if p.suffix.lower() == ".c3d")
    print(f"{'file':44} {'size':>9} {'comzmp':>10} {'ezc3d':>10} {'speed-up':>9}")
    ratios = []
    for p in files:
        ours = best(lambda: comzmp.read_c3d(p), 7)
        theirs = None
        if ezc3d is not None:
            try:
                theirs = best(lambda: ezc3d.c3d(str(p), extract_forceplat_data=True), 3)
            except Exception:  # ezc3d cannot read SGI/MIPS files
                theirs = None
        ratio = "" if theirs is None else f"{theirs / ours:8.1f}x"
        if theirs is not None:
            ratios.append(theirs / ours)
        print(f"{str(p.relative_to(DATA)):44} {p.stat().st_size:9d} {ours * 1e3:8.2f}ms {'' if theirs is None else f'{theirs * 1e3:8.2f}ms':>10} {ratio:>9}")
    if ratios:
        print(f"read_c3d speed-up over ezc3d with plates: median {statistics.median(ratios):.1f}x, smallest {min(ratios):.1f}x over {len(ratios)} files")

    region = comzmp.StableRegion(2.27, -0.22, 0.21, k1=2.03, k2=0.67)
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.6, 0.6, 1_000_000)
    xd = rng.uniform(-1.9, 1.9, 1_000_000)
    region.contains(x[:10], xd[:10])
    t = best(lambda: region.contains(x, xd), 10)
    print(f"StableRegion.contains on 10^6 states: {t * 1e3:.1f} ms (best of 10), {region.contains(x, xd).mean():.3f} stable")

    code = "import time; t = time.perf_counter(); import comzmp; print(time.perf_counter() - t)"
    imports = [float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout) for _ in range(10)]
    print(f"import comzmp: {min(imports) * 1e3:.1f} ms (best of 10; median {statistics.median(imports) * 1e3:.1f} ms)")


if __name__ == "__main__":
    main()
