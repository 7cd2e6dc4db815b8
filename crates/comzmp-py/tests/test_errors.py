"""Errors: the exception classes, their standard bases and the library's messages."""
import pytest

import comzmp


def test_a_missing_file_is_a_file_error_and_an_os_error(tmp_path):
    with pytest.raises(comzmp.FileError) as e:
        comzmp.read_c3d(tmp_path / "none.c3d")
    assert isinstance(e.value, OSError) and isinstance(e.value, comzmp.Error)
    assert "none.c3d: no such file" in str(e.value)
    with pytest.raises(OSError):
        comzmp.Session.load(tmp_path / "session.toml")


def test_a_file_that_is_not_c3d_is_a_format_error(tmp_path):
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"\x02\x50" + b"\x00" * 100)
    with pytest.raises(comzmp.FormatError) as e:
        comzmp.read_c3d(bad)
    assert "bad.c3d" in str(e.value) and isinstance(e.value, ValueError)


def test_bad_settings_name_the_argument(tmp_path):
    with pytest.raises(comzmp.SettingError, match="zero=\"sometimes\""):
        comzmp.read_c3d(tmp_path / "x.c3d", zero="sometimes")
    with pytest.raises(comzmp.SettingError, match="method=\"best\": use one of paper, structured"):
        comzmp.identify(tmp_path / "session.toml", method="best")
    with pytest.raises(comzmp.SettingError, match="protocol"):
        comzmp.simulate(tmp_path / "s", protocol="walk")


def test_the_simulator_never_writes_into_a_foreign_folder(tmp_path):
    (tmp_path / "mine.txt").write_text("keep")
    with pytest.raises(comzmp.FileError, match="did not write"):
        comzmp.simulate(tmp_path, trials_per_type=1)
    assert (tmp_path / "mine.txt").read_text() == "keep"
