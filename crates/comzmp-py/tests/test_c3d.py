"""read_c3d against ezc3d on every file of ../shared/data/c3d, and cop against `comzmp cop`."""
import subprocess

import numpy as np
import pytest

import comzmp


def ezc3d_read(path):
    ezc3d = pytest.importorskip("ezc3d")
    return ezc3d.c3d(str(path), extract_forceplat_data=True)


def close(a, b, rtol, atol, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} and {b.shape}"
    assert np.array_equal(np.isnan(a), np.isnan(b)), f"{what}: NaN in different places"
    m = np.isfinite(a)
    if m.any():
        err = np.max(np.abs(a[m] - b[m]) - rtol * np.abs(b[m]))
        assert err <= atol, f"{what}: max difference {np.max(np.abs(a[m] - b[m])):.3e}"


def is_mips(path):
    # ezc3d cannot read SGI/MIPS (big-endian) files: these are checked against their Intel twin.
    return path.name.lower() in ("eb015si.c3d", "eb015sr.c3d")


def test_every_file_reads_as_ezc3d_reads_it(c3d_files):
    checked = 0
    for path in c3d_files:
        ours = comzmp.read_c3d(path, zero="never")
        if is_mips(path):
            twin = comzmp.read_c3d(path.with_name("Eb015pi.c3d"), zero="never")
            close(ours.points.positions_m, twin.points.positions_m, 1e-6, 1e-9, f"{path.name} points vs Eb015pi")
            close(ours.analogs.values, twin.analogs.values, 1e-6, 1e-6, f"{path.name} analogs vs Eb015pi")
            checked += 1
            continue
        ez = ezc3d_read(path)
        unit = ez["parameters"]["POINT"].get("UNITS", {}).get("value", ["mm"]) or ["mm"]
        to_m = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[unit[0].strip()]
        assert ours.points.to_m == to_m, path
        # ezc3d: 4 x points x frames in the file's unit; ours: frames x points x 3 in m.
        ez_points = np.transpose(np.asarray(ez["data"]["points"][:3], dtype=float), (2, 1, 0)) * to_m
        close(ours.points.positions_m, ez_points, 1e-6, 1e-9, f"{path.name} points")
        labels = ez["parameters"]["POINT"].get("LABELS", {}).get("value", [])
        assert ours.points.labels[: len(labels)] == [l.strip() for l in labels][: len(ours.points.labels)], path
        # ezc3d: 1 x channels x samples, scaled, in the file's units; ours in SI.
        ez_analogs = np.asarray(ez["data"]["analogs"][0], dtype=float).T
        ours_file_units = ours.analogs.values / np.asarray(ours.analogs.si_factors)
        close(ours_file_units, ez_analogs, 1e-6, 1e-6, f"{path.name} analogs")
        assert ours.analogs.rate_hz == pytest.approx(ez["header"]["analogs"]["frame_rate"]), path
        # Every parameter is there (converted on first use), with ezc3d's values.
        for group, name in (("POINT", "USED"), ("POINT", "RATE"), ("ANALOG", "USED"), ("FORCE_PLATFORM", "USED")):
            if name in ez["parameters"].get(group, {}):
                want = np.ravel(np.asarray(ez["parameters"][group][name]["value"], dtype=float))
                np.testing.assert_allclose(ours.parameters[group][name], want, rtol=1e-6, err_msg=f"{path.name} {group}:{name}")
        # Names compare without case (comzmp gives them upper case, ezc3d as written); ezc3d adds
        # ANALOG:BITS, ANALOG:FORMAT and FORCE_PLATFORM:CAL_MATRIX where a file lacks them.
        invented = {("ANALOG", "BITS"), ("ANALOG", "FORMAT"), ("FORCE_PLATFORM", "CAL_MATRIX")}
        groups = {g: ps for g, ps in ez["parameters"].items() if g.strip() and any(k != "__METADATA__" for k in ps)}
        assert set(ours.parameters) >= {g.upper() for g in groups}, path
        for g, ps in groups.items():
            theirs = {k.upper() for k in ps if k != "__METADATA__" and k.strip()} - {n for gg, n in invented if gg == g.upper()}
            assert set(ours.parameters[g.upper()]) >= theirs, (path, g)
        plates = ez["data"]["platform"]
        assert len(ours.plates) == len(plates), path
        for plate, ezp in zip(ours.plates, plates):
            assert plate.baseline == "none"
            force = np.asarray(ezp["force"], dtype=float).T
            # ezc3d gives the action on the plate where the file stores it: compare magnitudes by
            # the sign comzmp found (its force is the reaction on the subject).
            close(plate.force_n * plate.reaction_sign, force, 1e-6, 1e-6, f"{path.name} plate {plate.number} force")
            loaded = np.abs(force[:, 2]) >= 20.0
            ez_cop = np.asarray(ezp["center_of_pressure"], dtype=float).T * 1e-3
            if loaded.any():
                err = np.max(np.abs(plate.cop_m[loaded, :2] - ez_cop[loaded, :2]))
                assert err <= 1e-6, f"{path.name} plate {plate.number} COP: max difference {err:.3e} m"
            assert np.isnan(plate.cop_m[np.abs(plate.force_n[:, 2]) < 20.0]).all()
        checked += 1
    assert checked == len(c3d_files)


def csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    values = np.atleast_2d(np.genfromtxt(path, delimiter=",", skip_header=1))
    return {h: values[:, i] for i, h in enumerate(header)}


@pytest.mark.parametrize("zero", ["auto", "never"])
def test_cop_equals_the_command_line(c3d_files, comzmp_bin, tmp_path, zero):
    compared = 0
    for path in c3d_files:
        if not comzmp.read_c3d(path).plates:
            continue
        out = tmp_path / f"{path.stem}.csv"
        subprocess.run([str(comzmp_bin), "cop", str(path), "--zero", zero, "-o", str(out)], check=True, capture_output=True)
        expected = csv(out)
        got = comzmp.cop(path, zero=zero).columns()
        assert list(got) == list(expected), path
        for name, column in expected.items():
            np.testing.assert_allclose(got[name], column, rtol=1e-12, atol=0, equal_nan=True, err_msg=f"{path.name} {name}")
        compared += 1
    assert compared >= 8


def test_cop_of_two_plates_is_their_net_cop(c3d_files):
    path = next(p for p in c3d_files if p.name == "Eb015pi.c3d")
    both = comzmp.cop(path, plates=[1, 2])
    one = comzmp.cop(path, plates=[1])
    assert both.plates == [1, 2] and both.force_n.shape == (both.time_s.shape[0], 2, 3)
    only_one = np.isfinite(both.cop_m[:, 0, 0]) & np.isnan(both.cop_m[:, 1, 0])
    assert only_one.any()
    np.testing.assert_allclose(both.net_cop_m[only_one], one.net_cop_m[only_one], rtol=1e-12)
