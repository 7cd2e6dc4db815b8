"""StableRegion.contains against `comzmp region --classify`, and the region's other views."""
import subprocess

import numpy as np
import pytest

import comzmp

CASES = [
    # (omega, zmp_min, zmp_max, region kwargs, CLI controller flags)
    (2.27, -0.22, 0.21, {"k1": 2.03, "k2": 0.67}, ["--gains", "2.03,0.67"]),
    (3.1305, -0.1, 0.1, {"poles": (0.2, 0.6)}, ["--poles", "0.2,0.6"]),
    (3.1305, -0.1, 0.1, {"poles": "0.76+-0.67i"}, ["--poles", "0.76+-0.67i"]),
    (2.5, -0.15, 0.2, {"poles": (complex(0.3, 0.9), complex(0.3, -0.9)), "reference": 0.03}, ["--poles", "0.3+0.9i,0.3-0.9i", "--reference", "0.03"]),
]


@pytest.mark.parametrize("case", range(len(CASES)))
def test_contains_equals_region_classify_on_1e5_random_states(case, comzmp_bin, tmp_path):
    omega, lo, hi, kwargs, flags = CASES[case]
    rng = np.random.default_rng(case)
    n = 100_000
    x = rng.uniform(lo - 0.4, hi + 0.4, n)
    xd = rng.uniform(-4 * omega * (hi - lo) / 2, 4 * omega * (hi - lo) / 2, n)
    states = tmp_path / "states.csv"
    np.savetxt(states, np.column_stack([x, xd]), delimiter=",", header="x,xd", comments="", fmt="%.17g")
    cli = subprocess.run(
        [str(comzmp_bin), "region", "--omega", str(omega), "--zmp-min", str(lo), "--zmp-max", str(hi), *flags, "--classify", str(states)],
        check=True, capture_output=True, text=True,
    )
    expected = np.array([line.rsplit(",", 1)[1] == "1" for line in cli.stdout.splitlines()[1:]])
    region = comzmp.StableRegion(omega, lo, hi, **kwargs)
    got = region.contains(x, xd)
    assert got.shape == (n,) and got.dtype == bool
    assert 0.05 < got.mean() < 0.95, "the states must straddle the boundary"
    assert np.array_equal(got, expected), f"{np.sum(got != expected)} states differ"


def test_contains_broadcasts_and_gives_a_bool_for_one_state():
    r = comzmp.StableRegion(2.27, -0.22, 0.21, k1=2.03, k2=0.67)
    assert r.contains(0.0, 0.0) is True
    assert r.contains(0.05, 5.0) is False
    grid = r.contains(np.linspace(-0.3, 0.3, 7)[:, None], np.linspace(-1, 1, 5)[None, :])
    assert grid.shape == (7, 5)
    assert not r.contains(np.nan, 0.0)


def test_boundary_share_and_summary_agree_with_region_json(comzmp_bin):
    import json

    r = comzmp.StableRegion(3.1305, -0.1, 0.1, poles=(0.2, 0.6), box=((-0.3, 0.3), (-1.2, 1.2)))
    cli = subprocess.run(
        [str(comzmp_bin), "region", "--omega", "3.1305", "--zmp-min", "-0.1", "--zmp-max", "0.1", "--poles", "0.2,0.6",
         "--x-range", "-0.3,0.3", "--xd-range", "-1.2,1.2", "--json"],
        check=True, capture_output=True, text=True,
    )
    expected = json.loads(cli.stdout)
    assert json.loads(r.summary_json()) == expected
    share = r.share()
    assert share["strip_share"] == pytest.approx(expected["strip_share"], rel=1e-12)
    b = r.boundary()
    assert set(b) == {"manifold_max", "manifold_min", "strip_max", "strip_min"}
    assert all(a.ndim == 2 and a.shape[1] == 2 for lines in b.values() for a in lines)
    assert r.kind == "bounded" and r.k1 == pytest.approx(0.2 * 0.6 + 1)


def test_poles_and_gains_give_the_same_region():
    w = 2.5
    q = comzmp.StableRegion(w, -0.1, 0.12, poles=(0.4, 0.9))
    g = comzmp.StableRegion(w, -0.1, 0.12, k1=0.4 * 0.9 + 1, k2=(0.4 + 0.9) / w)
    x, xd = np.meshgrid(np.linspace(-0.3, 0.3, 101), np.linspace(-1, 1, 101))
    assert np.array_equal(q.contains(x, xd), g.contains(x, xd))
    (q1, _), (q2, _) = g.poles
    assert sorted([q1, q2]) == pytest.approx([0.4, 0.9])


def test_wrong_controllers_are_refused_with_the_fix():
    with pytest.raises(comzmp.SettingError, match="either k1= and k2="):
        comzmp.StableRegion(2.0, -0.1, 0.1, k1=2.0)
    with pytest.raises(ValueError, match="smaller than zmp_max"):
        comzmp.StableRegion(2.0, 0.1, -0.1, k1=2.0, k2=0.5)
    with pytest.raises(comzmp.SettingError, match="poles"):
        comzmp.StableRegion(2.0, -0.1, 0.1, poles="0.2")
    with pytest.raises(comzmp.SettingError, match="rows=5"):
        comzmp.StableRegion(2.0, -0.1, 0.1, k1=2.0, k2=0.5).share(rows=5)


def test_portrait_is_svg_and_saves_png(tmp_path):
    r = comzmp.StableRegion(2.27, -0.22, 0.21, k1=2.03, k2=0.67)
    t = np.linspace(0, 3, 200)
    locus = np.column_stack([0.1 * np.exp(-t) * np.cos(3 * t), -0.1 * np.exp(-t) * (np.cos(3 * t) + 3 * np.sin(3 * t))])
    p = comzmp.portrait(r, {"measured": [locus]}, title="Table II")
    assert p._repr_svg_().lstrip().startswith("<svg") and "Table II" in p.svg
    p.save(tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(comzmp.SettingError):
        p.save(tmp_path / "p.jpg")


def test_states_beyond_the_regions_box_classify_as_the_command_line_does(comzmp_bin, tmp_path):
    # The default box holds x within 3 half-widths of the support centre: these states reach 10.
    r = comzmp.StableRegion(2.27, -0.22, 0.21, k1=2.03, k2=0.67)
    rng = np.random.default_rng(7)
    x = rng.uniform(-2.0, 2.0, 20_000)
    xd = rng.uniform(-6.0, 6.0, 20_000)
    assert not all(r.box[0][0] <= v <= r.box[0][1] for v in (x.min(), x.max()))
    states = tmp_path / "states.csv"
    np.savetxt(states, np.column_stack([x, xd]), delimiter=",", header="x,xd", comments="", fmt="%.17g")
    cli = subprocess.run(
        [str(comzmp_bin), "region", "--omega", "2.27", "--zmp-min", "-0.22", "--zmp-max", "0.21", "--gains", "2.03,0.67", "--classify", str(states)],
        check=True, capture_output=True, text=True,
    )
    expected = np.array([line.rsplit(",", 1)[1] == "1" for line in cli.stdout.splitlines()[1:]])
    got = r.contains(x, xd)
    assert got.any() and np.array_equal(got, expected), f"{np.sum(got != expected)} states differ"
