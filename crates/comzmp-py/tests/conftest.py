"""Shared paths of the comzmp Python tests.

The tests compare the package with the command line (``target/release/comzmp``, built by
``cargo build --release``) and with ezc3d and scipy, on the recordings in ``../shared/data``
beside the repository. Under CI (the ``CI`` variable set) missing data or a missing binary fail
the tests instead of skipping them.
"""
import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
DATA = ROOT.parent / "shared" / "data"
BIN = pathlib.Path(os.environ.get("COMZMP_BIN", ROOT / "target" / "release" / "comzmp"))
UNDER_CI = bool(os.environ.get("CI"))


def need(path: pathlib.Path, what: str) -> pathlib.Path:
    if not path.exists():
        message = f"{path}: {what} is missing"
        if UNDER_CI:
            pytest.fail(message + " (CI: the tests must run)")
        pytest.skip(message)
    return path


@pytest.fixture(scope="session")
def comzmp_bin() -> pathlib.Path:
    return need(BIN, "the comzmp binary (cargo build --release)")


@pytest.fixture(scope="session")
def c3d_files() -> list:
    need(DATA / "c3d", "the C3D recordings of ../shared/data")
    files = sorted(p for p in (DATA / "c3d").rglob("*") if p.suffix.lower() == ".c3d")
    assert len(files) >= 14, files
    return files
