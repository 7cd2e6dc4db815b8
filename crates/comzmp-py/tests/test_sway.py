"""comzmp.sway and comzmp.sway_measures: the same numbers as ``comzmp sway --json``, the closed
forms of a circle, and the errors."""
import json
import math
import subprocess

import numpy as np
import pytest

import comzmp
from conftest import DATA, need


def test_sway_of_bds_equals_the_command_line(comzmp_bin):
    f = need(DATA / "balance" / "BDS" / "BDS00001.txt", "the BDS trial")
    ours = comzmp.sway(f, com_height_m=0.87, support_ml=(-0.05, 0.07))
    cli = json.loads(subprocess.run(
        [str(comzmp_bin), "sway", str(f), "--json", "--com-height-m", "0.87", "--support-ml=-0.05,0.07"],
        check=True, capture_output=True, text=True).stdout)
    assert ours["measures"] == cli["measures"]
    assert ours["com"] == cli["com"]
    assert ours["margin_of_stability"] == cli["margin_of_stability"]
    assert "BDS layout" in ours["source"]


def test_sway_measures_of_a_circle():
    th = 2 * np.pi * np.arange(1200) / 200
    m = comzmp.sway_measures(0.005 * np.cos(th), 0.005 * np.sin(th), 100.0, cutoff_hz=0)
    assert m["mean_distance_m"] == pytest.approx(0.005, rel=1e-12)
    assert m["rms_ml_m"] == pytest.approx(0.005 / math.sqrt(2), rel=1e-12)
    assert m["samples"] == 1200


def test_sway_errors_name_the_fix(tmp_path):
    with pytest.raises(comzmp.DataError, match="at least 16"):
        comzmp.sway_measures(np.zeros(5), np.zeros(5), 100.0)
    with pytest.raises(comzmp.SettingError, match="0 <= A < B"):
        comzmp.sway_measures(np.zeros(100), np.zeros(100), 100.0, window_s=(2.0, 1.0))
    f = tmp_path / "export.csv"
    f.write_text("time,a,b\n" + "".join(f"{i / 100},{i % 7},{i % 5}\n" for i in range(100)))
    with pytest.raises(comzmp.SettingError, match="--ml COLUMN --ap COLUMN"):
        comzmp.sway(f)
    with pytest.raises(comzmp.SettingError, match="no unit"):
        comzmp.sway(f, ml="a", ap="b")
    ok = comzmp.sway(f, ml="a", ap="b", units={"a": "mm", "b": "mm"}, cutoff_hz=0)
    assert ok["com"]["status"] == "not_estimated"
    with pytest.raises(comzmp.FileError):
        comzmp.sway(tmp_path / "missing.txt")
