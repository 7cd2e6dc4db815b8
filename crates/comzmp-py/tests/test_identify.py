"""Sessions, processing and identification against the command line, on a simulated session."""
import json
import subprocess

import numpy as np
import pytest

import comzmp


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "session"
    # 4 trials per type: 2 per (type, side) stratum, the fewest the trial bootstrap can vary.
    return comzmp.simulate(out, seed=5, trials_per_type=4, effects=["p3"])


def test_simulate_writes_a_session_and_its_truth(simulated):
    s = simulated.session
    assert simulated.trials == len(s.trials) == 2 * 4 * 4
    assert s.conditions == ["uncontrolled-height", "controlled-height"]
    assert set(simulated.truth["conditions"]) == set(s.conditions)
    assert simulated.truth["seed"] == 5


@pytest.mark.parametrize("method", ["structured", "robust"])
def test_identify_to_dict_equals_identify_json(simulated, comzmp_bin, method):
    manifest = str(simulated.session.path)
    cli = subprocess.run(
        [str(comzmp_bin), "identify", manifest, "--json", "--method", method, "--bootstrap", "30", "--seed", "4"],
        check=True, capture_output=True, text=True,
    )
    expected = json.loads(cli.stdout)
    got = comzmp.identify(comzmp.Session.load(manifest), method=method, bootstrap=30, seed=4)
    assert got.to_dict() == expected
    # The path of a manifest works as well as a Session.
    assert comzmp.identify(manifest, method=method, bootstrap=30, seed=4).to_json() == got.to_json()


def test_results_carry_value_interval_and_status(simulated):
    r = comzmp.identify(simulated.session, bootstrap=20, seed=2)
    k1 = r.parameters("uncontrolled-height")["k1"]
    assert set(k1) >= {"value", "ci95", "status"}
    assert k1["status"] in ("identified", "effective"), k1
    lo, hi = k1["ci95"]
    assert lo <= k1["value"] <= hi
    truth = simulated.truth["conditions"]["uncontrolled-height"]
    assert abs(k1["value"] - truth["k1"]) < 0.2
    html = r._repr_html_()
    assert html.startswith("<table>") and "k2 (s)" in html and "uncontrolled-height" in html
    assert "Condition uncontrolled-height" in r.table()
    with pytest.raises(ValueError, match="name one of"):
        r.parameters()


def test_results_write_the_files_of_identify_out(simulated, tmp_path):
    r = comzmp.identify(simulated.session, bootstrap=0, loto=False)
    r.write(tmp_path / "out")
    assert json.loads((tmp_path / "out" / "results.json").read_text()) == r.to_dict()
    assert (tmp_path / "out" / "table.txt").exists() and (tmp_path / "out" / "switches.csv").exists()


def test_processed_trials_are_the_process_csv(simulated, comzmp_bin, tmp_path):
    trials = simulated.session.process()
    assert len(trials) == len(simulated.session.trials)
    subprocess.run([str(comzmp_bin), "process", str(simulated.session.path), "--out", str(tmp_path)], check=True, capture_output=True)
    t = trials[0]
    a = t.arrays
    path = tmp_path / f"{t.output_stem}.csv"
    with open(path) as f:
        header = f.readline().strip().split(",")
    csv = np.genfromtxt(path, delimiter=",", skip_header=1)
    for i, name in enumerate(header):
        if name == "valid":
            np.testing.assert_array_equal(a["valid"], csv[:, i].astype(bool))
        else:
            np.testing.assert_allclose(a[name], csv[:, i], rtol=1e-12, equal_nan=True, err_msg=name)
    assert len(t) == a["time_s"].shape[0]
    assert a["valid"][t.valid_start] and not a["valid"][: t.valid_start].any()
    assert t.valid_start_s == pytest.approx(t.valid_start / t.rate_hz)


def test_a_session_from_a_dict_is_the_manifest(simulated):
    s = simulated.session
    base = s.path.parent
    d = {
        "subject": {"mass_kg": s.mass_kg},
        "plates": {"feet": [1, 2], "assist": 3},
        "trial": [{"file": t["file_text"], "motion": t["motion"], "condition": t["condition"]} for t in s.trials],
        "filter": {"cutoff_hz": None},  # None: the default
    }
    import tomllib

    manifest = tomllib.loads(open(s.path).read())
    d["subject"] = manifest["subject"]
    d["lab"] = manifest.get("lab")
    d["com"] = manifest.get("com")
    # numpy values are taken as the Python values they hold.
    d["plates"] = dict(manifest["plates"], feet=np.array(manifest["plates"]["feet"]))
    d["subject"] = dict(manifest["subject"], mass_kg=np.float64(manifest["subject"]["mass_kg"]))
    if "events" in manifest:
        d["events"] = manifest["events"]
    built = comzmp.Session.from_dict({k: v for k, v in d.items() if v is not None}, base_dir=base)
    assert [t["file"] for t in built.trials] == [t["file"] for t in s.trials]
    a = comzmp.identify(built, bootstrap=0, loto=False).to_dict()
    b = comzmp.identify(s, bootstrap=0, loto=False).to_dict()
    a.pop("session"), b.pop("session")
    assert a == b


def test_a_bad_dict_names_the_key_and_the_manifest_it_made(tmp_path):
    with pytest.raises(comzmp.SessionError) as e:
        comzmp.Session.from_dict({"subject": {"mass_kg": 70.0, "weight": 3}, "plates": {"feet": [1]}}, base_dir=tmp_path)
    assert "weight" in str(e.value) and "[subject]" in str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, comzmp.Error)


def test_to_pandas_is_a_dataframe_or_says_how_to_get_pandas(simulated):
    t = simulated.session.process()[0]
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pip install pandas"):
            t.to_pandas()
        return
    df = t.to_pandas()
    assert list(df.columns)[:3] == ["time_s", "x_m", "xd_m_s"] and len(df) == len(t)


def test_the_python_example_identifies_a_session_and_draws_its_portraits(simulated, tmp_path):
    import sys

    from conftest import ROOT

    example = ROOT / "examples" / "python" / "identify_session.py"
    run = subprocess.run(
        [sys.executable, str(example), str(simulated.session.path), "--out", str(tmp_path), "--bootstrap", "0"],
        check=True, capture_output=True, text=True,
    )
    assert "Condition uncontrolled-height" in run.stdout
    for condition in simulated.session.conditions:
        svg = (tmp_path / f"portrait_{condition}.svg").read_text()
        assert svg.lstrip().startswith("<svg") and "loci: (a)" in svg
    assert json.loads((tmp_path / "results" / "results.json").read_text())["bootstrap"] == 0


def test_identify_lets_other_python_threads_run(simulated):
    # With the GIL held for the whole call, this thread would count almost nothing meanwhile.
    import threading

    worker = threading.Thread(target=lambda: comzmp.identify(simulated.session, bootstrap=200, seed=1))
    count = 0
    worker.start()
    while worker.is_alive():
        count += 1
    worker.join()
    assert count > 10_000, count
